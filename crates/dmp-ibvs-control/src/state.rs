//! The common state of Eq. (eq:State), `x = [e_p; ξ_{c*}]`, the DMP Lyapunov function
//! (eq:DMP_Lyapunov) and the DMP gain condition (eq:DMP_gain_cond).

use crate::dmp::Gains;
use crate::pose::quaternion_log2;
use nalgebra::{Isometry3, SMatrix, SVector, Vector6};

/// `x ∈ R^12`.
pub type CommonState = SVector<f64, 12>;

/// `e_p = [t_c^{c*}; r]`, `r = 2 log(q_c^{c*})`: the pose error of the camera from the goal.
pub fn pose_error(goal_from_camera: &Isometry3<f64>) -> Vector6<f64> {
    let t = goal_from_camera.translation.vector;
    let r = quaternion_log2(&goal_from_camera.rotation);
    Vector6::new(t.x, t.y, t.z, r.x, r.y, r.z)
}

/// `x = [e_p; ξ_{c*}]`.
pub fn common_state(e_p: &Vector6<f64>, xi_goal: &Vector6<f64>) -> CommonState {
    let mut x = CommonState::zeros();
    x.fixed_rows_mut::<6>(0).copy_from(e_p);
    x.fixed_rows_mut::<6>(6).copy_from(xi_goal);
    x
}

/// `P_d = [[½Γ, ε₂/4 I₆], [ε₂/4 I₆, τ²/2 I₆]]` of (eq:DMP_Lyapunov).
pub fn dmp_lyapunov_matrix(gains: &Gains, epsilon_2: f64) -> SMatrix<f64, 12, 12> {
    let mut p = SMatrix::<f64, 12, 12>::zeros();
    let gamma = gains.gamma();
    for i in 0..6 {
        p[(i, i)] = 0.5 * gamma[i];
        p[(i, i + 6)] = epsilon_2 / 4.0;
        p[(i + 6, i)] = epsilon_2 / 4.0;
        p[(i + 6, i + 6)] = gains.tau * gains.tau / 2.0;
    }
    p
}

/// `V_d = xᵀ P_d x` (eq:DMP_Lyapunov).
pub fn dmp_lyapunov(p_d: &SMatrix<f64, 12, 12>, x: &CommonState) -> f64 {
    x.dot(&(p_d * x))
}

/// The sufficient condition (eq:DMP_gain_cond), term by term.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DmpGainCheck {
    /// α_v = 4 β_v.
    pub critically_damped_v: bool,
    /// α_ω = 4 β_ω.
    pub critically_damped_w: bool,
    /// ε₂ ∈ (0, √(4τ² λ_min(Γ))).
    pub epsilon_2_in_range: bool,
    /// Upper end of that range.
    pub epsilon_2_bound: f64,
    /// β_v > 3ε₂ / (8τ).
    pub beta_v_large_enough: bool,
    /// β_ω > 3ε₂ / (8τ).
    pub beta_w_large_enough: bool,
    /// λ_min(P_d) > 0 (V_d is a Lyapunov function).
    pub p_d_positive_definite: bool,
}

impl DmpGainCheck {
    /// Evaluate (eq:DMP_gain_cond) for `gains` and `ε₂`.
    pub fn new(gains: &Gains, epsilon_2: f64) -> Self {
        let lambda_min_gamma = gains.gamma().min();
        let bound = (4.0 * gains.tau * gains.tau * lambda_min_gamma).sqrt();
        let threshold = 3.0 * epsilon_2 / (8.0 * gains.tau);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
        Self {
            critically_damped_v: close(gains.alpha_v, 4.0 * gains.beta_v),
            critically_damped_w: close(gains.alpha_w, 4.0 * gains.beta_w),
            epsilon_2_in_range: epsilon_2 > 0.0 && epsilon_2 < bound,
            epsilon_2_bound: bound,
            beta_v_large_enough: gains.beta_v > threshold,
            beta_w_large_enough: gains.beta_w > threshold,
            p_d_positive_definite: dmp_lyapunov_matrix(gains, epsilon_2)
                .symmetric_eigenvalues()
                .min()
                > 0.0,
        }
    }

    /// Whether every term holds.
    pub fn holds(&self) -> bool {
        self.critically_damped_v
            && self.critically_damped_w
            && self.epsilon_2_in_range
            && self.beta_v_large_enough
            && self.beta_w_large_enough
            && self.p_d_positive_definite
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(beta_v: f64, beta_w: f64, tau: f64) -> Gains {
        Gains {
            alpha_v: 4.0 * beta_v,
            beta_v,
            alpha_w: 4.0 * beta_w,
            beta_w,
            alpha_zp: 1.0,
            alpha_zo: 1.0,
            tau,
        }
    }

    /// P_d entry by entry as (eq:DMP_Lyapunov) prints it, and V_d = xᵀ P_d x on a hand-made x.
    #[test]
    fn p_d_is_the_papers_block_matrix_and_v_d_its_quadratic_form() {
        let g = gains(2.0, 3.0, 1.5);
        let p = dmp_lyapunov_matrix(&g, 0.4);
        for i in 0..12 {
            for j in 0..12 {
                let expected = match (i < 6, j < 6) {
                    (true, true) if i == j => 0.5 * if i < 3 { 8.0 * 2.0 } else { 12.0 * 3.0 },
                    (true, false) | (false, true) if i % 6 == j % 6 => 0.1,
                    (false, false) if i == j => 1.125,
                    _ => 0.0,
                };
                assert_eq!(p[(i, j)], expected, "P_d[{i}, {j}]");
            }
        }
        // x = e_0 + e_6: V_d = ½Γ_0 + 2·ε₂/4 + τ²/2 = 8 + 0.2 + 1.125.
        let mut x = CommonState::zeros();
        x[0] = 1.0;
        x[6] = 1.0;
        assert!((dmp_lyapunov(&p, &x) - 9.325).abs() < 1e-12);
    }

    /// (eq:DMP_gain_cond) holds for the paper's gains and fails term by term when each of its
    /// conditions is broken.
    #[test]
    fn the_dmp_gain_check_fails_the_term_that_is_broken() {
        // The paper's Experiment 1: α_v = 140, β_v = 35, α_ω = 4, β_ω = 1, τ = 25, ε₂ = 1.
        let paper = Gains {
            alpha_v: 140.0,
            alpha_w: 4.0,
            ..gains(35.0, 1.0, 25.0)
        };
        let check = DmpGainCheck::new(&paper, 1.0);
        assert!(check.holds(), "{check:?}");
        let g = gains(2.0, 3.0, 1.5);
        // ε₂ bound: √(4 τ² λ_min(Γ)) = √(4 · 2.25 · 16) = 12.
        assert!((DmpGainCheck::new(&g, 1.0).epsilon_2_bound - 12.0).abs() < 1e-12);
        assert!(DmpGainCheck::new(&g, 1.0).holds());
        assert!(!DmpGainCheck::new(&g, 12.5).epsilon_2_in_range);
        // β_v > 3ε₂/(8τ) = 0.25 ε₂: ε₂ = 10 needs β > 2.5.
        let check = DmpGainCheck::new(&g, 10.0);
        assert!(
            !check.beta_v_large_enough && check.beta_w_large_enough && check.epsilon_2_in_range
        );
        let mut not_damped = g.clone();
        not_damped.alpha_w = 3.0 * not_damped.beta_w;
        let check = DmpGainCheck::new(&not_damped, 1.0);
        assert!(check.critically_damped_v && !check.critically_damped_w && !check.holds());
    }
}
