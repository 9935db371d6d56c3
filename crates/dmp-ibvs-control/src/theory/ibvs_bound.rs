//! IBVS's stability constants (Theorem 1's proof), estimated along a run, and the envelope of
//! (eq:IBVS_error_bound).
//!
//! What the paper defines from quantities a run can measure is measured here: χ = ė_i − ė̂_i
//! (Assumption 1) and its running supremum χ̄, λ_v of (eq:IBVS_gain_cond) with k̲, k̄, l̄ taken
//! over s* and every IBVS sample, the smallest eigenvalue of sym{L̂⁺L} (Assumption 3). What it defines as a supremum over the
//! local region is *estimated* as the supremum over the run's IBVS samples so far: m̄ (its
//! ῡ₁ from ‖ρ‖²/‖x‖²), γ̲_v and γ̄_v (from P_v = JᵀQJ, its υ₂ from V_v − xᵀP_v x).
//! `J = blockdiag(J₁, J₂)` of (eq:IBVS_Taylor_Series) is taken at x = 0, where R = I and
//! J₁ = J₂ = L_i(s*, Z*) (the camera frame is the goal frame there).

use super::{max, min};
use crate::features::FeatureVector;
use crate::ibvs::{self, Ibvs, IbvsGainCheck, InteractionMatrix};
use crate::state::CommonState;
use nalgebra::{SMatrix, SVector};

/// What one IBVS sample gives Theorem 1: the true and estimated features and rates.
pub struct IbvsSample<'a> {
    /// The measured features the controller uses (L̂_i is built at them).
    pub s: &'a FeatureVector,
    /// The true (projected) features and their depths.
    pub s_true: &'a FeatureVector,
    /// Depths Z of the true features, metres.
    pub depths: &'a [f64; 4],
    /// ė_i of the plant.
    pub e_i_rate: &'a FeatureVector,
    /// ė̂_i of the estimator.
    pub e_i_rate_estimate: &'a FeatureVector,
    /// x = [e_p; ξ_{c*}].
    pub x: &'a CommonState,
}

/// Theorem 1's constants so far.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IbvsConstants {
    /// (eq:IBVS_gain_cond) at s* (L_i = L̂_i there).
    pub at_goal: IbvsGainCheck,
    /// IBVS samples taken.
    pub samples: u64,
    /// k̲: the smallest over s* and the run, with L_i at the true features and depths.
    pub k_lower: f64,
    /// k̄: the largest over s* and the run.
    pub k_upper: f64,
    /// l̄: the largest ‖(L̂⁺)ᵀL̂⁺‖ over s* and the run.
    pub l_bar: f64,
    /// λ_v of (eq:IBVS_gain_cond) with these k̲, k̄, l̄ and the scene's ε₁.
    pub lambda_v: f64,
    /// The smallest eigenvalue of sym{L̂⁺L_i} along the run (Assumption 3: > 0).
    pub lhat_plus_l_min: Option<f64>,
    /// χ̄ = sup ‖ė_i − ė̂_i‖ over the IBVS samples (Assumption 1).
    pub chi_bar: Option<f64>,
    /// m̲ = λ_min(JᵀJ).
    pub m_lower: f64,
    /// m̄ = λ_max(JᵀJ) + ῡ₁, estimated.
    pub m_upper: f64,
    /// γ̲_v = inf λ_min(P_v), estimated.
    pub gamma_v_lower: Option<f64>,
    /// γ̄_v = sup λ_max(P_v) + υ₂, estimated (each supremum on its own).
    pub gamma_v_upper: Option<f64>,
    /// ε̄ = max{1, ε₁/2}.
    pub epsilon_bar: f64,
    /// β₁ = λ_v m̲/4.
    pub beta_1: f64,
    /// η = 2m̄(ε̄k̄k_vχ̄)²/(λ_v m̲) (with χ̄ = 0 before the first IBVS sample).
    pub eta: f64,
}

/// What one IBVS sample measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IbvsObservation {
    /// ‖χ‖ = ‖ė_i − ė̂_i‖.
    pub chi: f64,
    /// V_v of the true ρ = [e_i; ė_i].
    pub v_v: f64,
    /// λ_v at this sample's features alone.
    pub lambda_v: f64,
    /// The smallest eigenvalue of sym{L̂⁺L_i} at this sample (Assumption 3: > 0).
    pub lhat_plus_l_min: f64,
}

/// Accumulates Theorem 1's constants over a run's IBVS samples.
#[derive(Debug, Clone)]
pub struct IbvsTheory {
    ibvs: Ibvs,
    /// L_i(s*, Z*) = J₁ = J₂.
    l_star: InteractionMatrix,
    /// sup λ_max(P_v) and sup υ₂, apart.
    p_v_max: Option<f64>,
    upsilon_2: f64,
    /// The constants so far.
    pub constants: IbvsConstants,
}

impl IbvsTheory {
    /// Start with what the goal alone gives.
    pub fn new(ibvs: &Ibvs) -> Self {
        let l_star = ibvs.interaction_estimate(&ibvs.s_star);
        let sigma = l_star.singular_values();
        let at_goal = ibvs::gain_check(ibvs);
        let m_lower = sigma.min().powi(2);
        let mut theory = Self {
            ibvs: ibvs.clone(),
            l_star,
            p_v_max: None,
            upsilon_2: 0.0,
            constants: IbvsConstants {
                samples: 0,
                k_lower: at_goal.k_lower,
                k_upper: at_goal.k_upper,
                l_bar: at_goal.l_bar,
                lambda_v: at_goal.lambda_v,
                at_goal,
                lhat_plus_l_min: None,
                chi_bar: None,
                m_lower,
                m_upper: sigma.max().powi(2),
                gamma_v_lower: None,
                gamma_v_upper: None,
                epsilon_bar: 1f64.max(ibvs.epsilon_1 / 2.0),
                beta_1: f64::NAN,
                eta: f64::NAN,
            },
        };
        theory.derive();
        theory
    }

    /// Take one IBVS sample.
    pub fn observe(&mut self, sample: &IbvsSample) -> IbvsObservation {
        let chi = (sample.e_i_rate - sample.e_i_rate_estimate).norm();
        let l_pinv = ibvs::pseudo_inverse(&self.ibvs.interaction_estimate(sample.s));
        let l_true = ibvs::interaction_matrix(sample.s_true, sample.depths);
        let check = ibvs::gain_check_with(&self.ibvs, &l_true, &l_pinv);
        let product = l_pinv * l_true;
        let assumption_3 = ((product + product.transpose()) * 0.5)
            .symmetric_eigenvalues()
            .min();
        let e_i = sample.s_true - self.ibvs.s_star;
        let v_v = self.ibvs.lyapunov_with(&l_pinv, &e_i, sample.e_i_rate);
        let (p_low, p_high, v_quadratic) = self.p_v(&l_pinv, sample.x);
        let x_norm2 = sample.x.norm_squared();
        let k = &mut self.constants;
        k.samples += 1;
        k.chi_bar = Some(k.chi_bar.map_or(chi, |c| max(c, chi)));
        k.k_lower = min(k.k_lower, check.k_lower);
        k.k_upper = max(k.k_upper, check.k_upper);
        k.l_bar = max(k.l_bar, check.l_bar);
        k.lhat_plus_l_min = Some(
            k.lhat_plus_l_min
                .map_or(assumption_3, |m| min(m, assumption_3)),
        );
        k.gamma_v_lower = Some(k.gamma_v_lower.map_or(p_low, |g| min(g, p_low)));
        self.p_v_max = Some(self.p_v_max.map_or(p_high, |g| max(g, p_high)));
        if x_norm2 > 0.0 {
            let rho2 = e_i.norm_squared() + sample.e_i_rate.norm_squared();
            k.m_upper = max(k.m_upper, rho2 / x_norm2);
            self.upsilon_2 = max(self.upsilon_2, (v_v - v_quadratic) / x_norm2);
        }
        self.derive();
        IbvsObservation {
            chi,
            v_v,
            lambda_v: check.lambda_v,
            lhat_plus_l_min: assumption_3,
        }
    }

    /// V_v of the true ρ = [e_i; ė_i] (`s_true` and `e_i_rate` of the plant), with L̂⁺ at the
    /// measured features `s`: what [`Self::observe`] computes, for a sample outside IBVS.
    pub fn lyapunov(
        &self,
        s: &FeatureVector,
        s_true: &FeatureVector,
        e_i_rate: &FeatureVector,
    ) -> f64 {
        let l_pinv = ibvs::pseudo_inverse(&self.ibvs.interaction_estimate(s));
        self.ibvs
            .lyapunov_with(&l_pinv, &(s_true - self.ibvs.s_star), e_i_rate)
    }

    /// λ_v, γ̄_v, β₁ and η from the suprema and infima so far.
    fn derive(&mut self) {
        let k = &mut self.constants;
        k.lambda_v = ibvs::lambda_v(
            &self.ibvs,
            self.ibvs.epsilon_1,
            k.k_lower,
            k.k_upper,
            k.l_bar,
        );
        k.gamma_v_upper = self.p_v_max.map(|p| p + self.upsilon_2);
        k.beta_1 = k.lambda_v * k.m_lower / 4.0;
        let chi_bar = k.chi_bar.unwrap_or(0.0);
        k.eta = 2.0 * k.m_upper * (k.epsilon_bar * k.k_upper * self.ibvs.k_v * chi_bar).powi(2)
            / (k.lambda_v * k.m_lower);
    }

    /// λ_min and λ_max of P_v = JᵀQJ, and xᵀP_v x. With J = blockdiag(L*, L*) and
    /// Q = K ⊗ M (K = [[½, ε₁/4], [ε₁/4, ½]], M = (L̂⁺)ᵀL̂⁺), P_v = K ⊗ (L*ᵀML*), whose
    /// eigenvalues are the products of K's and L*ᵀML*'s.
    fn p_v(&self, l_pinv: &ibvs::InteractionPseudoInverse, x: &CommonState) -> (f64, f64, f64) {
        let n: SMatrix<f64, 6, 6> = (l_pinv * self.l_star).transpose() * (l_pinv * self.l_star);
        let eigen = n.symmetric_eigenvalues();
        let e1 = self.ibvs.epsilon_1;
        let products = [0.5 - e1 / 4.0, 0.5 + e1 / 4.0]
            .into_iter()
            .flat_map(|k| [k * eigen.min(), k * eigen.max()]);
        let (low, high) = products.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let j_e: SVector<f64, 8> = self.l_star * x.fixed_rows::<6>(0);
        let j_xi: SVector<f64, 8> = self.l_star * x.fixed_rows::<6>(6);
        let m = l_pinv.transpose() * l_pinv;
        let quadratic = 0.5 * j_e.dot(&(m * j_e))
            + 0.5 * e1 * j_e.dot(&(m * j_xi))
            + 0.5 * j_xi.dot(&(m * j_xi));
        (low, high, quadratic)
    }

    /// (eq:IBVS_error_bound) from an IBVS interval's start `V_v(t₀) = v_v_start`, when its
    /// premise (λ_v > 0, so β₁, η > 0) holds and γ̄_v is known.
    pub fn envelope(&self, v_v_start: f64, elapsed: f64) -> Option<f64> {
        let k = &self.constants;
        let (beta_1, eta, gamma) = (k.beta_1, k.eta, k.gamma_v_upper?);
        if !(beta_1 > 0.0 && eta >= 0.0 && gamma > 0.0) {
            return None;
        }
        let decay = (-beta_1 / gamma * elapsed).exp();
        Some(v_v_start * decay + gamma * eta / beta_1 * (1.0 - decay))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ibvs::IbvsSpec;

    fn goal() -> Ibvs {
        let s_star =
            FeatureVector::from_column_slice(&[-0.1, -0.1, 0.1, -0.1, 0.1, 0.1, -0.1, 0.1]);
        Ibvs::new(&IbvsSpec::default(), s_star, [0.5; 4])
    }

    /// An IBVS sample at the goal features, 1 cm off in x, with the plant's feature rate
    /// `e_i_rate` and an estimate of 0.
    fn observe_at_goal(
        theory: &mut IbvsTheory,
        ibvs: &Ibvs,
        e_i_rate: &FeatureVector,
    ) -> IbvsObservation {
        let mut x = CommonState::zeros();
        x[0] = 0.01;
        theory.observe(&IbvsSample {
            s: &ibvs.s_star,
            s_true: &ibvs.s_star,
            depths: &ibvs.z_star,
            e_i_rate,
            e_i_rate_estimate: &FeatureVector::zeros(),
            x: &x,
        })
    }

    /// At the goal features with the true rate equal to the estimate: χ = 0, λ_v as at s*,
    /// Assumption 3's eigenvalue 1 (L̂⁺L = I), and no envelope since λ_v < 0 (the printed
    /// condition cannot hold).
    #[test]
    fn at_the_goal_chi_is_zero_and_the_envelope_has_no_premise() {
        let ibvs = goal();
        let mut theory = IbvsTheory::new(&ibvs);
        let zero = FeatureVector::zeros();
        let seen = observe_at_goal(&mut theory, &ibvs, &zero);
        assert_eq!((seen.chi, seen.v_v), (0.0, 0.0));
        assert_eq!(theory.lyapunov(&ibvs.s_star, &ibvs.s_star, &zero), seen.v_v);
        let k = &theory.constants;
        assert!((k.lambda_v - k.at_goal.lambda_v).abs() < 1e-9 * k.lambda_v.abs());
        assert!((seen.lambda_v - k.at_goal.lambda_v).abs() < 1e-9 * k.lambda_v.abs());
        assert!((k.lhat_plus_l_min.unwrap_or(f64::NAN) - 1.0).abs() < 1e-9);
        // γ̄_v is known now, so the missing envelope is the false premise's doing.
        assert!(k.gamma_v_upper.is_some_and(|g| g > 0.0), "{k:?}");
        assert!(k.at_goal.lambda_v < 0.0 && k.beta_1 < 0.0);
        assert_eq!(theory.envelope(1.0, 1.0), None);
    }

    /// χ̄ is the largest ‖ė_i − ė̂_i‖ seen, and γ̲_v ≤ γ̄_v.
    #[test]
    fn chi_bar_is_the_running_supremum() {
        let ibvs = goal();
        let mut theory = IbvsTheory::new(&ibvs);
        for size in [0.02, 0.05, 0.01] {
            observe_at_goal(&mut theory, &ibvs, &FeatureVector::from_element(size));
        }
        let k = &theory.constants;
        let expected = FeatureVector::from_element(0.05).norm();
        assert!((k.chi_bar.unwrap_or(f64::NAN) - expected).abs() < 1e-12);
        assert!(k.gamma_v_lower.unwrap_or(f64::NAN) <= k.gamma_v_upper.unwrap_or(f64::NAN));
    }
}
