//! The visual-servo law σ = IBVS runs, beside the paper's: which law, which interaction matrix
//! IBVS uses, and an adaptive gain, as ViSP (`vpServo`, `vpAdaptiveGain`) offers them.
//!
//! - [`ServoLaw::Ibvs`] is the paper's (eq:IBVS_control), the default.
//! - [`ServoLaw::Pbvs`] and [`ServoLaw::TwoHalfD`] are the pose-based laws of [`pose_based`],
//!   each in the acceleration form the switched system needs. They take the target's pose
//!   estimated from the frame's points: without an estimate their features are not usable.
//! - [`InteractionAt`] and [`DepthSource`] choose IBVS's `L̂_i` (ViSP's `vpServo::CURRENT`,
//!   `DESIRED`, `MEAN`): the paper's is `L_i(s_i, Z*)`.
//! - [`AdaptiveGain`] replaces k_p by ViSP's `λ(x) = (λ₀ − λ_∞) e^{−λ'₀ x/(λ₀ − λ_∞)} + λ_∞` of
//!   `x = ‖L̂⁺ e‖_∞`.
//!
//! The theorems' constants are the paper's law's: with another law or `L̂_i` the theory does
//! not apply (see [`ServoSpec::papers_law`]).

use crate::check::{Invalid, check, positive};
use crate::features::{FeatureVector, POINTS};
use crate::ibvs::{InteractionMatrix, interaction_matrix};
use nalgebra::{Isometry3, Vector6};
use serde::Deserialize;

pub mod pose_based;

/// The gain of a law whose error the twist `twist_to_goal = L̂⁺e` removes in a second:
/// `constant`, or the `adaptive` gain of `‖L̂⁺e‖_∞`.
pub fn gain(constant: f64, adaptive: Option<&AdaptiveGain>, twist_to_goal: &Vector6<f64>) -> f64 {
    match adaptive {
        Some(adaptive) => adaptive.gain(twist_to_goal.amax()),
        None => constant,
    }
}

/// The classical velocity law `ξ_c = −λ L̂⁺e` of `twist_to_goal = L̂⁺e` (ViSP's
/// `vpServo::computeControlLaw` for a full-rank eye-in-hand task), the first-order law the
/// acceleration laws are the second-order form of (`tests/visp_four_points.rs` checks it against
/// ViSP's own simulation).
pub fn velocity(twist_to_goal: &Vector6<f64>, lambda: f64) -> Vector6<f64> {
    -lambda * twist_to_goal
}

/// The second-order form of [`velocity`] for a pose-based task, as the paper turns velocity IBVS
/// into (eq:IBVS_control): `ξ̇_c = L_e^{-1}(−k_p e − k_v ė)` with the task's rate `ė = L_e ξ_c`
/// from the camera's twist `xi_c`, that is `ξ̇_c = −k_p L_e^{-1}e − k_v ξ_c`.
pub fn acceleration(
    twist_to_goal: &Vector6<f64>,
    k_p: f64,
    k_v: f64,
    xi_c: &Vector6<f64>,
) -> Vector6<f64> {
    -k_p * twist_to_goal - k_v * xi_c
}

/// The pose-based task of `law` for the target at `camera_from_target` (estimated) and at
/// `goal_from_target` from the goal c*; none for IBVS (it servos on the points) and for 2½D
/// with the target's origin behind a camera.
pub fn pose_task(
    law: ServoLaw,
    camera_from_target: &Isometry3<f64>,
    goal_from_target: &Isometry3<f64>,
) -> Option<pose_based::PoseTask> {
    match law {
        ServoLaw::Ibvs => None,
        ServoLaw::Pbvs => Some(pose_based::pbvs(
            &(goal_from_target * camera_from_target.inverse()),
        )),
        ServoLaw::TwoHalfD => pose_based::two_half_d(camera_from_target, goal_from_target),
    }
}

/// The law σ = IBVS runs (`servo.law`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    Deserialize,
    serde::Serialize,
    strum::Display,
    strum::IntoStaticStr,
    strum::EnumIter,
)]
pub enum ServoLaw {
    /// The paper's image-based law (eq:IBVS_control) on the points' image coordinates.
    #[default]
    #[serde(rename = "ibvs")]
    #[strum(serialize = "ibvs")]
    Ibvs,
    /// Position-based: the camera's pose relative to the goal, `(t, θu)` of `T_c^{c*}`.
    #[serde(rename = "pbvs")]
    #[strum(serialize = "pbvs")]
    Pbvs,
    /// 2½D (Malis): the target origin's image point, its log depth ratio and `θu`.
    #[serde(rename = "2.5d")]
    #[strum(serialize = "2.5d")]
    TwoHalfD,
}

/// Where IBVS's `L̂_i` is evaluated (`servo.interaction`; ViSP's `vpServo::CURRENT`, `DESIRED`,
/// `MEAN`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize, strum::Display,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum InteractionAt {
    /// At the current features `s_i` (the paper).
    #[default]
    Current,
    /// At the goal features `s*` with `Z*`: one constant matrix.
    Desired,
    /// The mean of the current and the desired matrices, `½(L_i(s_i, Z) + L_i(s*, Z*))`.
    Mean,
}

/// The depths of the current points in IBVS's `L̂_i` (`servo.depth`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize, strum::Display,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum DepthSource {
    /// The goal's constant depths Z* (the paper).
    #[default]
    ZStar,
    /// Each point's depth from the target's pose estimated in the frame (ViSP's `CURRENT`
    /// with the depth a pose estimate gives its `vpFeaturePoint`s).
    Estimated,
}

/// ViSP's adaptive gain, `λ(x) = a e^{−b x} + c` with `a = λ(0) − λ(∞)`, `b = λ'(0)/a`,
/// `c = λ(∞)` (`vpAdaptiveGain::initStandard`), of `x = ‖L̂⁺e‖_∞` (`vpServo::computeControlLaw`
/// evaluates it on `e1 = J⁺e`). ViSP calls `λ'(0)` the slope at zero; the function's slope
/// there is `−λ'(0)` (the gain falls from λ(0) as the error grows).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveGain {
    /// λ(0), the gain at a vanishing error.
    pub at_zero: f64,
    /// λ(∞), the gain at a large error.
    pub at_infinity: f64,
    /// λ'(0), as ViSP names the rate the gain falls at zero.
    pub slope_at_zero: f64,
}

impl AdaptiveGain {
    /// λ(x).
    pub fn gain(&self, x: f64) -> f64 {
        let a = self.at_zero - self.at_infinity;
        if a.abs() <= f64::EPSILON {
            return self.at_infinity;
        }
        a * (-self.slope_at_zero / a * x).exp() + self.at_infinity
    }

    /// The first parameter out of its range, under `key` (`servo.adaptive_gain`).
    pub fn check(&self, key: &str) -> Result<(), Invalid> {
        positive(self.at_zero, &format!("{key}.at_zero"))?;
        positive(self.at_infinity, &format!("{key}.at_infinity"))?;
        positive(self.slope_at_zero, &format!("{key}.slope_at_zero"))?;
        check(
            self.at_infinity <= self.at_zero,
            format!("{key}.at_infinity"),
            format!(
                "must be at most at_zero = {} (the gain falls as the error grows), got {}",
                self.at_zero, self.at_infinity
            ),
        )
    }
}

/// The visual-servo law and its options (`[servo]` of a scene).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoSpec {
    /// The law.
    pub law: ServoLaw,
    /// IBVS's `L̂_i`: where it is evaluated.
    pub interaction: InteractionAt,
    /// IBVS's `L̂_i`: the current points' depths.
    pub depth: DepthSource,
    /// An adaptive k_p instead of the constant one; none is the paper's constant gain.
    pub adaptive_gain: Option<AdaptiveGain>,
}

impl ServoSpec {
    /// The first parameter out of its range, named by its key; an option that would be
    /// ignored (IBVS's with another law, the estimated depth with the desired matrix) is
    /// refused.
    pub fn check(&self) -> Result<(), Invalid> {
        if let Some(gain) = &self.adaptive_gain {
            gain.check("servo.adaptive_gain")?;
        }
        let own_matrix = |key: &str| {
            check(
                self.law == ServoLaw::Ibvs,
                key,
                format!(
                    "chooses IBVS's interaction matrix; servo.law = \"{}\" has its own",
                    self.law
                ),
            )
        };
        if self.interaction != InteractionAt::Current {
            own_matrix("servo.interaction")?;
        }
        if self.depth != DepthSource::ZStar {
            own_matrix("servo.depth")?;
        }
        check(
            !(self.interaction == InteractionAt::Desired && self.depth == DepthSource::Estimated),
            "servo.depth",
            "the desired matrix L_i(s*, Z*) has no current depths to estimate",
        )
    }

    /// The paper's law as it writes it: IBVS at the current features with Z* and a constant
    /// k_p, the law the theorems' constants are for.
    pub fn papers_law(&self) -> bool {
        *self == Self::default()
    }

    /// Whether the law needs the target's pose estimated in each frame (a frame without one
    /// is not usable).
    pub fn needs_pose(&self) -> bool {
        self.law != ServoLaw::Ibvs || self.depth == DepthSource::Estimated
    }

    /// Why the theorems do not apply to this law, when they do not.
    pub fn theory_not_applicable(&self) -> Option<String> {
        if self.papers_law() {
            return None;
        }
        let mut differs = Vec::new();
        if self.law != ServoLaw::Ibvs {
            differs.push(format!("servo.law = \"{}\"", self.law));
        }
        if self.interaction != InteractionAt::Current {
            differs.push(format!("servo.interaction = \"{}\"", self.interaction));
        }
        if self.depth != DepthSource::ZStar {
            differs.push(format!("servo.depth = \"{}\"", self.depth));
        }
        if self.adaptive_gain.is_some() {
            differs.push("servo.adaptive_gain".to_owned());
        }
        Some(format!(
            "the theorems are derived for the paper's IBVS law (L̂ at s with Z*, a constant k_p); this run has {}",
            differs.join(", ")
        ))
    }
}

/// IBVS's `L̂_i` at `s` as `spec` chooses it: `L_i(s, Z)` with `Z` the goal's `z_star` or the
/// `estimated` depths, `L_i(s*, Z*)`, or their mean. The estimated depths are used only with
/// [`DepthSource::Estimated`] (and must then be given: none falls back on Z*).
pub fn ibvs_interaction(
    spec: &ServoSpec,
    s: &FeatureVector,
    s_star: &FeatureVector,
    z_star: &[f64; POINTS],
    estimated: Option<&[f64; POINTS]>,
) -> InteractionMatrix {
    let depths = match (spec.depth, estimated) {
        (DepthSource::Estimated, Some(depths)) => depths,
        _ => z_star,
    };
    match spec.interaction {
        InteractionAt::Current => interaction_matrix(s, depths),
        InteractionAt::Desired => interaction_matrix(s_star, z_star),
        InteractionAt::Mean => {
            (interaction_matrix(s, depths) + interaction_matrix(s_star, z_star)) * 0.5
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ViSP's documented form: λ(0) = λ₀, λ → λ_∞, slope −λ'₀ at 0 (a central difference),
    /// and ViSP's tutorial gain (4, 0.4, 30) at a few points by the formula written out.
    #[test]
    fn the_adaptive_gain_has_visps_ends_and_slope() {
        let gain = AdaptiveGain {
            at_zero: 4.0,
            at_infinity: 0.4,
            slope_at_zero: 30.0,
        };
        assert!((gain.gain(0.0) - 4.0).abs() < 1e-15);
        assert!((gain.gain(1e3) - 0.4).abs() < 1e-12);
        let h = 1e-7;
        let slope = (gain.gain(h) - gain.gain(-h)) / (2.0 * h);
        assert!((slope + 30.0).abs() < 1e-5, "slope {slope}");
        for x in [0.01, 0.05, 0.2] {
            let written = 3.6 * (-30.0f64 / 3.6 * x).exp() + 0.4;
            assert!((gain.gain(x) - written).abs() < 1e-14);
        }
    }

    #[test]
    fn a_bad_option_names_its_key() {
        let bad = ServoSpec {
            adaptive_gain: Some(AdaptiveGain {
                at_zero: 1.0,
                at_infinity: 2.0,
                slope_at_zero: 1.0,
            }),
            ..ServoSpec::default()
        };
        assert_eq!(
            bad.check().expect_err("λ(∞) > λ(0)").key,
            "servo.adaptive_gain.at_infinity"
        );
        let mixed = ServoSpec {
            law: ServoLaw::Pbvs,
            interaction: InteractionAt::Mean,
            ..ServoSpec::default()
        };
        assert_eq!(
            mixed.check().expect_err("PBVS has no L̂_i").key,
            "servo.interaction"
        );
        let depth = ServoSpec {
            law: ServoLaw::TwoHalfD,
            depth: DepthSource::Estimated,
            ..ServoSpec::default()
        };
        assert_eq!(
            depth.check().expect_err("2½D has no L̂_i").key,
            "servo.depth"
        );
        let unused = ServoSpec {
            interaction: InteractionAt::Desired,
            depth: DepthSource::Estimated,
            ..ServoSpec::default()
        };
        assert_eq!(
            unused.check().expect_err("no depth to use").key,
            "servo.depth"
        );
        assert!(ServoSpec::default().papers_law() && ServoSpec::default().check().is_ok());
    }

    /// The mean matrix is the mean; desired ignores the current features; the estimated
    /// depths enter only when asked for.
    #[test]
    fn each_interaction_choice_is_the_matrix_it_names() {
        let s = FeatureVector::from_column_slice(&[0.1, 0.2, -0.1, 0.2, -0.1, -0.05, 0.1, -0.1]);
        let s_star = s * 0.5;
        let (z_star, z) = ([0.5; POINTS], [0.9, 1.0, 1.1, 1.2]);
        let spec = |interaction, depth| ServoSpec {
            interaction,
            depth,
            ..ServoSpec::default()
        };
        let at = |spec: ServoSpec| ibvs_interaction(&spec, &s, &s_star, &z_star, Some(&z));
        let current = at(spec(InteractionAt::Current, DepthSource::ZStar));
        assert_eq!(current, interaction_matrix(&s, &z_star));
        let estimated = at(spec(InteractionAt::Current, DepthSource::Estimated));
        assert_eq!(estimated, interaction_matrix(&s, &z));
        let desired = at(spec(InteractionAt::Desired, DepthSource::ZStar));
        assert_eq!(desired, interaction_matrix(&s_star, &z_star));
        let mean = at(spec(InteractionAt::Mean, DepthSource::Estimated));
        assert!((mean - (estimated + desired) / 2.0).amax() < 1e-15);
    }
}
