//! The serial chain a scene drives, read from its URDF: the link the camera is mounted on, the
//! joints from the URDF's root to it, and each joint's limits. A robot is its URDF plus the
//! `[robot]` keys; nothing here knows a robot by name.
//!
//! - `robot.camera_link` (default: the URDF's one end link, a link no joint hangs from).
//! - `robot.joints` (default: every revolute or continuous joint on the chain from the root to
//!   the camera link, root first). A list names a subset of those, in chain order; the chain's
//!   other movable joints are held at 0 by their servos, and joints off the chain likewise.
//! - `robot.initial_q`: one angle per actuated joint, inside its limits.

use super::spec::Robot as RobotSpec;
use super::urdf_check::{self, Defect};
use rapier3d_urdf::urdf_rs::{self, JointType, Robot};

/// One actuated joint, as the URDF gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// URDF name.
    pub name: String,
    /// Lower position limit, rad (−∞ for a continuous joint).
    pub lower: f64,
    /// Upper position limit, rad (+∞ for a continuous joint).
    pub upper: f64,
    /// Velocity limit, rad/s.
    pub velocity: f64,
    /// Viscous damping of the joint (`<dynamics damping>`), N·m·s/rad.
    pub damping: f64,
}

/// The chain from the URDF's root link to the camera's link.
#[derive(Debug, Clone)]
pub struct Chain {
    /// The URDF, parsed.
    pub description: Robot,
    /// The link the camera is mounted on.
    pub camera_link: String,
    /// The actuated joints, root first: the order of a joint vector.
    pub joints: Vec<ChainJoint>,
}

/// A robot the `[robot]` keys and its URDF do not describe as a serial chain to a camera.
#[derive(Debug, thiserror::Error)]
pub enum ChainError {
    /// The URDF could not be read or parsed (`robot.urdf`).
    #[error("{file}: cannot load the URDF: {message}")]
    Urdf {
        /// The URDF path.
        file: String,
        /// The reader's or the parser's message (the parser's names the line where it can).
        message: String,
    },
    /// The URDF parses but describes no arm that can be simulated: a non-finite or unphysical
    /// number, a name defined twice, links that are not one tree, a missing mesh.
    #[error("{file}: {defect}")]
    Defect {
        /// The URDF path.
        file: String,
        /// What is wrong, and in which link or joint.
        defect: Defect,
    },
    /// A `[robot]` key does not fit the URDF.
    #[error("{message}")]
    Key {
        /// The dotted key, e.g. `robot.joints`.
        key: &'static str,
        /// What is wrong, naming the URDF's links or joints.
        message: String,
    },
}

impl ChainError {
    /// The scene key the error is about.
    pub fn key(&self) -> &'static str {
        match self {
            Self::Urdf { .. } | Self::Defect { .. } => "robot.urdf",
            Self::Key { key, .. } => key,
        }
    }
}

/// The fewest actuated joints that move a camera in all six directions.
pub const MIN_JOINTS: usize = 6;

fn key_error(key: &'static str, message: String) -> ChainError {
    ChainError::Key { key, message }
}

/// Read the robot's URDF and find its chain as the `[robot]` keys ask.
pub fn read(robot: &RobotSpec) -> Result<Chain, ChainError> {
    let file = robot.urdf.display().to_string();
    let urdf_error = |message: String| ChainError::Urdf {
        file: file.clone(),
        message,
    };
    let text = std::fs::read_to_string(&robot.urdf).map_err(|e| urdf_error(e.to_string()))?;
    let mut description =
        urdf_rs::read_from_string(&text).map_err(|e| urdf_error(e.to_string()))?;
    let dir = robot
        .urdf
        .parent()
        .unwrap_or_else(|| std::path::Path::new("."));
    urdf_check::check(&mut description, &text, dir).map_err(|defect| ChainError::Defect {
        file: file.clone(),
        defect,
    })?;
    let camera_link = camera_link(&description, robot.camera_link.as_deref(), &file)?;
    let on_chain = chain_to(&description, &camera_link);
    let movable: Vec<&urdf_rs::Joint> = on_chain
        .iter()
        .copied()
        .filter(|j| j.joint_type != JointType::Fixed)
        .collect();
    let actuated: Vec<&urdf_rs::Joint> = match &robot.joints {
        None => movable.clone(),
        Some(names) => named_joints(names, &movable, &camera_link)?,
    };
    let mut joints = Vec::with_capacity(actuated.len());
    for joint in actuated {
        joints.push(chain_joint(joint)?);
    }
    if joints.len() < MIN_JOINTS {
        return Err(key_error(
            "robot.joints",
            format!(
                "{} actuated joint(s) on the chain to `{camera_link}` in {file}; the camera needs \
                 at least {MIN_JOINTS} to move in all six directions",
                joints.len()
            ),
        ));
    }
    if robot.initial_q.len() != joints.len() {
        return Err(key_error(
            "robot.initial_q",
            format!(
                "{} value(s) for the {} actuated joints ({})",
                robot.initial_q.len(),
                joints.len(),
                names(&joints)
            ),
        ));
    }
    for (joint, value) in joints.iter().zip(&robot.initial_q) {
        if !(joint.lower..=joint.upper).contains(value) {
            return Err(key_error(
                "robot.initial_q",
                format!(
                    "joint {} = {value} rad lies outside its limits [{}, {}]",
                    joint.name, joint.lower, joint.upper
                ),
            ));
        }
    }
    Ok(Chain {
        description,
        camera_link,
        joints,
    })
}

fn names(joints: &[ChainJoint]) -> String {
    joints
        .iter()
        .map(|j| j.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The named camera link, or the URDF's one end link.
fn camera_link(description: &Robot, named: Option<&str>, file: &str) -> Result<String, ChainError> {
    if let Some(name) = named {
        return if description.links.iter().any(|l| l.name == name) {
            Ok(name.to_owned())
        } else {
            Err(key_error(
                "robot.camera_link",
                format!("link `{name}` is not in {file}"),
            ))
        };
    }
    let ends: Vec<&str> = description
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|name| !description.joints.iter().any(|j| j.parent.link == *name))
        .collect();
    match ends.as_slice() {
        [one] => Ok((*one).to_owned()),
        _ => Err(key_error(
            "robot.camera_link",
            format!(
                "{file} has {} end links ({}): name the camera's",
                ends.len(),
                ends.join(", ")
            ),
        )),
    }
}

/// The joints from the root link to `link`, root first. The walk ends at the root because
/// `urdf_check` made the links one tree (no cycle, one parent per link).
fn chain_to<'a>(description: &'a Robot, link: &str) -> Vec<&'a urdf_rs::Joint> {
    let mut chain = Vec::new();
    let mut child = link;
    while let Some(joint) = description.joints.iter().find(|j| j.child.link == child) {
        chain.push(joint);
        child = &joint.parent.link;
    }
    chain.reverse();
    chain
}

/// `robot.joints` resolved against the chain's movable joints: each on the chain, in order.
fn named_joints<'a>(
    names: &[String],
    movable: &[&'a urdf_rs::Joint],
    camera_link: &str,
) -> Result<Vec<&'a urdf_rs::Joint>, ChainError> {
    let chain: Vec<&str> = movable.iter().map(|j| j.name.as_str()).collect();
    let mut previous: Option<usize> = None;
    let mut out = Vec::with_capacity(names.len());
    for name in names {
        let Some(index) = chain.iter().position(|n| n == name) else {
            return Err(key_error(
                "robot.joints",
                format!(
                    "joint `{name}` is not a movable joint on the chain to `{camera_link}` \
                     (that chain: {})",
                    chain.join(", ")
                ),
            ));
        };
        if previous.is_some_and(|p| index <= p) {
            return Err(key_error(
                "robot.joints",
                format!(
                    "joint `{name}` is out of chain order (root first: {})",
                    chain.join(", ")
                ),
            ));
        }
        previous = Some(index);
        out.push(movable[index]);
    }
    Ok(out)
}

fn chain_joint(joint: &urdf_rs::Joint) -> Result<ChainJoint, ChainError> {
    let (lower, upper) = match joint.joint_type {
        JointType::Revolute => (joint.limit.lower, joint.limit.upper),
        JointType::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        _ => {
            return Err(key_error(
                "robot.joints",
                format!(
                    "joint `{}` is {:?}: only revolute and continuous joints are driven",
                    joint.name, joint.joint_type
                ),
            ));
        }
    };
    let velocity = joint.limit.velocity;
    if !(velocity.is_finite() && velocity > 0.0 && lower < upper) {
        return Err(key_error(
            "robot.joints",
            format!(
                "joint `{}` has no usable limits in the URDF (lower {lower}, upper {upper}, \
                 velocity {velocity})",
                joint.name
            ),
        ));
    }
    Ok(ChainJoint {
        name: joint.name.clone(),
        lower,
        upper,
        velocity,
        damping: joint.dynamics.as_ref().map_or(0.0, |d| d.damping),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn spec(urdf: &str, initial_q: Vec<f64>) -> RobotSpec {
        RobotSpec {
            urdf: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(urdf),
            initial_q,
            ..RobotSpec::default()
        }
    }

    #[test]
    fn baxter_by_default_is_seven_joints_to_its_hand_camera() {
        let chain = read(&spec("assets/baxter_right_arm.urdf", vec![0.0; 7])).expect("chain");
        assert_eq!(chain.camera_link, "right_hand_camera");
        let names: Vec<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2"
            ]
        );
        assert!(chain.joints.iter().all(|j| j.damping == 0.7));
    }

    #[test]
    fn bad_robot_keys_name_the_key_and_what_the_urdf_has() {
        let urdf = "assets/baxter_right_arm.urdf";
        let error = |robot: RobotSpec| read(&robot).expect_err("refused");
        let e = error(RobotSpec {
            camera_link: Some("flange".into()),
            ..spec(urdf, vec![0.0; 7])
        });
        assert_eq!(e.key(), "robot.camera_link");
        assert!(e.to_string().contains("link `flange` is not in"), "{e}");
        let e = error(RobotSpec {
            joints: Some(vec!["right_s1".into(), "right_s0".into()]),
            ..spec(urdf, vec![0.0; 2])
        });
        assert!(e.to_string().contains("out of chain order"), "{e}");
        let e = error(RobotSpec {
            joints: Some(vec!["right_hand".into()]),
            ..spec(urdf, vec![0.0])
        });
        assert!(
            e.to_string().contains("not a movable joint on the chain"),
            "{e}"
        );
        let e = error(spec(urdf, vec![0.0; 6]));
        assert_eq!(e.key(), "robot.initial_q");
        assert!(
            e.to_string()
                .contains("6 value(s) for the 7 actuated joints"),
            "{e}"
        );
        let e = error(spec(urdf, vec![0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
        assert!(
            e.to_string()
                .contains("joint right_s1 = 3 rad lies outside"),
            "{e}"
        );
        let e = error(spec("assets/missing.urdf", vec![0.0; 7]));
        assert_eq!(e.key(), "robot.urdf");
    }
}
