//! The simulated arm: a rapier multibody loaded from the URDF, joint velocity motors, and the
//! camera's kinematics read from the multibody (the one source of truth for kinematics). Which
//! joints are driven and where the camera sits come from the scene's `[robot]` keys
//! ([`crate::scene::chain`]); the joint count is a run-time value.

use super::convert::{isometry_from_pose, vector_from_glam};
use super::visual::{Visual, frame_in_body};
use crate::scene::chain::Chain;
use nalgebra::{DVector, Isometry3, Matrix6xX};
use rapier3d::prelude::*;
use rapier3d_urdf::urdf_rs::{self, JointType, Robot};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::path::Path;

/// A joint vector of the arm, in the chain order of [`Arm::joints`] (root first).
pub type JointVector = DVector<f64>;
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
    /// Its URDF visual geometry (with that of the frames folded into it), in the body's frame.
    pub visuals: Vec<Visual>,
}

/// A URDF that does not load as the arm the scene describes.
#[derive(Debug, thiserror::Error)]
pub enum ArmError {
    /// The scene's `[robot]` keys do not fit the URDF (a scene loaded through
    /// [`crate::scene::load`] was checked already; a sweep's varied scene is checked here).
    #[error("key `{key}`: {error}", key = .0.key(), error = .0)]
    Chain(#[from] crate::scene::chain::ChainError),
    /// A joint or link the chain names is not in the multibody the loader built.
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
    /// Actuated joints in chain order, root first.
    pub joints: Vec<Joint>,
    /// The multibody links of the movable joints that are not actuated, and their motion axis:
    /// held at rest.
    held: Vec<(usize, JointAxis)>,
    /// All links (root first), for drawing and ray-cast filtering.
    pub links: Vec<Link>,
    /// Multibody link of the camera's mount (the camera's own link may be a folded frame).
    camera_link: usize,
    /// The camera optical frame in its mount's frame.
    mount_from_camera: Isometry3<f64>,
    /// Rigid body of the link the camera looks out of (its own colliders never hide the view).
    pub camera_mount_body: RigidBodyHandle,
}

impl Arm {
    /// Load the chain's URDF as a multibody with a fixed root placed at `world_from_base`, the
    /// camera at `link_from_camera` on the chain's camera link.
    pub fn load(
        chain: &Chain,
        urdf: &Path,
        world_from_base: Pose,
        link_from_camera: Isometry3<f64>,
        physics: &mut PhysicsWorld,
    ) -> Result<Self, ArmError> {
        let file = urdf.display().to_string();
        let structure = |message: String| ArmError::Structure {
            file: file.clone(),
            message,
        };
        let mut description = chain.description.clone();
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
        let urdf_joints: Vec<&urdf_rs::Joint> = robot
            .joints
            .iter()
            .map(|j| &description.joints[j.urdf_joint_index])
            .collect();
        let handles = robot.insert_using_multibody_joints(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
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
        let mut joints = Vec::with_capacity(chain.joints.len());
        let mut held = Vec::new();
        for (index, urdf_joint) in urdf_joints.iter().enumerate() {
            if urdf_joint.joint_type == JointType::Fixed {
                continue;
            }
            let name = &urdf_joint.name;
            let link = link_of(handles.joints[index].link2)
                .ok_or_else(|| structure(format!("joint `{name}` is not in the multibody")))?;
            let Some(actuated) = chain.joints.iter().find(|j| &j.name == name) else {
                match urdf_joint.joint_type {
                    JointType::Prismatic => held.push((link, JointAxis::LinX)),
                    JointType::Revolute | JointType::Continuous => {
                        held.push((link, JointAxis::AngX));
                    }
                    // A floating or planar joint off the chain moves freely.
                    _ => {}
                }
                continue;
            };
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
            joints.push(Joint {
                name: name.clone(),
                link,
                dof: mb_link.assembly_id(),
                lower: actuated.lower,
                upper: actuated.upper,
                velocity: actuated.velocity,
            });
        }
        // Chain order, as the scene's `initial_q` and the Jacobian's columns read.
        joints.sort_by_key(|j| chain.joints.iter().position(|c| c.name == j.name));
        if joints.len() != chain.joints.len() {
            return Err(structure(format!(
                "{} of the chain's {} joints are in the multibody",
                joints.len(),
                chain.joints.len()
            )));
        }
        let mut links: Vec<Link> = handles
            .links
            .iter()
            .zip(&link_names)
            .map(|(h, name)| Link {
                name: name.clone(),
                body: h.body,
                colliders: h.colliders.iter().map(|c| c.handle).collect(),
                visuals: Vec::new(),
            })
            .collect();
        // The root first (a URDF may list its links in any order): it is fixed, and drawn once.
        if let Some(root) = links
            .iter()
            .position(|l| !description.joints.iter().any(|j| j.child.link == l.name))
        {
            links[..=root].rotate_right(1);
        }
        super::visual::attach(&description, mesh_dir, &mut links);
        let (mount, mount_from_link) = frame_in_body(&description, &links, &chain.camera_link)
            .ok_or_else(|| {
                structure(format!(
                    "`{}` hangs from no link of the arm",
                    chain.camera_link
                ))
            })?;
        let camera_mount_body = links[mount].body;
        let camera_link = link_of(camera_mount_body).ok_or_else(|| {
            structure(format!(
                "link `{}` is not in the multibody",
                links[mount].name
            ))
        })?;
        let mut arm = Self {
            multibody,
            joints,
            held,
            links,
            camera_link,
            mount_from_camera: mount_from_link * link_from_camera,
            camera_mount_body,
        };
        arm.configure_joints(physics, chain);
        arm.compensate_gravity(physics);
        Ok(arm)
    }

    /// Joint damping from the URDF (the chain's, in the order of [`Self::joints`]), and a
    /// velocity servo on every movable joint: the actuated ones follow the commands, the held
    /// ones stay at rest.
    fn configure_joints(&mut self, physics: &mut PhysicsWorld, chain: &Chain) {
        if let Some((multibody, _)) = physics.multibody_joints.get_mut(self.multibody) {
            for (joint, of_chain) in self.joints.iter().zip(&chain.joints) {
                multibody.damping_mut()[joint.dof] = of_chain.damping as f32;
            }
            let actuated = self.joints.iter().map(|j| (j.link, JointAxis::AngX));
            for (link, axis) in actuated.chain(self.held.iter().copied()) {
                if let Some(link) = multibody.link_mut(link) {
                    link.joint
                        .data
                        .set_motor_model(axis, MotorModel::AccelerationBased)
                        .set_motor_velocity(axis, 0.0, VELOCITY_SERVO_GAIN);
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
        JointVector::from_iterator(
            self.joints.len(),
            self.joints.iter().map(|j| {
                multibody
                    .link(j.link)
                    .map_or(f64::NAN, |l| f64::from(l.joint().coords()[3]))
            }),
        )
    }

    /// Joint velocities q̇, rad/s.
    pub fn joint_velocities(&self, physics: &PhysicsWorld) -> JointVector {
        let velocity = self.multibody(physics).generalized_velocity();
        JointVector::from_iterator(
            self.joints.len(),
            self.joints.iter().map(|j| f64::from(velocity[j.dof])),
        )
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

    /// The 6×n camera Jacobian in world axes: `[v; ω] = J q̇`, with `v` the velocity of the camera
    /// origin and `ω` the angular velocity, both expressed in world. Read from rapier's body
    /// Jacobian of the camera's mount (which refers to the mount's centre of mass) and shifted to
    /// the camera origin.
    pub fn camera_jacobian(&self, physics: &PhysicsWorld) -> Matrix6xX<f64> {
        let multibody = self.multibody(physics);
        let body_jacobian = multibody.body_jacobian(self.camera_link);
        let mut jacobian = Matrix6xX::zeros(self.joints.len());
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
        let lever = dmp_ibvs_control::pose::skew(&(origin - com));
        let angular = jacobian.fixed_rows::<3>(3).into_owned();
        let mut linear = jacobian.fixed_rows_mut::<3>(0);
        linear -= lever * angular;
        jacobian
    }
}
