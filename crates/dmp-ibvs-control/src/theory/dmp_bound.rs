//! The DMP's stability constants (Theorem 2's proof) and the envelope of (eq:Vd_soln).

use super::{max, min};
use crate::dmp::Weights;
use crate::state::dmp_lyapunov_matrix;
use nalgebra::{Matrix3, Vector6};

/// Every constant of Theorem 2's proof, from the gains, ε₂ and the fitted weights, named as the
/// paper names them.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DmpConstants {
    /// λ_d = min{ε₂β_v²/τ², 4τβ_v − 3ε₂/2, ε₂β_ω²/τ², 4τβ_ω − 3ε₂/2}.
    pub lambda_d: f64,
    /// γ̲_d = λ_min(P_d).
    pub gamma_d_lower: f64,
    /// γ̄_d = λ_max(P_d).
    pub gamma_d_upper: f64,
    /// Θ̄ = √λ_max(ΘᵀΘ) (Assumption 4's Remark).
    pub theta_bar: f64,
    /// Ψ̄ = sup_{s ≥ 0} ‖Ψ(z_p(s), z_o(s))‖ e^{α̲ s} from z(0) = 1, so that
    /// ‖ΘᵀΨ‖ ≤ Θ̄Ψ̄ e^{−α̲(t−t₀)} (Assumption 4).
    pub psi_bar: f64,
    /// α̲ = min{α_{z_p}, α_{z_o}}/τ, 1/s.
    pub alpha_lower: f64,
    /// C = max{c̄₁, c̄₂} with c̄₁ = ε₂Θ̄Ψ̄/(2τ²), c̄₂ = 2τ²c̄₁/ε₂ (their smallest values).
    pub c: f64,
    /// β₂ = λ_d/(2γ̄_d), 1/s.
    pub beta_2: f64,
    /// ϖ = C²/λ_d.
    pub varpi: f64,
    /// c̲₃ = min{2α̲, β₂}, 1/s.
    pub c_3: f64,
    /// ϱ̄ = ϖ/|β₂ − 2α̲|.
    pub varrho_bar: f64,
}

/// Grid steps per `τ/α_z` of the fastest canonical system over which Ψ̄'s supremum is
/// searched; each local maximum of the grid is then refined by golden-section search.
const PSI_SAMPLES_PER_DECAY: f64 = 1000.0;

/// The canonical variables fall below this before Ψ̄'s search stops.
const PSI_SMALLEST_PHASE: f64 = 1e-9;

/// Golden-section steps per local maximum (the bracket shrinks by 0.618 each).
const PSI_REFINE_STEPS: usize = 60;

/// How many of the grid's highest local maxima are refined.
const PSI_REFINED_PEAKS: usize = 16;

impl DmpConstants {
    /// The constants for `weights` (its gains and bases) and `ε₂`.
    pub fn new(weights: &Weights, epsilon_2: f64) -> Self {
        let g = &weights.gains;
        let alpha_lower = g.alpha_zp.min(g.alpha_zo) / g.tau;
        Self::with_psi_bar(weights, epsilon_2, psi_bar(weights, alpha_lower))
    }

    /// The constants of the same DMP with its forcing term scaled per component by `scale`
    /// (a DMP started from another state, [`crate::dmp::DmpResume::FromState`]): Θ̄ is that of
    /// the scaled weights, and with it C, ϖ and ϱ̄; Ψ̄ does not depend on the weights.
    pub fn scaled(&self, weights: &Weights, scale: &Vector6<f64>, epsilon_2: f64) -> Self {
        let column = |rows: &[[f64; 3]], offset: usize| -> Vec<[f64; 3]> {
            let s = |k: usize| scale[offset + k];
            rows.iter()
                .map(|r| [r[0] * s(0), r[1] * s(1), r[2] * s(2)])
                .collect()
        };
        let scaled = Weights {
            theta_p: column(&weights.theta_p, 0),
            theta_o: column(&weights.theta_o, 3),
            ..weights.clone()
        };
        Self::with_psi_bar(&scaled, epsilon_2, self.psi_bar)
    }

    fn with_psi_bar(weights: &Weights, epsilon_2: f64, psi_bar: f64) -> Self {
        let g = &weights.gains;
        let tau = g.tau;
        let lambda_d = [
            epsilon_2 * g.beta_v * g.beta_v / (tau * tau),
            4.0 * tau * g.beta_v - 1.5 * epsilon_2,
            epsilon_2 * g.beta_w * g.beta_w / (tau * tau),
            4.0 * tau * g.beta_w - 1.5 * epsilon_2,
        ]
        .into_iter()
        .fold(f64::INFINITY, min);
        let eigen = dmp_lyapunov_matrix(g, epsilon_2).symmetric_eigenvalues();
        let (gamma_d_lower, gamma_d_upper) = (eigen.min(), eigen.max());
        let theta_bar = max(theta_bar(&weights.theta_p), theta_bar(&weights.theta_o));
        let alpha_lower = g.alpha_zp.min(g.alpha_zo) / tau;
        let c_1 = epsilon_2 * theta_bar * psi_bar / (2.0 * tau * tau);
        let c_2 = 2.0 * tau * tau * c_1 / epsilon_2;
        let c = c_1.max(c_2);
        let beta_2 = lambda_d / (2.0 * gamma_d_upper);
        let varpi = c * c / lambda_d;
        // (eq:Vd_soln) needs β₂ ≠ 2α̲; at equality ϱ̄ is infinite and the envelope says nothing.
        let varrho_bar = varpi / (beta_2 - 2.0 * alpha_lower).abs();
        Self {
            lambda_d,
            gamma_d_lower,
            gamma_d_upper,
            theta_bar,
            psi_bar,
            alpha_lower,
            c,
            beta_2,
            varpi,
            c_3: (2.0 * alpha_lower).min(beta_2),
            varrho_bar,
        }
    }

    /// (eq:Vd_soln): `V_d(t₀) e^{−β₂(t−t₀)} + ϱ̄ e^{−c̲₃(t−t₀)}`, `elapsed = t − t₀` into a DMP
    /// interval that started at `V_d(t₀) = v_d_start`.
    pub fn envelope(&self, v_d_start: f64, elapsed: f64) -> f64 {
        v_d_start * (-self.beta_2 * elapsed).exp() + self.varrho_bar * (-self.c_3 * elapsed).exp()
    }

    /// Assumption 4's bound on the forcing term, `Θ̄Ψ̄ e^{−α̲(t−t₀)}`.
    pub fn forcing_bound(&self, elapsed: f64) -> f64 {
        self.theta_bar * self.psi_bar * (-self.alpha_lower * elapsed).exp()
    }

    /// Whether the premises of Theorem 2's bound hold: λ_d > 0 (the gain condition makes it
    /// so), P_d > 0 and β₂ ≠ 2α̲.
    pub fn premises_hold(&self) -> bool {
        self.lambda_d > 0.0 && self.gamma_d_lower > 0.0 && self.varrho_bar.is_finite()
    }
}

/// `√λ_max(θᵀθ)` of an `N × 3` weight matrix (NaN when a weight is).
fn theta_bar(rows: &[[f64; 3]]) -> f64 {
    let gram = rows.iter().fold(Matrix3::zeros(), |sum, row| {
        let v = nalgebra::Vector3::from(*row);
        sum + v * v.transpose()
    });
    max(gram.symmetric_eigenvalues().max(), 0.0).sqrt()
}

/// Ψ̄ = sup_{s ≥ 0} ‖Ψ(z_p(s), z_o(s))‖ e^{α̲ s} along the canonical systems from z = 1 (both
/// decay as `e^{−α_z s/τ}`): a grid, then each of its local maxima refined.
fn psi_bar(weights: &Weights, alpha_lower: f64) -> f64 {
    let g = &weights.gains;
    let scaled = |s: f64| {
        let z_p = crate::dmp::canonical(g.alpha_zp, g.tau, s);
        let z_o = crate::dmp::canonical(g.alpha_zo, g.tau, s);
        phase_norm(weights, z_p, z_o) * (alpha_lower * s).exp()
    };
    let fastest = g.alpha_zp.max(g.alpha_zo) / g.tau;
    let step = 1.0 / (fastest * PSI_SAMPLES_PER_DECAY);
    let end = -PSI_SMALLEST_PHASE.ln() / alpha_lower;
    let samples = (end / step).ceil() as usize;
    let grid: Vec<f64> = (0..=samples).map(|k| scaled(k as f64 * step)).collect();
    let best = grid.iter().copied().fold(0.0, max);
    let mut peaks: Vec<usize> = (0..grid.len())
        .filter(|&k| {
            let left = if k == 0 {
                f64::NEG_INFINITY
            } else {
                grid[k - 1]
            };
            let right = grid.get(k + 1).copied().unwrap_or(f64::NEG_INFINITY);
            grid[k] > left && grid[k] >= right
        })
        .collect();
    peaks.sort_by(|a, b| grid[*b].total_cmp(&grid[*a]));
    peaks
        .into_iter()
        .take(PSI_REFINED_PEAKS)
        .map(|k| {
            let low = (k as f64 - 1.0).max(0.0) * step;
            golden_max(&scaled, low, (k as f64 + 1.0) * step)
        })
        .fold(best, max)
}

/// ‖Ψ(z_p, z_o)‖ = √(‖Ψ_p(z_p) z_p‖² + ‖Ψ_o(z_o) z_o‖²). Where the two blocks share their
/// activations ([`Weights::shares_activations`]), the two squares are one, computed once and
/// added to itself.
fn phase_norm(weights: &Weights, z_p: f64, z_o: f64) -> f64 {
    let p = weights.basis_p.weighted(z_p).norm_squared();
    let o = if weights.shares_activations(z_p, z_o) {
        p
    } else {
        weights.basis_o.weighted(z_o).norm_squared()
    };
    (p + o).sqrt()
}

/// The largest value of `f` on `[low, high]` found by golden-section search (for a function
/// with one maximum there).
fn golden_max(f: &dyn Fn(f64) -> f64, mut low: f64, mut high: f64) -> f64 {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let mut best = max(f(low), f(high));
    for _ in 0..PSI_REFINE_STEPS {
        let a = high - ratio * (high - low);
        let b = low + ratio * (high - low);
        let (fa, fb) = (f(a), f(b));
        best = max(best, max(fa, fb));
        if fa < fb {
            low = a;
        } else {
            high = b;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dmp::{Basis, Gains};

    /// A toy DMP: one basis function per system (Ψ_p = z_p, Ψ_o = z_o) and one weight row each.
    fn toy(beta_v: f64, beta_w: f64, tau: f64, alpha_z: [f64; 2]) -> Weights {
        let one = Basis {
            centers: vec![1.0],
            widths: vec![1.0],
        };
        Weights {
            gains: Gains {
                alpha_v: 4.0 * beta_v,
                beta_v,
                alpha_w: 4.0 * beta_w,
                beta_w,
                alpha_zp: alpha_z[0],
                alpha_zo: alpha_z[1],
                tau,
            },
            basis_p: one.clone(),
            basis_o: one,
            theta_p: vec![[3.0, 0.0, 4.0]],
            theta_o: vec![[0.0, 1.0, 0.0]],
            start: [0.0; 6],
        }
    }

    /// Every constant of (eq:Vd_soln) in closed form for [`toy`].
    fn closed_form(w: &Weights, epsilon_2: f64) -> DmpConstants {
        let g = &w.gains;
        let (tau, e) = (g.tau, epsilon_2);
        let lambda_d = [
            e * g.beta_v.powi(2) / tau.powi(2),
            4.0 * tau * g.beta_v - 1.5 * e,
            e * g.beta_w.powi(2) / tau.powi(2),
            4.0 * tau * g.beta_w - 1.5 * e,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        // P_d's 2×2 blocks [[Γ_i/2, ε₂/4], [ε₂/4, τ²/2]].
        let block = |a: f64| {
            let d = tau * tau / 2.0;
            let mid = (a + d) / 2.0;
            let radius = (((a - d) / 2.0).powi(2) + (e / 4.0).powi(2)).sqrt();
            [mid - radius, mid + radius]
        };
        let [low_p, high_p] = block(g.alpha_v * g.beta_v / 2.0);
        let [low_o, high_o] = block(g.alpha_w * g.beta_w / 2.0);
        // Θ̄: the longer weight row, |(3, 0, 4)| = 5.
        let theta_bar = 5.0_f64;
        // ‖Ψ‖ e^{α̲s} = √(z_p² + z_o²) e^{α̲s}, largest at s = 0 where it is √2.
        let psi_bar = 2.0_f64.sqrt();
        let alpha_lower = g.alpha_zp.min(g.alpha_zo) / tau;
        let c = (e * theta_bar * psi_bar / (2.0 * tau * tau)).max(theta_bar * psi_bar);
        let gamma_d_upper = high_p.max(high_o);
        let beta_2 = lambda_d / (2.0 * gamma_d_upper);
        let varpi = c * c / lambda_d;
        DmpConstants {
            lambda_d,
            gamma_d_lower: low_p.min(low_o),
            gamma_d_upper,
            theta_bar,
            psi_bar,
            alpha_lower,
            c,
            beta_2,
            varpi,
            c_3: beta_2.min(2.0 * alpha_lower),
            varrho_bar: varpi / (2.0 * alpha_lower - beta_2).abs(),
        }
    }

    fn assert_close(k: &DmpConstants, expected: &DmpConstants) {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12);
        let pairs = [
            ("λ_d", k.lambda_d, expected.lambda_d),
            ("γ̲_d", k.gamma_d_lower, expected.gamma_d_lower),
            ("γ̄_d", k.gamma_d_upper, expected.gamma_d_upper),
            ("Θ̄", k.theta_bar, expected.theta_bar),
            ("Ψ̄", k.psi_bar, expected.psi_bar),
            ("α̲", k.alpha_lower, expected.alpha_lower),
            ("C", k.c, expected.c),
            ("β₂", k.beta_2, expected.beta_2),
            ("ϖ", k.varpi, expected.varpi),
            ("c̲₃", k.c_3, expected.c_3),
            ("ϱ̄", k.varrho_bar, expected.varrho_bar),
        ];
        for (name, got, want) in pairs {
            assert!(close(got, want), "{name}: {got} vs closed form {want}");
        }
    }

    /// The constants of (eq:Vd_soln) on the one-basis toy against the closed form, in two
    /// regimes: C = c̄₂ with c̲₃ = β₂ (slow DMP, fast phase), and C = c̄₁ with c̲₃ = 2α̲ and
    /// α_{z_p} ≠ α_{z_o} (τ = 0.1, a phase far slower than β₂).
    #[test]
    fn the_constants_of_vd_soln_match_the_closed_form_on_a_one_basis_toy() {
        let slow = toy(1.0, 2.0, 1.0, [2.0, 2.0]);
        let k = DmpConstants::new(&slow, 1.0);
        let expected = closed_form(&slow, 1.0);
        assert_close(&k, &expected);
        // λ_d = min{1, 4 − 1.5, 4, 8 − 1.5} = 1; c̄₂ = Θ̄Ψ̄ = 5√2 > c̄₁ = 5√2/2.
        assert_eq!(k.lambda_d, 1.0);
        assert!((k.c - 5.0 * 2.0_f64.sqrt()).abs() < 1e-12);
        assert_eq!(k.c_3, k.beta_2);
        assert!(k.premises_hold());
        // The envelope at t₀ is V_d(t₀) + ϱ̄, and it decays at c̲₃ = β₂ here.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
        assert!(close(k.envelope(3.0, 0.0), 3.0 + expected.varrho_bar));
        let decayed = (3.0 + expected.varrho_bar) * (-k.beta_2 * 10.0).exp();
        assert!(close(k.envelope(3.0, 10.0), decayed));
        assert!(close(
            k.forcing_bound(0.5),
            5.0 * k.psi_bar * (-1.0_f64).exp()
        ));

        let fast = toy(1.0, 2.0, 0.1, [1e-4, 4e-4]);
        let k = DmpConstants::new(&fast, 0.2);
        assert_close(&k, &closed_form(&fast, 0.2));
        // λ_d = min{20, 0.4 − 0.3, 80, 0.8 − 0.3} = 0.1; c̄₁ = 0.2·5√2/0.02 = 10 c̄₂.
        assert!((k.lambda_d - 0.1).abs() < 1e-12);
        assert!((k.c - 50.0 * 2.0_f64.sqrt()).abs() < 1e-9);
        assert_eq!(k.c_3, 2.0 * k.alpha_lower);
        assert!(k.beta_2 > 2.0 * k.alpha_lower);
    }

    /// ‖Ψ(z_p, z_o)‖ is the norm of the two blocks' vectors stacked, bit for bit, whether the
    /// two bases are one (its square then computed once) or not.
    #[test]
    fn the_phase_norm_is_that_of_both_blocks_stacked_bit_for_bit() {
        let weights = |basis_o: Basis| Weights {
            basis_p: Basis::new(30, 1.0),
            basis_o,
            ..toy(1.0, 1.0, 25.0, [1.0, 1.0])
        };
        for weights in [weights(Basis::new(30, 1.0)), weights(Basis::new(20, 3.0))] {
            let mut z = 1.0;
            while z > 1e-9 {
                for (z_p, z_o) in [(z, z), (z, 0.8 * z)] {
                    let p = weights.basis_p.weighted(z_p);
                    let o = weights.basis_o.weighted(z_o);
                    let stacked: Vec<f64> = p.iter().chain(o.iter()).copied().collect();
                    let by_hand = (p.norm_squared() + o.norm_squared()).sqrt();
                    let norm = phase_norm(&weights, z_p, z_o);
                    assert_eq!(
                        norm.to_bits(),
                        by_hand.to_bits(),
                        "z_p = {z_p}, z_o = {z_o}"
                    );
                    let direct = stacked.iter().map(|v| v * v).sum::<f64>().sqrt();
                    assert!((norm - direct).abs() <= 1e-12 * direct, "z_p = {z_p}");
                }
                z *= 0.9;
            }
        }
    }
}
