//! The gain conditions (eq:DMP_gain_cond) and (eq:IBVS_gain_cond) of a controller, each a type
//! formatted once: the start-up report prints them per law, the workbench one per line.

use super::{Message, Topic};
use dmp_ibvs_control::controller::SwitchedController;
use dmp_ibvs_control::ibvs;
use dmp_ibvs_control::state::DmpGainCheck;
use std::fmt;

/// One condition of (eq:DMP_gain_cond) or (eq:IBVS_gain_cond), with the numbers it names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GainCondition {
    /// α_v = 4β_v.
    CriticallyDampedV,
    /// α_ω = 4β_ω.
    CriticallyDampedW,
    /// ε₂ within (0, its bound).
    Epsilon2InRange {
        /// ε₂.
        epsilon_2: f64,
        /// The bound √(4τ²λ_min(Γ)).
        bound: f64,
    },
    /// β_v > 3ε₂/8τ.
    BetaVLargeEnough,
    /// β_ω > 3ε₂/8τ.
    BetaWLargeEnough,
    /// P_d > 0.
    PdPositiveDefinite,
    /// λ_v > 0 at the controller's ε₁.
    LambdaV {
        /// λ_v.
        lambda_v: f64,
        /// ε₁.
        epsilon_1: f64,
    },
    /// Some ε₁ gives λ_v > 0.
    SomeEpsilon1 {
        /// The largest λ_v found.
        lambda_v: f64,
        /// The ε₁ it was found at.
        epsilon_1: f64,
    },
}

impl fmt::Display for GainCondition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            GainCondition::CriticallyDampedV => write!(f, "(eq:DMP_gain_cond) α_v = 4β_v"),
            GainCondition::CriticallyDampedW => write!(f, "(eq:DMP_gain_cond) α_ω = 4β_ω"),
            GainCondition::Epsilon2InRange { epsilon_2, bound } => {
                write!(f, "(eq:DMP_gain_cond) ε₂ = {epsilon_2} in (0, {bound:.3})")
            }
            GainCondition::BetaVLargeEnough => write!(f, "(eq:DMP_gain_cond) β_v > 3ε₂/8τ"),
            GainCondition::BetaWLargeEnough => write!(f, "(eq:DMP_gain_cond) β_ω > 3ε₂/8τ"),
            GainCondition::PdPositiveDefinite => write!(f, "(eq:DMP_gain_cond) P_d > 0"),
            GainCondition::LambdaV {
                lambda_v,
                epsilon_1,
            } => write!(
                f,
                "(eq:IBVS_gain_cond) λ_v = {lambda_v:.4} > 0 at the scene's ε₁ = {epsilon_1}"
            ),
            GainCondition::SomeEpsilon1 {
                lambda_v,
                epsilon_1,
            } => write!(
                f,
                "(eq:IBVS_gain_cond) some ε₁ gives λ_v > 0 (best λ_v = {lambda_v:.4} at ε₁ = {epsilon_1:.3})"
            ),
        }
    }
}

/// Each condition of (eq:DMP_gain_cond) and (eq:IBVS_gain_cond) on its own, and whether it
/// holds: the workbench shows them beside its sliders.
pub fn gain_conditions(controller: &SwitchedController) -> Vec<(GainCondition, bool)> {
    let epsilon_2 = controller.params().epsilon_2;
    let dmp = DmpGainCheck::new(&controller.weights().gains, epsilon_2);
    let ibvs = ibvs::gain_check(controller.ibvs());
    vec![
        (GainCondition::CriticallyDampedV, dmp.critically_damped_v),
        (GainCondition::CriticallyDampedW, dmp.critically_damped_w),
        (
            GainCondition::Epsilon2InRange {
                epsilon_2,
                bound: dmp.epsilon_2_bound,
            },
            dmp.epsilon_2_in_range,
        ),
        (GainCondition::BetaVLargeEnough, dmp.beta_v_large_enough),
        (GainCondition::BetaWLargeEnough, dmp.beta_w_large_enough),
        (GainCondition::PdPositiveDefinite, dmp.p_d_positive_definite),
        (
            GainCondition::LambdaV {
                lambda_v: ibvs.lambda_v,
                epsilon_1: controller.ibvs().epsilon_1,
            },
            ibvs.lambda_v > 0.0,
        ),
        (
            GainCondition::SomeEpsilon1 {
                lambda_v: ibvs.best_lambda_v,
                epsilon_1: ibvs.best_epsilon_1,
            },
            ibvs.best_lambda_v > 0.0,
        ),
    ]
}

/// Start-up messages: the gain conditions (eq:DMP_gain_cond) and (eq:IBVS_gain_cond), one per
/// law, each marked as holding or not.
pub fn gain_report(controller: &SwitchedController) -> Vec<Message> {
    let epsilon_2 = controller.params().epsilon_2;
    let dmp = DmpGainCheck::new(&controller.weights().gains, epsilon_2);
    let check = ibvs::gain_check(controller.ibvs());
    vec![
        Message {
            topic: Topic::Gains,
            text: format!(
                "DMP gain condition (eq:DMP_gain_cond): α_v = 4β_v {}, α_ω = 4β_ω {}, ε₂ = {} in (0, {:.3}) {}, β_v > 3ε₂/8τ {}, β_ω > 3ε₂/8τ {}, P_d > 0 {}",
                dmp.critically_damped_v,
                dmp.critically_damped_w,
                epsilon_2,
                dmp.epsilon_2_bound,
                dmp.epsilon_2_in_range,
                dmp.beta_v_large_enough,
                dmp.beta_w_large_enough,
                dmp.p_d_positive_definite
            ),
            holds: dmp.holds(),
        },
        Message {
            topic: Topic::Gains,
            text: format!(
                "IBVS gain condition (eq:IBVS_gain_cond) at s*: k̲ = {:.4}, k̄ = {:.4}, l̄ = {:.4}; λ_v = {:.4} with ε₁ = {} (best over ε₁: λ_v = {:.4} at ε₁ = {:.3})",
                check.k_lower,
                check.k_upper,
                check.l_bar,
                check.lambda_v,
                controller.ibvs().epsilon_1,
                check.best_lambda_v,
                check.best_epsilon_1
            ),
            holds: check.lambda_v > 0.0,
        },
    ]
}
