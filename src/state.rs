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
