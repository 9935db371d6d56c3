//! The simulated Baxter right arm: a rapier multibody loaded from the URDF, joint velocity motors,
//! and the camera's kinematics read from the multibody (the one source of truth for kinematics).

use super::convert::{isometry_from_pose, vector_from_glam};
use crate::pose::rotation_from_rpy;
use nalgebra::{Isometry3, Matrix6xX, SVector, Translation3};
use rapier3d::prelude::*;
use rapier3d_urdf::urdf_rs::{self, JointType, Robot};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::path::Path;

/// Number of arm joints.
pub const JOINTS: usize = 7;
/// Joint vector of the arm in the order s0 s1 e0 e1 w0 w1 w2.
pub type JointVector = SVector<f64, JOINTS>;
/// Names of the actuated joints, in the order of [`JointVector`].
pub const JOINT_NAMES: [&str; JOINTS] = [
    "right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2",
];
/// The URDF link carrying the optical frame of the hand camera.
pub const CAMERA_LINK: &str = "right_hand_camera";
/// Damping of the joint velocity servos (rapier's acceleration-based motor model). The motor's
/// constraint softness is `1/(Δt · gain)`: at 1e5 and Δt = 1/600 s the servo removes > 99 % of the
/// velocity error each physics step, like Baxter's stiff joint-velocity mode.
///
/// Like Baxter's controller, the arm also runs gravity compensation (see
/// [`Arm::compensate_gravity`]), so the servo only handles the motion itself; the URDF effort
/// limits, which on Baxter come on top of that compensation, are not applied to it.
const VELOCITY_SERVO_GAIN: f32 = 1e5;
/// The largest mass of a link that only marks a frame (no collider, no visual, fixed to its
/// parent), kg. Baxter's description gives its arm mount and hand camera 0.1 g each; such links
/// are folded into their parent, since every multibody link costs time in each physics step.
const FRAME_MASS: f64 = 1e-3;

/// One actuated joint: where it sits in the multibody and its limits from the URDF.
#[derive(Debug, Clone)]
pub struct Joint {
    /// URDF name.
    pub name: String,
    /// Multibody link moved by this joint.
    pub link: usize,
    /// Column of this joint in the multibody's generalized coordinates.
    pub dof: usize,
    /// Lower position limit, rad.
    pub lower: f64,
    /// Upper position limit, rad.
    pub upper: f64,
    /// Velocity limit, rad/s.
    pub velocity: f64,
}

/// One rigid link, for drawing.
#[derive(Debug, Clone)]
pub struct Link {
    /// URDF name.
    pub name: String,
    /// Its rigid body.
    pub body: RigidBodyHandle,
    /// Its colliders.
    pub colliders: Vec<ColliderHandle>,
}

/// A URDF that does not describe the arm this workbench drives.
#[derive(Debug, thiserror::Error)]
pub enum ArmError {
    /// The URDF could not be read or parsed.
    #[error("{file}: cannot load the URDF: {message}")]
    Load {
        /// The URDF path.
        file: String,
        /// The loader's message.
        message: String,
    },
    /// A required joint or link is missing or of the wrong kind.
    #[error("{file}: {message}")]
    Structure {
        /// The URDF path.
        file: String,
        /// What is missing.
        message: String,
    },
}

/// Empty the inertia of the links that only mark a frame (no collider, no visual, a fixed joint
/// to the parent, under [`FRAME_MASS`]), so that the loader folds them into their parent.
fn fold_frames(robot: &mut Robot) {
    let fixed_children: Vec<String> = robot
        .joints
        .iter()
        .filter(|j| j.joint_type == JointType::Fixed)
        .map(|j| j.child.link.clone())
        .collect();
    for link in &mut robot.links {
        if link.collision.is_empty()
            && link.visual.is_empty()
            && link.inertial.mass.value < FRAME_MASS
            && fixed_children.contains(&link.name)
        {
            link.inertial = urdf_rs::Inertial::default();
        }
    }
}

/// The arm inside the physics world.
#[derive(Debug, Clone)]
pub struct Arm {
    multibody: MultibodyJointHandle,
    /// Actuated joints in the order s0 … w2.
    pub joints: Vec<Joint>,
    /// All links (root first), for drawing and ray-cast filtering.
    pub links: Vec<Link>,
    /// Multibody link of the camera's mount (the camera's own link is a folded frame).
    camera_link: usize,
    /// The camera optical frame in its mount's frame.
    mount_from_camera: Isometry3<f64>,
    /// Rigid body of the link the camera looks out of (its own colliders never hide the view).
    pub camera_mount_body: RigidBodyHandle,
}

impl Arm {
    /// Load the URDF as a multibody with a fixed root placed at `world_from_base`.
    pub fn load(
        urdf: &Path,
        world_from_base: Pose,
        physics: &mut PhysicsWorld,
    ) -> Result<Self, ArmError> {
        let file = urdf.display().to_string();
        let load_error = |message: String| ArmError::Load {
            file: file.clone(),
            message,
        };
        let text = std::fs::read_to_string(urdf).map_err(|e| load_error(e.to_string()))?;
        let mut description =
            urdf_rs::read_from_string(&text).map_err(|e| load_error(e.to_string()))?;
        fold_frames(&mut description);
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            shift: world_from_base,
            // Empty links, and the frames `fold_frames` emptied, join their parent.
            squeeze_empty_fixed_links: true,
            // A servoed arm never rests: a sleeping multibody would ignore new motor targets.
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..Default::default()
        };
        let mesh_dir = urdf.parent().unwrap_or_else(|| Path::new("."));
        let robot = UrdfRobot::from_robot(&description, options, mesh_dir);
        let link_names: Vec<String> = robot
            .links
            .iter()
            .map(|l| description.links[l.urdf_link_index].name.clone())
            .collect();
        let joint_names: Vec<String> = robot
            .joints
            .iter()
            .map(|j| description.joints[j.urdf_joint_index].name.clone())
            .collect();
        let limits: Vec<_> = robot
            .joints
            .iter()
            .map(|j| description.joints[j.urdf_joint_index].limit.clone())
            .collect();
        let handles = robot.insert_using_multibody_joints(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let structure = |message: String| ArmError::Structure {
            file: file.clone(),
            message,
        };
        let multibody = handles
            .joints
            .iter()
            .find_map(|j| j.joint)
            .ok_or_else(|| structure("the URDF has no joints".into()))?;
        // The root is fixed: let the multibody drop the free root joint it starts with, which
        // renumbers the degrees of freedom, before they are read.
        if let Some((body, _)) = physics.multibody_joints.get_mut(multibody) {
            body.forward_kinematics(&physics.bodies, true);
        }
        let link_of = |body: RigidBodyHandle| {
            physics
                .multibody_joints
                .rigid_body_link(body)
                .map(|link| link.id)
        };
        let mut joints = Vec::with_capacity(JOINTS);
        for name in JOINT_NAMES {
            let index = joint_names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| structure(format!("joint `{name}` is missing")))?;
            let link = link_of(handles.joints[index].link2)
                .ok_or_else(|| structure(format!("joint `{name}` is not in the multibody")))?;
            let (body, _) = physics
                .multibody_joints
                .get(multibody)
                .ok_or_else(|| structure("the multibody vanished".into()))?;
            let mb_link = body
                .link(link)
                .ok_or_else(|| structure(format!("joint `{name}` has no link")))?;
            if mb_link.joint().ndofs() != 1 {
                return Err(structure(format!("joint `{name}` must be revolute")));
            }
            let limit = &limits[index];
            joints.push(Joint {
                name: name.to_owned(),
                link,
                dof: mb_link.assembly_id(),
                lower: limit.lower,
                upper: limit.upper,
                velocity: limit.velocity,
            });
        }
        let links: Vec<Link> = handles
            .links
            .iter()
            .zip(&link_names)
            .map(|(h, name)| Link {
                name: name.clone(),
                body: h.body,
                colliders: h.colliders.iter().map(|c| c.handle).collect(),
            })
            .collect();
        if !description.links.iter().any(|l| l.name == CAMERA_LINK) {
            return Err(structure(format!("link `{CAMERA_LINK}` is missing")));
        }
        // The camera link is a frame: walk up its fixed joints to the link that carries it.
        // At most one step per joint: a cycle in a malformed URDF ends the walk.
        let mut mount = CAMERA_LINK;
        let mut mount_from_camera = Isometry3::identity();
        let mut camera_mount_body = None;
        for _ in 0..=description.joints.len() {
            if let Some(link) = links.iter().find(|l| l.name == mount) {
                camera_mount_body = Some(link.body);
                break;
            }
            let joint = description
                .joints
                .iter()
                .find(|j| j.child.link == mount)
                .ok_or_else(|| structure(format!("no joint carries `{mount}`")))?;
            let origin = &joint.origin;
            mount_from_camera = Isometry3::from_parts(
                Translation3::from(nalgebra::Vector3::from(*origin.xyz)),
                rotation_from_rpy(*origin.rpy),
            ) * mount_from_camera;
            mount = &joint.parent.link;
        }
        let camera_mount_body = camera_mount_body
            .ok_or_else(|| structure(format!("`{CAMERA_LINK}` hangs from no link of the arm")))?;
        let camera_link = link_of(camera_mount_body)
            .ok_or_else(|| structure(format!("link `{mount}` is not in the multibody")))?;
        let mut arm = Self {
            multibody,
            joints,
            links,
            camera_link,
            mount_from_camera,
            camera_mount_body,
        };
        arm.configure_joints(physics);
        arm.compensate_gravity(physics);
        Ok(arm)
    }

    fn configure_joints(&mut self, physics: &mut PhysicsWorld) {
        if let Some((multibody, _)) = physics.multibody_joints.get_mut(self.multibody) {
            for joint in &self.joints {
                // The published description: damping 0.7 on every revolute joint.
                multibody.damping_mut()[joint.dof] = 0.7;
                if let Some(link) = multibody.link_mut(joint.link) {
                    link.joint
                        .data
                        .set_motor_model(JointAxis::AngX, MotorModel::AccelerationBased)
                        .set_motor_velocity(JointAxis::AngX, 0.0, VELOCITY_SERVO_GAIN);
                }
            }
        }
    }

    /// Gravity compensation: a constant force `−m g` at each link's centre of mass, the
    /// feed-forward Baxter's joint controller applies. Gravity itself stays on for the world; without
    /// this, the projected Gauss–Seidel solve of the coupled joint servos (4 iterations) leaves the
    /// stretched-out arm sagging at ~5 mrad/s on s1.
    fn compensate_gravity(&self, physics: &mut PhysicsWorld) {
        let gravity = physics.gravity;
        for link in &self.links {
            if let Some(body) = physics.bodies.get_mut(link.body)
                && body.is_dynamic()
            {
                // Mass properties are computed lazily; bring them up to date first.
                body.recompute_mass_properties_from_colliders(&physics.colliders);
                let weight = gravity * body.mass();
                body.add_force(-weight, false);
            }
        }
    }

    fn multibody<'a>(&self, physics: &'a PhysicsWorld) -> &'a Multibody {
        // The handle was validated at load time and the arm is never removed.
        physics
            .multibody_joints
            .get(self.multibody)
            .expect("arm multibody")
            .0
    }

    fn multibody_mut<'a>(&self, physics: &'a mut PhysicsWorld) -> &'a mut Multibody {
        physics
            .multibody_joints
            .get_mut(self.multibody)
            .expect("arm multibody")
            .0
    }

    /// Put the arm at rest in configuration `q` (joint limits are not checked here), with its
    /// link poses and Jacobians updated.
    pub fn set_configuration(&self, physics: &mut PhysicsWorld, q: &JointVector) {
        let current = self.joint_positions(physics);
        let PhysicsWorld {
            bodies,
            multibody_joints,
            ..
        } = physics;
        let Some((multibody, _)) = multibody_joints.get_mut(self.multibody) else {
            return;
        };
        let mut displacement = vec![0.0; multibody.ndofs()];
        for (joint, (target, now)) in self.joints.iter().zip(q.iter().zip(current.iter())) {
            displacement[joint.dof] = (target - now) as f32;
        }
        multibody.apply_displacements(&displacement);
        multibody.generalized_velocity_mut().fill(0.0);
        multibody.forward_kinematics(bodies, false);
        multibody.update_rigid_bodies(bodies, true);
    }

    /// Joint positions q, rad.
    pub fn joint_positions(&self, physics: &PhysicsWorld) -> JointVector {
        let multibody = self.multibody(physics);
        JointVector::from_iterator(self.joints.iter().map(|j| {
            multibody
                .link(j.link)
                .map_or(f64::NAN, |l| f64::from(l.joint().coords()[3]))
        }))
    }

    /// Joint velocities q̇, rad/s.
    pub fn joint_velocities(&self, physics: &PhysicsWorld) -> JointVector {
        let velocity = self.multibody(physics).generalized_velocity();
        JointVector::from_iterator(self.joints.iter().map(|j| f64::from(velocity[j.dof])))
    }

    /// Command the joint velocity servos.
    pub fn command_velocities(&self, physics: &mut PhysicsWorld, qdot: &JointVector) {
        let multibody = self.multibody_mut(physics);
        for (joint, &rate) in self.joints.iter().zip(qdot.iter()) {
            if let Some(link) = multibody.link_mut(joint.link) {
                link.joint.data.set_motor_velocity(
                    JointAxis::AngX,
                    rate as f32,
                    VELOCITY_SERVO_GAIN,
                );
            }
        }
    }

    /// T_c^w: the camera optical frame in world, as of the last physics step or
    /// [`Self::set_configuration`] (both end with the multibody's forward kinematics).
    pub fn world_from_camera(&self, physics: &PhysicsWorld) -> Isometry3<f64> {
        let multibody = self.multibody(physics);
        multibody
            .link(self.camera_link)
            .map_or_else(Isometry3::identity, |l| {
                isometry_from_pose(l.local_to_world()) * self.mount_from_camera
            })
    }

    /// The 6×7 camera Jacobian in world axes: `[v; ω] = J q̇`, with `v` the velocity of the camera
    /// origin and `ω` the angular velocity, both expressed in world. Read from rapier's body
    /// Jacobian of the camera's mount (which refers to the mount's centre of mass) and shifted to
    /// the camera origin.
    pub fn camera_jacobian(&self, physics: &PhysicsWorld) -> Matrix6xX<f64> {
        let multibody = self.multibody(physics);
        let body_jacobian = multibody.body_jacobian(self.camera_link);
        let mut jacobian = Matrix6xX::zeros(JOINTS);
        for (column, joint) in self.joints.iter().enumerate() {
            for row in 0..6 {
                jacobian[(row, column)] = f64::from(body_jacobian[(row, joint.dof)]);
            }
        }
        let Some(link) = multibody.link(self.camera_link) else {
            return jacobian;
        };
        let body = &physics.bodies[link.rigid_body_handle()];
        let com = vector_from_glam(body.center_of_mass());
        let origin = self.world_from_camera(physics).translation.vector;
        let lever = crate::pose::skew(&(origin - com));
        let angular = jacobian.fixed_rows::<3>(3).into_owned();
        let mut linear = jacobian.fixed_rows_mut::<3>(0);
        linear -= lever * angular;
        jacobian
    }
}
