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

impl GainCondition {
    /// Whether it is one of (eq:DMP_gain_cond)'s (else (eq:IBVS_gain_cond)'s).
    pub fn is_dmp(self) -> bool {
        !matches!(
            self,
            GainCondition::LambdaV { .. } | GainCondition::SomeEpsilon1 { .. }
        )
    }

    /// The equation it belongs to.
    pub fn label(self) -> &'static str {
        if self.is_dmp() {
            "(eq:DMP_gain_cond)"
        } else {
            "(eq:IBVS_gain_cond)"
        }
    }

    /// What it states, with its numbers, without the label.
    pub fn statement(self) -> String {
        match self {
            GainCondition::CriticallyDampedV => "α_v = 4β_v".to_owned(),
            GainCondition::CriticallyDampedW => "α_ω = 4β_ω".to_owned(),
            GainCondition::Epsilon2InRange { epsilon_2, bound } => {
                format!("ε₂ = {epsilon_2} in (0, {bound:.3})")
            }
            GainCondition::BetaVLargeEnough => "β_v > 3ε₂/8τ".to_owned(),
            GainCondition::BetaWLargeEnough => "β_ω > 3ε₂/8τ".to_owned(),
            GainCondition::PdPositiveDefinite => "P_d > 0".to_owned(),
            GainCondition::LambdaV {
                lambda_v,
                epsilon_1,
            } => format!("λ_v = {lambda_v:.4} > 0 at the scene's ε₁ = {epsilon_1}"),
            GainCondition::SomeEpsilon1 {
                lambda_v,
                epsilon_1,
            } => format!("some ε₁ gives λ_v > 0 (best λ_v = {lambda_v:.4} at ε₁ = {epsilon_1:.3})"),
        }
    }
}

impl fmt::Display for GainCondition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.label(), self.statement())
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
/// law, each marked as holding or not: the DMP's conditions one by one, IBVS's with the
/// constants k̲, k̄, l̄ at s* (n/a, with the reason, for a servo law not the paper's).
pub fn gain_report(controller: &SwitchedController) -> Vec<Message> {
    let conditions = gain_conditions(controller);
    let dmp: Vec<&(GainCondition, bool)> = conditions.iter().filter(|(c, _)| c.is_dmp()).collect();
    let listed: Vec<String> = dmp
        .iter()
        .map(|(c, holds)| format!("{} {}", c.statement(), if *holds { "✔" } else { "❌" }))
        .collect();
    let dmp_message = Message {
        topic: Topic::Gains,
        text: format!(
            "DMP gain condition (eq:DMP_gain_cond): {}",
            listed.join(", ")
        ),
        holds: dmp.iter().all(|(_, holds)| *holds),
    };
    if let Some(why) = controller.params().servo.theory_not_applicable() {
        let ibvs_message = Message {
            topic: Topic::Gains,
            text: format!("IBVS gain condition (eq:IBVS_gain_cond): n/a, {why}"),
            holds: true,
        };
        return vec![dmp_message, ibvs_message];
    }
    let check = ibvs::gain_check(controller.ibvs());
    vec![
        dmp_message,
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
