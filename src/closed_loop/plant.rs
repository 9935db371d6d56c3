//! The plant stage: what carries the camera, read at the start of a step (stage 1) and moved at
//! its end (stages 6–7): the arm through the resolved rate and the physics, or the free camera
//! by the twist itself. It keeps the twist ξ_{c*} the camera achieved, the next step's input.

use crate::resolved_rate;
use crate::scene::{ResolvedRateSpec, Scene};
use crate::world::arm::{Joint, JointVector};
use crate::world::free_camera::FreeCamera;
use crate::world::{ArmState, World};
use dmp_ibvs_control::twist;
use nalgebra::{Isometry3, UnitQuaternion, Vector6};
use std::time::Duration;

/// What carries the camera (`robot.kind`).
#[derive(Clone)]
enum Carrier {
    /// The arm of the world's multibody.
    Arm,
    /// A free-flying camera: no joints carry it, and the arm stays at rest out of the scene.
    FreeCamera(FreeCamera),
}

/// Stages 6–7's output.
pub(super) struct Actuation {
    pub(super) qdot_command: JointVector,
    pub(super) sigma_min: f64,
    pub(super) damping: f64,
}

/// The world and what carries the camera in it.
#[derive(Clone)]
pub(super) struct Plant {
    world: World,
    carrier: Carrier,
    resolved_rate: ResolvedRateSpec,
    physics_steps: usize,
    /// ξ_{c*} the camera achieved at the last step (goal frame): what the joints produce of the
    /// commanded twist, so that a direction the DLS damps or a limit clamps does not wind up.
    twist: Vector6<f64>,
    /// Wall time spent in the physics.
    pub(super) physics_time: Duration,
}

impl Plant {
    /// The plant of `scene` in `world`.
    pub(super) fn new(scene: &Scene, mut world: World) -> Self {
        let carrier = match scene.robot.kind {
            crate::scene::PlantKind::Arm => Carrier::Arm,
            crate::scene::PlantKind::FreeCamera => {
                world.arm_present = false;
                Carrier::FreeCamera(FreeCamera {
                    world_from_camera: world.arm_state().world_from_camera,
                })
            }
        };
        Self {
            world,
            carrier,
            resolved_rate: scene.resolved_rate.clone(),
            physics_steps: scene.physics_steps_per_control(),
            twist: Vector6::zeros(),
            physics_time: Duration::ZERO,
        }
    }

    /// The world, to look at.
    pub(super) fn world(&self) -> &World {
        &self.world
    }

    /// The world, to change between steps (a sheet held over the marker).
    pub(super) fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// ξ_{c*}, the twist the camera achieved at the last step.
    pub(super) fn twist(&self) -> Vector6<f64> {
        self.twist
    }

    /// Re-express ξ_{c*} after the goal frame turned by `new_goal_from_old_goal` (the marker was
    /// nudged): the camera's motion in world goes on where it was.
    pub(super) fn turn_goal(&mut self, new_goal_from_old_goal: &UnitQuaternion<f64>) {
        self.twist = twist::rotate_twist(new_goal_from_old_goal, &self.twist);
    }

    /// Stage 1: the arm from the multibody, or the free camera (its pose, with no joints: it
    /// starts where the arm at `robot.initial_q` holds its camera).
    pub(super) fn read(&self) -> ArmState {
        match &self.carrier {
            Carrier::Arm => self.world.arm_state(),
            Carrier::FreeCamera(camera) => ArmState {
                q: JointVector::zeros(0),
                qdot: JointVector::zeros(0),
                world_from_camera: camera.world_from_camera,
                jacobian: nalgebra::Matrix6xX::zeros(0),
            },
        }
    }

    /// The joints that carry the camera, in the order of [`ArmState::q`]: the arm's, none for
    /// the free camera.
    pub(super) fn joints(&self) -> &[Joint] {
        match self.carrier {
            Carrier::Arm => &self.world.arm.joints,
            Carrier::FreeCamera(_) => &[],
        }
    }

    /// The pose of each arm link but the fixed root, in the arm's order (none without the arm).
    pub(super) fn link_poses(&self) -> Vec<Option<Isometry3<f64>>> {
        if !self.world.arm_present {
            return Vec::new();
        }
        let links = self.world.arm.links.iter().skip(1);
        links.map(|link| self.world.body_pose(link.body)).collect()
    }

    /// Stages 6–7: move the plant with the commanded twist ξ_{c*} (goal frame; `world_from_goal`
    /// is c* in world) over `dt`: for the arm, map it to joint rates (DLS, limits) and step the
    /// physics; the free camera moves by the twist itself.
    pub(super) fn actuate(
        &mut self,
        arm: &ArmState,
        commanded: &Vector6<f64>,
        world_from_goal: &Isometry3<f64>,
        dt: f64,
    ) -> Actuation {
        let twist_in_world = twist::rotate_twist(&world_from_goal.rotation, commanded);
        let steps = self.physics_steps;
        let (qdot_command, sigma_min, damping) = match &mut self.carrier {
            Carrier::Arm => {
                let solution =
                    resolved_rate::solve(&arm.jacobian, &twist_in_world, &self.resolved_rate);
                let qdot_command =
                    resolved_rate::clamp(&arm.q, &solution.qdot, &self.world.arm.joints, dt);
                let achieved_in_world = &arm.jacobian * &qdot_command;
                self.twist = twist::rotate_twist(
                    &world_from_goal.rotation.inverse(),
                    &Vector6::from_column_slice(achieved_in_world.as_slice()),
                );
                let physics_started = std::time::Instant::now();
                self.world.step(&qdot_command, steps);
                self.physics_time += physics_started.elapsed();
                (qdot_command, solution.sigma_min, solution.damping)
            }
            Carrier::FreeCamera(camera) => {
                camera.step(&twist_in_world, dt);
                self.world.advance_time(steps);
                self.twist = *commanded;
                // No joints and no singular direction.
                (JointVector::zeros(0), 1.0, 0.0)
            }
        };
        Actuation {
            qdot_command,
            sigma_min,
            damping,
        }
    }
}
