//! Why (eq:IBVS_gain_cond) fails for Experiment 1 (issue 18, item 4): not the paper's gains,
//! not the computation, but the condition as printed, which no k_p, k_v, ε₁ > 0 can satisfy.
//!
//! With a = ε₁k_p k̲/2, d = k_v k̲ − ε₁l̄/2 and k* = −l̄/2 − (k̄/2)(k_p + ε₁k_v/2), the matrix
//! [[a, k*], [k*, d]] is positive definite only if a·d > k*². But a·d ≤ ε₁k_p k_v k̲²/2, and
//! k*² ≥ (k̄/2)²(k_p + ε₁k_v/2)² ≥ (k̄/2)²·4·k_p·ε₁k_v/2 = ε₁k_p k_v k̄²/2 (the AM-GM
//! inequality), so a·d − k*² ≤ (ε₁k_p k_v/2)(k̲² − k̄²) ≤ 0 because k̲ ≤ k̄ by their definition
//! (the least and greatest values of one quadratic form). So λ_v ≤ 0 for all gains.

use crate::common;
use dmp_ibvs::closed_loop::Simulation;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::ibvs::{self, Ibvs};
use nalgebra::Matrix2;

/// λ_v of (eq:IBVS_gain_cond), the smaller eigenvalue of its 2×2 matrix by nalgebra's symmetric
/// eigen-solver (the crate takes the closed form), and a·d − k*².
fn lambda_v(k_lower: f64, k_upper: f64, l_bar: f64, k_p: f64, k_v: f64, e1: f64) -> (f64, f64) {
    let k_star = -l_bar / 2.0 - k_upper / 2.0 * (k_p + e1 * k_v / 2.0);
    let (a, d) = (e1 * k_p * k_lower / 2.0, k_v * k_lower - e1 * l_bar / 2.0);
    let matrix = Matrix2::new(a, k_star, k_star, d);
    (
        matrix.symmetric_eigenvalues().min(),
        a * d - k_star * k_star,
    )
}

/// The crate's λ_v agrees with the independent one (relative to the matrix's scale).
fn assert_same_lambda(ibvs: &Ibvs, k_lo: f64, k_hi: f64, l_bar: f64, e1: f64) -> f64 {
    let crate_lambda = ibvs::lambda_v(ibvs, e1, k_lo, k_hi, l_bar);
    let (independent, _) = lambda_v(k_lo, k_hi, l_bar, ibvs.k_p, ibvs.k_v, e1);
    let scale = (k_hi + l_bar) * (ibvs.k_p + ibvs.k_v) * (1.0 + e1);
    assert!(
        (crate_lambda - independent).abs() <= 1e-9 * scale,
        "λ_v: crate {crate_lambda}, independent {independent} at k_p = {}, k_v = {}, ε₁ = {e1}",
        ibvs.k_p,
        ibvs.k_v
    );
    independent
}

/// 10^(i/4) for i in the range: a quarter-decade grid.
fn decades(from: i32, to: i32) -> impl Iterator<Item = f64> + Clone {
    (4 * from..=4 * to).map(|i| 10f64.powf(f64::from(i) / 4.0))
}

#[test]
fn the_crates_gain_check_at_experiment_1s_goal_is_the_independent_one() {
    let sim = Simulation::new(common::load("exp1"), Controller::Switched).expect("simulation");
    let ibvs = sim.controller().ibvs();
    let check = ibvs::gain_check(ibvs);
    // At s* the true and estimated interaction matrices agree, so k̲, k̄ and l̄ are the extreme
    // non-zero eigenvalues of (L̂⁺)ᵀL̂⁺, i.e. 1/σ² of L̂'s singular values.
    let sigma = ibvs.interaction_estimate(&ibvs.s_star).singular_values();
    let (s_min, s_max) = (sigma.min(), sigma.max());
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
    assert!(close(check.k_lower, 1.0 / (s_max * s_max)), "{check:?}");
    assert!(close(check.k_upper, 1.0 / (s_min * s_min)), "{check:?}");
    assert!(close(check.l_bar, 1.0 / (s_min * s_min)), "{check:?}");
    let (k_lo, k_hi, l_bar) = (check.k_lower, check.k_upper, check.l_bar);
    let at_scene = assert_same_lambda(ibvs, k_lo, k_hi, l_bar, ibvs.epsilon_1);
    assert!(
        close(check.lambda_v, at_scene),
        "{check:?} against {at_scene}"
    );
    let best = assert_same_lambda(ibvs, k_lo, k_hi, l_bar, check.best_epsilon_1);
    assert!(close(check.best_lambda_v, best), "{check:?} against {best}");
}

#[test]
fn no_gains_satisfy_the_ibvs_gain_condition_at_experiment_1s_goal() {
    let sim = Simulation::new(common::load("exp1"), Controller::Switched).expect("simulation");
    let check = ibvs::gain_check(sim.controller().ibvs());
    let (k_lo, k_hi, l_bar) = (check.k_lower, check.k_upper, check.l_bar);
    assert!(k_lo > 0.0 && k_lo <= k_hi, "{check:?}");
    let mut best = (f64::NEG_INFINITY, 0.0, 0.0, 0.0);
    let mut points = 0;
    let mut ibvs = sim.controller().ibvs().clone();
    for k_p in decades(-3, 3) {
        for k_v in decades(-3, 3) {
            (ibvs.k_p, ibvs.k_v) = (k_p, k_v);
            for e1 in decades(-6, 6) {
                let lambda = assert_same_lambda(&ibvs, k_lo, k_hi, l_bar, e1);
                let (_, det) = lambda_v(k_lo, k_hi, l_bar, k_p, k_v, e1);
                let bound = e1 * k_p * k_v / 2.0 * (k_lo * k_lo - k_hi * k_hi);
                assert!(
                    det <= bound * (1.0 - 1e-9) + 1e-12,
                    "a·d − k*² above its bound"
                );
                if lambda > best.0 {
                    best = (lambda, k_p, k_v, e1);
                }
                points += 1;
            }
        }
    }
    println!(
        "over {points} gains (k_p, k_v in [1e-3, 1e3], ε₁ in [1e-6, 1e6]), k̲ = {k_lo:.4}, k̄ = {k_hi:.4}, l̄ = {l_bar:.4}: the largest λ_v is {:.4e}, at k_p = {:.3e}, k_v = {:.3e}, ε₁ = {:.3e}",
        best.0, best.1, best.2, best.3
    );
    assert!(best.0 < 0.0, "λ_v > 0 at {best:?}");
}

#[test]
fn the_condition_fails_whatever_the_constants_as_long_as_k_lower_is_at_most_k_upper() {
    let sim = Simulation::new(common::load("exp1"), Controller::Switched).expect("simulation");
    let mut ibvs = sim.controller().ibvs().clone();
    let mut rng = dmp_ibvs_control::rng::Rng::new(11);
    for _ in 0..20_000 {
        let log = |rng: &mut dmp_ibvs_control::rng::Rng, a: f64, b: f64| {
            10f64.powf(a + (b - a) * rng.uniform())
        };
        let k_hi = log(&mut rng, -3.0, 3.0);
        let k_lo = k_hi * rng.uniform().max(1e-12);
        let l_bar = log(&mut rng, -3.0, 3.0);
        (ibvs.k_p, ibvs.k_v) = (log(&mut rng, -3.0, 3.0), log(&mut rng, -3.0, 3.0));
        let e1 = log(&mut rng, -6.0, 6.0);
        let lambda = assert_same_lambda(&ibvs, k_lo, k_hi, l_bar, e1);
        assert!(
            lambda <= 1e-12 * (k_hi + l_bar) * (ibvs.k_p + ibvs.k_v) * (1.0 + e1),
            "λ_v = {lambda} > 0 at k̲ = {k_lo}, k̄ = {k_hi}, l̄ = {l_bar}, k_p = {}, k_v = {}, ε₁ = {e1}",
            ibvs.k_p,
            ibvs.k_v
        );
    }
}
