//! The watchdog: a step whose state is not finite, or after which the simulated time did not
//! advance, ends the run with an error that names the quantity and the step. It looks before
//! the resolved rate and the physics take the state: a NaN there loops forever in the
//! Jacobian's SVD or panics in rapier's f32 code.

use crate::world::ArmState;
use crate::world::arm::Joint;
use nalgebra::Vector6;
use std::fmt;

/// What the watchdog found not finite.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Quantity {
    /// One joint's angle or rate, by its URDF name.
    Joint(String),
    /// T_c^w, the camera's pose in the world.
    CameraPose,
    /// The camera Jacobian.
    Jacobian,
    /// The twist the controller commands.
    CommandedTwist,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Joint(name) => write!(f, "joint `{name}`'s angle or rate"),
            Self::CameraPose => f.write_str("the camera's pose"),
            Self::Jacobian => f.write_str("the camera Jacobian"),
            Self::CommandedTwist => f.write_str("the commanded twist"),
        }
    }
}

/// Why the watchdog ended a run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Tripped {
    /// A quantity of the step is NaN or infinite (a URDF or a scene the checks let through,
    /// or a simulation that blew up).
    #[error("step {step} (t = {t:.3} s): {quantity} is not finite; the run was ended")]
    NonFinite {
        /// The control step.
        step: u64,
        /// Its simulated time, s.
        t: f64,
        /// What.
        quantity: Quantity,
    },
    /// The step's physics did not move the simulated time on.
    #[error("step {step}: the simulated time did not advance past t = {t} s; the run was ended")]
    Stalled {
        /// The control step.
        step: u64,
        /// The time it stayed at, s.
        t: f64,
    },
}

/// The arm's state as the plant read it, before anything acts on it.
pub fn arm(state: &ArmState, joints: &[Joint], step: u64, t: f64) -> Result<(), Tripped> {
    let tripped = |quantity| Tripped::NonFinite { step, t, quantity };
    let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
    for (k, (q, qdot)) in state.q.iter().zip(state.qdot.iter()).enumerate() {
        if !(q.is_finite() && qdot.is_finite()) {
            let name = joints
                .get(k)
                .map_or_else(|| format!("#{k}"), |j| j.name.clone());
            return Err(tripped(Quantity::Joint(name)));
        }
    }
    let pose = &state.world_from_camera;
    if !(finite(pose.translation.vector.as_slice()) && finite(pose.rotation.coords.as_slice())) {
        return Err(tripped(Quantity::CameraPose));
    }
    if !finite(state.jacobian.as_slice()) {
        return Err(tripped(Quantity::Jacobian));
    }
    Ok(())
}

/// The twist the controller commands.
pub fn twist(twist: &Vector6<f64>, step: u64, t: f64) -> Result<(), Tripped> {
    match twist.iter().all(|v| v.is_finite()) {
        true => Ok(()),
        false => Err(Tripped::NonFinite {
            step,
            t,
            quantity: Quantity::CommandedTwist,
        }),
    }
}

/// The simulated time after the step's physics. A validated scene takes at least one physics
/// step per control step, so this guards the loop's end (a run's steps are counted by its time)
/// against a world whose clock stopped, rather than anything a scene can write today.
pub fn time(before: f64, after: f64, step: u64) -> Result<(), Tripped> {
    match after > before {
        true => Ok(()),
        false => Err(Tripped::Stalled { step, t: before }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Matrix6xX};

    fn state(q: [f64; 2]) -> ArmState {
        ArmState {
            q: q.to_vec().into(),
            qdot: vec![0.0; 2].into(),
            world_from_camera: Isometry3::identity(),
            jacobian: Matrix6xX::zeros(2),
        }
    }

    fn joints() -> Vec<Joint> {
        ["shoulder", "elbow"]
            .iter()
            .enumerate()
            .map(|(k, name)| Joint {
                name: (*name).to_owned(),
                link: k,
                dof: k,
                lower: -1.0,
                upper: 1.0,
                velocity: 1.0,
            })
            .collect()
    }

    #[test]
    fn a_non_finite_state_is_named_by_its_joint_or_quantity() {
        assert_eq!(arm(&state([0.1, 0.2]), &joints(), 3, 0.1), Ok(()));
        let tripped = arm(&state([0.1, f64::NAN]), &joints(), 3, 0.1).expect_err("NaN");
        assert_eq!(
            tripped,
            Tripped::NonFinite {
                step: 3,
                t: 0.1,
                quantity: Quantity::Joint("elbow".into())
            }
        );
        assert!(tripped.to_string().contains("joint `elbow`"), "{tripped}");
        let mut s = state([0.0, 0.0]);
        s.jacobian[(4, 1)] = f64::INFINITY;
        let tripped = arm(&s, &joints(), 0, 0.0).expect_err("inf");
        assert!(matches!(
            tripped,
            Tripped::NonFinite {
                quantity: Quantity::Jacobian,
                ..
            }
        ));
        let mut s = state([0.0, 0.0]);
        s.world_from_camera.translation.vector.y = f64::NAN;
        let tripped = arm(&s, &joints(), 0, 0.0).expect_err("pose");
        assert!(matches!(
            tripped,
            Tripped::NonFinite {
                quantity: Quantity::CameraPose,
                ..
            }
        ));
        let mut twist_in = Vector6::zeros();
        assert_eq!(twist(&twist_in, 0, 0.0), Ok(()));
        twist_in[5] = f64::NAN;
        assert!(twist(&twist_in, 0, 0.0).is_err());
    }

    #[test]
    fn time_that_does_not_advance_trips_the_watchdog() {
        assert_eq!(time(1.0, 1.0 + 1e-9, 7), Ok(()));
        assert_eq!(time(1.0, 1.0, 7), Err(Tripped::Stalled { step: 7, t: 1.0 }));
        assert!(time(1.0, f64::NAN, 7).is_err());
    }
}
