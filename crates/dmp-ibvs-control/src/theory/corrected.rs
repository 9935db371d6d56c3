//! A corrected Theorem 1: a Lyapunov function for the IBVS subsystem whose gain condition can
//! hold, its derivative, the chain of bounds to (eq:Vp_dot_ub2)'s form, and its constants
//! estimated along a run. The derivation, step by step, is `docs/theorem1.md`; the labels
//! `eq:Vc`, `eq:Vc_dot`, … below are its equations.
//!
//! Why a new function: (eq:IBVS_gain_cond) as printed can never hold (its determinant is a sum
//! of non-positive terms, `docs/paper.md`), because the printed Q weights the e-block with ½,
//! not k_p, so the law's spring term −k_p L̂⁺e_i is bounded instead of cancelled.
//!
//! In the twist coordinates `w = L̂⁺e_i` (the image error seen through the law's own
//! pseudo-inverse, L̂ at the true features and Z*) and `ξ = ξ_c` (the camera twist, camera
//! frame), the closed loop is a perturbed mass-spring-damper:
//! `ẇ = Aξ + Ḃe_i + L̂⁺ν` and `ξ̇ = −k_p w − k_v Aξ + δ`, with `A = L̂⁺L_i` (I when Z = Z*),
//! `Ḃ = d(L̂⁺)/dt`, ν = ė_i − L_iξ what the plant does beyond the twist, and δ everything by which the applied acceleration departs from the law at
//! the true features (the paper's k_v L̂⁺χ of Assumption 1, plus the features' hold between
//! camera frames and their measurement error). The energy-like function
//!
//! (eq:Vc) `V_c = ½k_p‖w‖² + ½‖ξ‖² + ε_c wᵀξ`
//!
//! cancels the spring term exactly when A = I, and leaves `(k_p − ε_c k_v) wᵀ(A − I)ξ`
//! otherwise, which vanishes at ε_c = k_p/k_v (the default).

use super::{max, min};
use crate::features::{FeatureVector, POINTS};
use crate::ibvs::{self, Ibvs};
use nalgebra::{Matrix2, Matrix6, Vector6};

/// The corrected Lyapunov function (eq:Vc) of the IBVS subsystem with gains k_p, k_v.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CorrectedLyapunov {
    /// k_p of (eq:IBVS_control).
    pub k_p: f64,
    /// k_v of (eq:IBVS_control).
    pub k_v: f64,
    /// ε_c, the cross weight: V_c > 0 needs ε_c² < k_p.
    pub epsilon_c: f64,
}

/// What (eq:Vc_dot) needs at one instant: the closed loop's quantities, of the true state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopState {
    /// w = L̂⁺(s, Z*) e_i, with s the true features.
    pub w: Vector6<f64>,
    /// ξ_c, the camera twist in the camera frame.
    pub xi: Vector6<f64>,
    /// A = L̂⁺(s, Z*) L_i(s, Z).
    pub a: Matrix6<f64>,
    /// Ḃe_i = (d L̂⁺/dt) e_i along ṡ = L_iξ.
    pub b_dot_e: Vector6<f64>,
    /// L̂⁺ν, ν = ė_i − L_iξ: the image motion the twist does not explain (the arm not
    /// realising the twist the controller holds; 0 for an ideal plant).
    pub plant: Vector6<f64>,
    /// δ = ξ̇_c + k_p w + k_v Aξ: the applied acceleration's departure from the law at the true
    /// features.
    pub delta: Vector6<f64>,
}

impl CorrectedLyapunov {
    /// V_c > 0 for every (w, ξ) ≠ 0: ε_c² < k_p (K = [[k_p, ε_c], [ε_c, 1]] positive
    /// definite), and ε_c < k_v (the damping term's sign in (eq:Vc_dot)).
    pub fn is_valid(&self) -> bool {
        self.epsilon_c > 0.0 && self.epsilon_c.powi(2) < self.k_p && self.epsilon_c < self.k_v
    }

    /// (eq:Vc): `½k_p‖w‖² + ½‖ξ‖² + ε_c wᵀξ`.
    pub fn value(&self, w: &Vector6<f64>, xi: &Vector6<f64>) -> f64 {
        0.5 * self.k_p * w.norm_squared() + 0.5 * xi.norm_squared() + self.epsilon_c * w.dot(xi)
    }

    /// The smallest and largest eigenvalue of K = [[k_p, ε_c], [ε_c, 1]]:
    /// `½k_min‖z‖² ≤ V_c ≤ ½k_max‖z‖²` with ‖z‖² = ‖w‖² + ‖ξ‖² (eq:Vc_bounds).
    pub fn k_eigenvalues(&self) -> (f64, f64) {
        let e = Matrix2::new(self.k_p, self.epsilon_c, self.epsilon_c, 1.0).symmetric_eigenvalues();
        (e.min(), e.max())
    }

    /// (eq:Vc_dot), V̇_c exactly, term by term: with D = A − I, the sum of
    /// `−ε_c k_p‖w‖²`, `−(k_v − ε_c)ξᵀAξ`, `wᵀ((k_p − ε_c k_v)D − ε_c k_v I)ξ`,
    /// `(k_p w + ε_c ξ)ᵀ(Ḃe_i + L̂⁺ν)` and `(ξ + ε_c w)ᵀδ`.
    pub fn derivative(&self, i: &LoopState) -> f64 {
        let (k_p, k_v, e) = (self.k_p, self.k_v, self.epsilon_c);
        let d = i.a - Matrix6::identity();
        let coupling = d * (k_p - e * k_v) - Matrix6::identity() * (e * k_v);
        -e * k_p * i.w.norm_squared() - (k_v - e) * i.xi.dot(&(i.a * i.xi))
            + i.w.dot(&(coupling * i.xi))
            + (i.w * k_p + i.xi * e).dot(&(i.b_dot_e + i.plant))
            + (i.xi + i.w * e).dot(&i.delta)
    }

    /// (eq:Vc_dot_ub), the bound on V̇_c from this instant's norms: the sum of
    /// `−ε_c k_p‖w‖²`, `−(k_v − ε_c)a‖ξ‖²`, `(|k_p − ε_c k_v| d + ε_c k_v)‖w‖‖ξ‖`,
    /// `(k_p‖w‖ + ε_c‖ξ‖)(‖Ḃe_i‖ + ‖L̂⁺ν‖)` and `(‖ξ‖ + ε_c‖w‖)‖δ‖`, with a the smallest
    /// eigenvalue of sym A (the largest if ε_c > k_v) and d = ‖A − I‖₂.
    pub fn derivative_bound(&self, i: &LoopState) -> f64 {
        self.bound_terms(i).iter().sum()
    }

    /// (eq:Vc_dot_ub)'s six terms (spring, damping, coupling, feature motion, plant, law
    /// residual), whose sum is [`Self::derivative_bound`] and whose largest magnitude is the
    /// scale a tolerance on a measured V̇_c is a fraction of.
    pub fn bound_terms(&self, i: &LoopState) -> [f64; 6] {
        let (k_p, k_v, e) = (self.k_p, self.k_v, self.epsilon_c);
        let (a_low, a_high, d) = mismatch(&i.a);
        let a = if k_v >= e { a_low } else { a_high };
        let (w, xi) = (i.w.norm(), i.xi.norm());
        [
            -e * k_p * w * w,
            -(k_v - e) * a * xi * xi,
            ((k_p - e * k_v).abs() * d + e * k_v) * w * xi,
            (k_p * w + e * xi) * i.b_dot_e.norm(),
            (k_p * w + e * xi) * i.plant.norm(),
            (xi + e * w) * i.delta.norm(),
        ]
    }

    /// (eq:Vc_gain_cond): λ_c, the smaller eigenvalue of
    /// `M_c = [[ε_c k_p, −c/2], [−c/2, (k_v − ε_c)a̲ − ε_c ι r_e]]`,
    /// `c = |k_p − ε_c k_v| d̄ + ε_c k_v + k_p ι r_e`, over a region where
    /// `λ_min(sym A) ≥ a̲`, `‖A − I‖ ≤ d̄`, `‖Ḃe_i‖ ≤ ι‖ξ‖‖e_i‖` and `‖e_i‖ ≤ r_e`.
    /// Then `V̇_c ≤ −λ_c‖z‖² + (‖ξ‖ + ε_c‖w‖)‖δ‖ + (k_p‖w‖ + ε_c‖ξ‖)‖L̂⁺ν‖` there, for ε_c in its
    /// range ([`Self::is_valid`]; the damping term needs ε_c < k_v).
    pub fn lambda_c(&self, a_lower: f64, d_bar: f64, iota_r: f64) -> f64 {
        let (k_p, k_v, e) = (self.k_p, self.k_v, self.epsilon_c);
        let c = (k_p - e * k_v).abs() * d_bar + e * k_v + k_p * iota_r;
        Matrix2::new(
            e * k_p,
            -c / 2.0,
            -c / 2.0,
            (k_v - e) * a_lower - e * iota_r,
        )
        .symmetric_eigenvalues()
        .min()
    }

    /// (eq:Vc_dot_ub2): β_c = λ_c/k_max and η_c = g²/(2λ_c) with
    /// g = √(1 + ε_c²)δ̄ + √(k_p² + ε_c²)ν̄ (‖δ‖ ≤ δ̄, ‖L̂⁺ν‖ ≤ ν̄), so that
    /// `V̇_c ≤ −β_c V_c + η_c` (by Cauchy–Schwarz `‖ξ‖ + ε_c‖w‖ ≤ √(1 + ε_c²)‖z‖` and
    /// `k_p‖w‖ + ε_c‖ξ‖ ≤ √(k_p² + ε_c²)‖z‖`, Young's inequality `g‖z‖ ≤ λ_c‖z‖²/2 + g²/(2λ_c)`,
    /// and `‖z‖² ≥ 2V_c/k_max`). `None` unless λ_c > 0.
    pub fn decay(&self, lambda_c: f64, delta_bar: f64, nu_bar: f64) -> Option<(f64, f64)> {
        (lambda_c > 0.0).then(|| {
            let (_, k_max) = self.k_eigenvalues();
            let e2 = self.epsilon_c.powi(2);
            let g = (1.0 + e2).sqrt() * delta_bar + (self.k_p.powi(2) + e2).sqrt() * nu_bar;
            (lambda_c / k_max, g * g / (2.0 * lambda_c))
        })
    }
}

/// w = L̂⁺(s, Z*)(s − s*), the image error as the law's pseudo-inverse sees it: V_c's position
/// coordinate.
pub fn twist_error(ibvs: &Ibvs, s: &FeatureVector) -> Vector6<f64> {
    ibvs::pseudo_inverse(&ibvs.interaction_estimate(s)) * (s - ibvs.s_star)
}

/// The loop's state for (eq:Vc_dot) at the true features `s` (depths `depths`), camera twist
/// `xi` and the applied camera acceleration `xi_dot` (camera frame), for the law `ibvs`. With
/// the features' measured rate `e_i_rate`, ν = ė_i − L_iξ and Ḃe_i along that ṡ, so that
/// ẇ = Aξ + Ḃe_i + L̂⁺ν holds exactly; without it, an ideal plant (ν = 0, ṡ = L_iξ). Ḃe_i is a
/// central difference of L̂⁺.
pub fn loop_state(
    ibvs: &Ibvs,
    s: &FeatureVector,
    depths: &[f64; POINTS],
    xi: &Vector6<f64>,
    xi_dot: &Vector6<f64>,
    e_i_rate: Option<&FeatureVector>,
) -> LoopState {
    let b = |s: &FeatureVector| ibvs::pseudo_inverse(&ibvs.interaction_estimate(s));
    let l_pinv = b(s);
    let l = ibvs::interaction_matrix(s, depths);
    let e = s - ibvs.s_star;
    let w = l_pinv * e;
    let a = l_pinv * l;
    let model_rate = l * xi;
    let s_dot = e_i_rate.copied().unwrap_or(model_rate);
    let b_dot_e = match s_dot.norm() {
        0.0 => Vector6::zeros(),
        speed => {
            // A step of 1e-7 in the image, normalised coordinates (≈ 1e-4 px).
            let h = 1e-7 / speed;
            (b(&(s + s_dot * h)) - b(&(s - s_dot * h))) * e / (2.0 * h)
        }
    };
    LoopState {
        w,
        xi: *xi,
        a,
        b_dot_e,
        plant: l_pinv * (s_dot - model_rate),
        delta: xi_dot + w * ibvs.k_p + a * xi * ibvs.k_v,
    }
}

/// The smallest and largest eigenvalue of sym A, and ‖A − I‖₂.
fn mismatch(a: &Matrix6<f64>) -> (f64, f64, f64) {
    let sym = (a + a.transpose()) * 0.5;
    let eigen = sym.symmetric_eigenvalues();
    let d = (a - Matrix6::identity()).singular_values().max();
    (eigen.min(), eigen.max(), d)
}

/// The corrected Theorem 1's constants so far, each estimated as the extreme over the run's
/// IBVS samples (as the paper's are: the local region is the region the run explored).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CorrectedConstants {
    /// The function they are of.
    pub lyapunov: CorrectedLyapunov,
    /// IBVS samples taken.
    pub samples: u64,
    /// a̲ = inf λ_min(sym L̂⁺L_i) (Assumption 3: > 0).
    pub a_lower: f64,
    /// d̄ = sup ‖L̂⁺L_i − I‖₂ (0 when Z = Z*).
    pub d_bar: f64,
    /// ι = sup ‖Ḃe_i‖/(‖ξ‖‖e_i‖).
    pub iota: f64,
    /// r_e = sup ‖e_i‖: the region's radius in the image.
    pub r_e: f64,
    /// δ̄ = sup ‖δ‖ (the corrected Assumption 1).
    pub delta_bar: f64,
    /// ν̄ = sup ‖L̂⁺ν‖ (the plant realises the twist up to ν̄).
    pub nu_bar: f64,
    /// m̲_c = inf (‖w‖² + ‖ξ‖²)/‖x‖².
    pub m_lower: f64,
    /// m̄_c = sup (‖w‖² + ‖ξ‖²)/‖x‖².
    pub m_upper: f64,
    /// λ_c of (eq:Vc_gain_cond) with these constants.
    pub lambda_c: f64,
    /// β_c of (eq:Vc_dot_ub2), when λ_c > 0.
    pub beta_c: Option<f64>,
    /// η_c of (eq:Vc_dot_ub2), when λ_c > 0.
    pub eta_c: Option<f64>,
    /// γ̲_c = ½k_min m̲_c: V_c ≥ γ̲_c‖x‖².
    pub gamma_lower: f64,
    /// γ̄_c = ½k_max m̄_c: V_c ≤ γ̄_c‖x‖².
    pub gamma_upper: f64,
}

/// What one IBVS sample gives the corrected theorem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectedSample {
    /// The loop's state, of the true features.
    pub state: LoopState,
    /// ‖e_i‖ of the true features.
    pub e_i_norm: f64,
    /// ‖x‖ of the common state.
    pub x_norm: f64,
}

/// The numbers of one IBVS sample that the constants are extremes of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measures {
    /// λ_min(sym A).
    pub a_lower: f64,
    /// ‖A − I‖₂.
    pub d: f64,
    /// ‖Ḃe_i‖/(‖ξ‖‖e_i‖), when ξ, e_i ≠ 0.
    pub iota: Option<f64>,
    /// ‖e_i‖.
    pub e_i_norm: f64,
    /// ‖δ‖.
    pub delta: f64,
    /// ‖L̂⁺ν‖.
    pub nu: f64,
    /// (‖w‖² + ‖ξ‖²)/‖x‖², when x ≠ 0.
    pub m_ratio: Option<f64>,
}

impl Measures {
    /// Of one sample.
    pub fn of(s: &CorrectedSample) -> Self {
        let i = &s.state;
        let (a_lower, _, d) = mismatch(&i.a);
        let xi_e = i.xi.norm() * s.e_i_norm;
        Self {
            a_lower,
            d,
            iota: (xi_e > 0.0).then(|| i.b_dot_e.norm() / xi_e),
            e_i_norm: s.e_i_norm,
            delta: i.delta.norm(),
            nu: i.plant.norm(),
            m_ratio: (s.x_norm > 0.0)
                .then(|| (i.w.norm_squared() + i.xi.norm_squared()) / s.x_norm.powi(2)),
        }
    }
}

impl CorrectedConstants {
    /// Nothing observed yet.
    pub fn new(lyapunov: CorrectedLyapunov) -> Self {
        Self {
            lyapunov,
            samples: 0,
            a_lower: f64::INFINITY,
            d_bar: 0.0,
            iota: 0.0,
            r_e: 0.0,
            delta_bar: 0.0,
            nu_bar: 0.0,
            m_lower: f64::INFINITY,
            m_upper: 0.0,
            lambda_c: f64::NAN,
            beta_c: None,
            eta_c: None,
            gamma_lower: f64::NAN,
            gamma_upper: f64::NAN,
        }
    }

    /// Take one IBVS sample's measures.
    pub fn observe(&mut self, m: &Measures) {
        self.samples += 1;
        self.a_lower = min(self.a_lower, m.a_lower);
        self.d_bar = max(self.d_bar, m.d);
        if let Some(iota) = m.iota {
            self.iota = max(self.iota, iota);
        }
        self.r_e = max(self.r_e, m.e_i_norm);
        self.delta_bar = max(self.delta_bar, m.delta);
        self.nu_bar = max(self.nu_bar, m.nu);
        if let Some(ratio) = m.m_ratio {
            self.m_lower = min(self.m_lower, ratio);
            self.m_upper = max(self.m_upper, ratio);
        }
        self.derive();
    }

    /// λ_c, β_c, η_c and γ_c from the extremes so far.
    fn derive(&mut self) {
        let l = &self.lyapunov;
        // Out of ε_c's range V_c is not positive definite: no λ_c (NaN fails every check).
        self.lambda_c = if l.is_valid() {
            l.lambda_c(self.a_lower, self.d_bar, self.iota * self.r_e)
        } else {
            f64::NAN
        };
        let decay = l.decay(self.lambda_c, self.delta_bar, self.nu_bar);
        self.beta_c = decay.map(|(beta, _)| beta);
        self.eta_c = decay.map(|(_, eta)| eta);
        let (k_min, k_max) = l.k_eigenvalues();
        self.gamma_lower = 0.5 * k_min * self.m_lower;
        self.gamma_upper = 0.5 * k_max * self.m_upper;
    }

    /// (eq:Vc_error_bound): `V_c(t₀)e^{−β_c(t−t₀)} + (η_c/β_c)(1 − e^{−β_c(t−t₀)})`, when
    /// λ_c > 0.
    pub fn envelope(&self, v_start: f64, elapsed: f64) -> Option<f64> {
        let (beta, eta) = (self.beta_c?, self.eta_c?);
        let decay = (-beta * elapsed).exp();
        Some(v_start * decay + eta / beta * (1.0 - decay))
    }

    /// The corrected Theorem 1's ultimate bound on ‖x‖: `√(η_c/(β_c γ̲_c))` (from
    /// limsup V_c ≤ η_c/β_c), when λ_c > 0 and γ̲_c > 0.
    pub fn ultimate_bound(&self) -> Option<f64> {
        let (beta, eta) = (self.beta_c?, self.eta_c?);
        (self.gamma_lower > 0.0).then(|| (eta / (beta * self.gamma_lower)).sqrt())
    }

    /// How far ‖x‖ can reach in an IBVS interval that starts at V_c = `v_start`, by the
    /// envelope (eq:Vc_error_bound) and V_c ≥ γ̲_c‖x‖²: `√(max{V_c(t₀), η_c/β_c}/γ̲_c)`
    /// (`docs/theorem1.md`, "No run can certify Condition III"), when λ_c > 0 and γ̲_c > 0.
    pub fn reach(&self, v_start: f64) -> Option<f64> {
        let (beta, eta) = (self.beta_c?, self.eta_c?);
        (self.gamma_lower > 0.0).then(|| (v_start.max(eta / beta) / self.gamma_lower).sqrt())
    }
}

#[cfg(test)]
mod tests;
