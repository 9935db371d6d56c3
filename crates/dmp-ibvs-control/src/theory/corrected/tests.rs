//! Every inequality of the corrected Theorem 1 (`docs/theorem1.md`) on random constants and
//! random states, each against an independent computation.

use super::*;
use crate::rng::Rng;

fn vector(rng: &mut Rng, scale: f64) -> Vector6<f64> {
    Vector6::from_fn(|_, _| scale * rng.normal())
}

/// Gains k_p ∈ [0.5, 20], k_v ∈ [0.5, 30], ε_c anywhere in its valid range.
fn lyapunov(rng: &mut Rng) -> CorrectedLyapunov {
    let k_p = 0.5 + 19.5 * rng.uniform();
    let k_v = 0.5 + 29.5 * rng.uniform();
    let epsilon_c = (0.001 + 0.998 * rng.uniform()) * k_v.min(k_p.sqrt());
    let l = CorrectedLyapunov {
        k_p,
        k_v,
        epsilon_c,
    };
    assert!(l.is_valid(), "{l:?}");
    l
}

/// A = I + D with ‖D‖ up to about `mismatch`, and the other quantities of random sizes.
fn random_state(rng: &mut Rng, mismatch: f64) -> LoopState {
    let d = Matrix6::from_fn(|_, _| mismatch / 6.0 * rng.normal());
    let mut sized = |decades: f64| {
        let scale = 10f64.powf(decades + 3.0 * rng.uniform());
        vector(rng, scale)
    };
    LoopState {
        w: sized(-3.0),
        xi: sized(-3.0),
        a: Matrix6::identity() + d,
        b_dot_e: sized(-4.0),
        plant: sized(-5.0),
        delta: sized(-4.0),
    }
}

/// (eq:Vc_dot) is the time derivative of (eq:Vc) along ẇ = Aξ + Ḃe_i + L̂⁺ν,
/// ξ̇ = −k_p w − k_v Aξ + δ: against a central difference of V_c along that flow.
#[test]
fn the_derivative_is_the_chain_rule_of_the_function() {
    let mut rng = Rng::new(11);
    for _ in 0..20_000 {
        let l = lyapunov(&mut rng);
        let i = random_state(&mut rng, 1.0);
        let w_dot = i.a * i.xi + i.b_dot_e + i.plant;
        let xi_dot = -i.w * l.k_p - i.a * i.xi * l.k_v + i.delta;
        let h = 1e-6;
        let at = |s: f64| l.value(&(i.w + w_dot * s), &(i.xi + xi_dot * s));
        let numeric = (at(h) - at(-h)) / (2.0 * h);
        let scale = (l.k_p * i.w.norm() + i.xi.norm()) * (w_dot.norm() + xi_dot.norm());
        assert!(
            (l.derivative(&i) - numeric).abs() <= 1e-6 * scale + 1e-12,
            "{} against {numeric} ({l:?}, {i:?})",
            l.derivative(&i)
        );
    }
}

/// (eq:Vc_dot) ≤ (eq:Vc_dot_ub) at every instant, and it is tight enough to matter: at some
/// instant the bound is within 10 % of the derivative.
#[test]
fn the_derivative_is_under_its_bound_at_every_instant() {
    let mut rng = Rng::new(12);
    let mut tightest = f64::INFINITY;
    for _ in 0..100_000 {
        let l = lyapunov(&mut rng);
        let mismatch = 2.0 * rng.uniform();
        let i = random_state(&mut rng, mismatch);
        let (exact, bound) = (l.derivative(&i), l.derivative_bound(&i));
        let scale = l.k_p * i.w.norm_squared() + l.k_v * i.xi.norm_squared() + 1e-30;
        assert!(
            exact <= bound + 1e-9 * scale,
            "{exact} > {bound} ({l:?}, {i:?})"
        );
        tightest = tightest.min((bound - exact) / scale);
    }
    assert!(tightest < 0.1, "the bound is never within 10 %: {tightest}");
}

/// Inside a region (a̲, d̄, ι r_e taken no smaller than the instant's own), (eq:Vc_dot_ub) ≤
/// `−λ_c‖z‖² + (‖ξ‖ + ε_c‖w‖)‖δ‖ + (k_p‖w‖ + ε_c‖ξ‖)‖L̂⁺ν‖` (eq:Vc_gain_cond); and when
/// λ_c > 0, ‖δ‖ ≤ δ̄ and ‖L̂⁺ν‖ ≤ ν̄, that is ≤
/// `−β_c V_c + η_c` (eq:Vc_dot_ub2). Also ½k_min‖z‖² ≤ V_c ≤ ½k_max‖z‖² (eq:Vc_bounds).
#[test]
fn the_regional_bounds_follow_from_the_instants_bound() {
    let mut rng = Rng::new(13);
    let mut positive = 0;
    for _ in 0..100_000 {
        let l = lyapunov(&mut rng);
        let mismatch = 0.8 * rng.uniform();
        let i = random_state(&mut rng, mismatch);
        let sym = (i.a + i.a.transpose()) * 0.5;
        let a_lower = sym.symmetric_eigenvalues().min() - 0.1 * rng.uniform();
        let d_bar = (i.a - Matrix6::identity()).singular_values().max() * (1.0 + rng.uniform());
        let iota_r = i.b_dot_e.norm() / i.xi.norm() * (1.0 + rng.uniform());
        let (w, xi) = (i.w.norm(), i.xi.norm());
        let z2 = w * w + xi * xi;
        let lambda_c = l.lambda_c(a_lower, d_bar, iota_r);
        let regional = -lambda_c * z2
            + (xi + l.epsilon_c * w) * i.delta.norm()
            + (l.k_p * w + l.epsilon_c * xi) * i.plant.norm();
        let scale = l.k_p * w * w + l.k_v * xi * xi + l.k_v * l.k_p * z2;
        let bound = l.derivative_bound(&i);
        assert!(bound <= regional + 1e-9 * scale, "{bound} > {regional}");
        let v = l.value(&i.w, &i.xi);
        let (k_min, k_max) = l.k_eigenvalues();
        assert!(0.5 * k_min * z2 <= v * (1.0 + 1e-12) && v <= 0.5 * k_max * z2 * (1.0 + 1e-12));
        let delta_bar = i.delta.norm() * (1.0 + rng.uniform());
        let nu_bar = i.plant.norm() * (1.0 + rng.uniform());
        if let Some((beta_c, eta_c)) = l.decay(lambda_c, delta_bar, nu_bar) {
            positive += 1;
            assert!(
                regional <= -beta_c * v + eta_c + 1e-9 * scale,
                "{regional} > −{beta_c}·{v} + {eta_c}"
            );
        }
    }
    assert!(positive > 10_000, "λ_c > 0 in only {positive} draws");
}

/// λ_c > 0 is reachable: with A = I and no feature motion it holds for any gains at ε_c small
/// enough, and at ε_c = k_p/k_v the mismatch d̄ drops out of c.
#[test]
fn the_corrected_gain_condition_can_hold() {
    let l = CorrectedLyapunov {
        k_p: 5.0,
        k_v: 10.0,
        epsilon_c: 0.5,
    };
    // 4ε_c k_p (k_v − ε_c) a̲ > (ε_c k_v)² ⇔ a̲ > k_v²/(4(k_v² − k_p)) = 100/380.
    assert!(l.lambda_c(1.0, 0.0, 0.0) > 0.0);
    assert!(l.lambda_c(100.0 / 380.0 + 1e-6, 0.7, 0.0) > 0.0);
    assert!(l.lambda_c(100.0 / 380.0 - 1e-6, 0.7, 0.0) < 0.0);
    assert_eq!(l.lambda_c(0.5, 0.0, 0.0), l.lambda_c(0.5, 0.9, 0.0));
}

/// The perturbed closed loop itself, integrated finely (RK4 with A, δ and L̂⁺ν varying along
/// the path inside the region, Ḃe_i = 0): V_c stays under the envelope (eq:Vc_error_bound) built from
/// the region's constants.
#[test]
fn a_trajectory_of_the_closed_loop_stays_under_the_envelope() {
    let mut rng = Rng::new(14);
    for _ in 0..200 {
        let l = CorrectedLyapunov {
            k_p: 5.0,
            k_v: 10.0,
            epsilon_c: 0.5,
        };
        let d0 = Matrix6::from_fn(|_, _| 0.05 * rng.normal());
        let d1 = Matrix6::from_fn(|_, _| 0.05 * rng.normal());
        let delta_dir = vector(&mut rng, 1.0).normalize();
        let delta_size = 1e-3 * rng.uniform();
        let plant_dir = vector(&mut rng, 1.0).normalize();
        let plant_size = 1e-4 * rng.uniform();
        let omega = 1.0 + 5.0 * rng.uniform();
        // The region: A(t) = I + D0 cos ωt + D1 sin ωt, δ(t) = δ̄ sin(ωt) u,
        // L̂⁺ν(t) = ν̄ cos(ωt) u', Ḃe_i = 0.
        let a_of = |t: f64| Matrix6::identity() + d0 * (omega * t).cos() + d1 * (omega * t).sin();
        let delta_of = |t: f64| delta_dir * delta_size * (omega * t).sin();
        let (mut a_lower, mut d_bar) = (f64::INFINITY, 0.0f64);
        for k in 0..200 {
            let (low, _, d) = mismatch(&a_of(k as f64 * 0.01 * std::f64::consts::TAU / omega));
            a_lower = a_lower.min(low - 0.01);
            d_bar = d_bar.max(d + 0.01);
        }
        let lambda_c = l.lambda_c(a_lower, d_bar, 0.0);
        let (beta_c, eta_c) = l
            .decay(lambda_c, delta_size, plant_size)
            .expect("λ_c > 0 here");
        let f = |t: f64, w: &Vector6<f64>, xi: &Vector6<f64>| {
            let a = a_of(t);
            let plant = plant_dir * plant_size * (omega * t).cos();
            (a * xi + plant, -w * l.k_p - a * xi * l.k_v + delta_of(t))
        };
        let (mut w, mut xi) = (vector(&mut rng, 0.1), vector(&mut rng, 0.1));
        let v0 = l.value(&w, &xi);
        let h = 1e-3;
        for k in 0..3000 {
            let t = k as f64 * h;
            let (k1w, k1x) = f(t, &w, &xi);
            let (k2w, k2x) = f(t + h / 2.0, &(w + k1w * (h / 2.0)), &(xi + k1x * (h / 2.0)));
            let (k3w, k3x) = f(t + h / 2.0, &(w + k2w * (h / 2.0)), &(xi + k2x * (h / 2.0)));
            let (k4w, k4x) = f(t + h, &(w + k3w * h), &(xi + k3x * h));
            w += (k1w + k2w * 2.0 + k3w * 2.0 + k4w) * (h / 6.0);
            xi += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (h / 6.0);
            let elapsed = t + h;
            let decay = (-beta_c * elapsed).exp();
            let envelope = v0 * decay + eta_c / beta_c * (1.0 - decay);
            assert!(
                l.value(&w, &xi) <= envelope * (1.0 + 1e-9),
                "V_c = {} over {envelope} at {elapsed} s",
                l.value(&w, &xi)
            );
        }
    }
}

/// No run can certify (eq:Condition2) (`docs/theorem1.md`, "No run can certify Condition III"):
/// when δ₁ is within IBVS's reach from switch states x_s ≤ μ^{(N₀+1)/2}δ₂ (V_c(t₀) ≤ γ̄_c x_s²)
/// and 0 < ε < β̲ ≤ β_c, one of its two parts fails, on random constants; each part is the one
/// that fails somewhere.
#[test]
fn condition_2_fails_within_the_reach_of_ibvs() {
    use crate::theory::switched::{Condition2, switched_bound};
    let mut rng = Rng::new(21);
    let mut log = |low: f64, high: f64| 10f64.powf(low + (high - low) * rng.uniform());
    let mut failed = [0u32; 2];
    for k in 0..100_000 {
        let mut c = CorrectedConstants::new(CorrectedLyapunov {
            k_p: 5.0,
            k_v: 10.0,
            epsilon_c: 0.5,
        });
        c.gamma_lower = log(-3.0, 1.0);
        c.gamma_upper = c.gamma_lower * log(0.0, 3.0);
        let gamma_d_lower = log(-3.0, 1.0);
        let gamma_d_upper = gamma_d_lower * log(0.0, 3.0);
        let kappa_upper = c.gamma_upper.max(gamma_d_upper);
        let kappa_lower = c.gamma_lower.min(gamma_d_lower);
        let mu = kappa_upper / kappa_lower;
        let n_0 = 1 + (k % 5) as u32;
        let beta_c = log(-4.0, 1.0);
        c.beta_c = Some(beta_c);
        c.eta_c = Some(log(-14.0, 0.0));
        let beta = beta_c * log(-3.0, 0.0);
        let epsilon = beta * log(-3.0, 0.0) * (1.0 - 1e-9);
        let delta_2 = log(-4.0, 0.0);
        let x_s = delta_2 * mu.powf((f64::from(n_0) + 1.0) / 2.0) * log(-2.0, 0.0);
        let v_start = c.gamma_upper * x_s.powi(2) * log(-2.0, 0.0);
        let reach = c.reach(v_start).expect("λ_c > 0, γ̲_c > 0 here");
        let delta_1 = reach * log(-1.0, 0.0);
        let bound = switched_bound(kappa_upper, kappa_lower, n_0, c.eta_c.unwrap(), epsilon);
        let parts = Condition2::of(kappa_upper, kappa_lower, n_0, delta_1, delta_2, bound);
        assert!(
            !parts.holds(),
            "(eq:Condition2) holds within the reach: {parts:?}, δ₁ = {delta_1}, δ₂ = {delta_2}, bound = {bound:?}"
        );
        failed[usize::from(parts.first)] += 1;
    }
    assert!(failed.iter().all(|&n| n > 1000), "{failed:?}");
}
