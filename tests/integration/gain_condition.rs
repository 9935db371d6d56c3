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
use nalgebra::Matrix2;

/// λ_v of (eq:IBVS_gain_cond), the smaller eigenvalue of its 2×2 matrix, and a·d − k*².
fn lambda_v(k_lower: f64, k_upper: f64, l_bar: f64, k_p: f64, k_v: f64, e1: f64) -> (f64, f64) {
    let k_star = -l_bar / 2.0 - k_upper / 2.0 * (k_p + e1 * k_v / 2.0);
    let (a, d) = (e1 * k_p * k_lower / 2.0, k_v * k_lower - e1 * l_bar / 2.0);
    let matrix = Matrix2::new(a, k_star, k_star, d);
    (
        matrix.symmetric_eigenvalues().min(),
        a * d - k_star * k_star,
    )
}

/// 10^(i/4) for i in the range: a quarter-decade grid.
fn decades(from: i32, to: i32) -> impl Iterator<Item = f64> + Clone {
    (4 * from..=4 * to).map(|i| 10f64.powf(f64::from(i) / 4.0))
}

#[test]
fn no_gains_satisfy_the_ibvs_gain_condition_at_experiment_1s_goal() {
    let sim = Simulation::new(common::load("exp1"), Controller::Switched).expect("simulation");
    let check = dmp_ibvs_control::ibvs::gain_check(sim.controller().ibvs());
    let (k_lo, k_hi, l_bar) = (check.k_lower, check.k_upper, check.l_bar);
    assert!(k_lo > 0.0 && k_lo <= k_hi, "{check:?}");
    let mut best = (f64::NEG_INFINITY, 0.0, 0.0, 0.0);
    let mut points = 0;
    for k_p in decades(-3, 3) {
        for k_v in decades(-3, 3) {
            for e1 in decades(-6, 6) {
                let (lambda, det) = lambda_v(k_lo, k_hi, l_bar, k_p, k_v, e1);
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
    let mut rng = dmp_ibvs_control::rng::Rng::new(11);
    for _ in 0..20_000 {
        let log = |rng: &mut dmp_ibvs_control::rng::Rng, a: f64, b: f64| {
            10f64.powf(a + (b - a) * rng.uniform())
        };
        let k_hi = log(&mut rng, -3.0, 3.0);
        let k_lo = k_hi * rng.uniform().max(1e-12);
        let l_bar = log(&mut rng, -3.0, 3.0);
        let (k_p, k_v, e1) = (
            log(&mut rng, -3.0, 3.0),
            log(&mut rng, -3.0, 3.0),
            log(&mut rng, -6.0, 6.0),
        );
        let (lambda, _) = lambda_v(k_lo, k_hi, l_bar, k_p, k_v, e1);
        assert!(
            lambda <= 1e-12 * (k_hi + l_bar) * (k_p + k_v) * (1.0 + e1),
            "λ_v = {lambda} > 0 at k̲ = {k_lo}, k̄ = {k_hi}, l̄ = {l_bar}, k_p = {k_p}, k_v = {k_v}, ε₁ = {e1}"
        );
    }
}
