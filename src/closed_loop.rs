//! The closed-loop simulation of one scene, one control step at a time, wired as the paper's
//! block diagram: the simulated arm → camera & features → supervisor (Algorithm 1) →
//! controller (DMP | IBVS) → integrate → resolved rate → the arm.
//!
//! Each block is a stage that owns its state: the [`plant`] (the rapier world, the arm or the free
//! camera, the twist it achieved), the [`target`] (the marker and the goal frames), [`sense`]
//! (the camera and the feature pipeline), and the control crate's
//! [`SwitchedController`] (the supervisor, the two laws, the ė̂_i filter and the integrator). A
//! step passes each stage's output to the next; what a person changes between steps goes
//! through [`Simulation::apply`].

use crate::camera::Marker;
use crate::scene::Scene;
use crate::vision::{Track, VisionError};
use crate::world::World;
use dmp_ibvs_control::controller::{Controller, Input, SwitchedController};

mod plant;
mod record;
mod sense;
mod setup;
mod snapshot;
mod target;
mod tuning;
mod watchdog;

pub use record::{CameraFrame, FixtureState, RejectedCorners, StepRecord, Timings, VisionTimings};
pub use setup::{
    SetupError, SetupFailure, demonstration_for, world_from_dmp_goal, world_from_goal,
};
pub use snapshot::Snapshot;
pub use tuning::{Change, ChangeError, Gain, HAND_SHEET, with_hand_sheet};
pub use watchdog::{Quantity, Tripped};

/// A control step that could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// OpenCV failed while rendering or detecting.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// The watchdog found the state not finite or the time stalled.
    #[error(transparent)]
    Watchdog(#[from] Tripped),
}

/// The closed-loop simulation of one scene.
pub struct Simulation {
    scene: Scene,
    plant: plant::Plant,
    target: target::Target,
    sensing: sense::Sensing,
    controller: SwitchedController,
    step: u64,
}

impl Simulation {
    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.plant.world().time
    }

    /// Control steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Camera frames taken.
    pub fn camera_frames(&self) -> u64 {
        self.sensing.frames_taken()
    }

    /// Whether the hand-held sheet covers the marker now (see [`Change::Cover`]).
    pub fn covered(&self) -> bool {
        let world = self.plant.world();
        world
            .fixtures
            .iter()
            .any(|f| f.name == HAND_SHEET && f.is_present(world.time))
    }

    /// Control period, seconds.
    pub fn control_dt(&self) -> f64 {
        1.0 / self.scene.rates.control_hz
    }

    /// The scene, with every [`Change`] applied to it so far.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The joints that carry the camera, in the order of a step's `arm.q`: the arm's, none for
    /// the free camera (`robot.kind = "free_camera"`).
    pub fn joints(&self) -> &[crate::world::arm::Joint] {
        self.plant.joints()
    }

    /// The physics world.
    pub fn world(&self) -> &World {
        self.plant.world()
    }

    /// The marker.
    pub fn marker(&self) -> &Marker {
        &self.target.marker
    }

    /// The camera model.
    pub fn pinhole(&self) -> &crate::camera::Pinhole {
        &self.sensing.pinhole
    }

    /// The controller (its parameters, gains and state).
    pub fn controller(&self) -> &SwitchedController {
        &self.controller
    }

    /// Which controller runs: the switched system or a baseline.
    pub fn controller_kind(&self) -> Controller {
        self.controller.params().controller
    }

    /// T_{c*}^w, the goal camera frame where the marker is now.
    pub fn world_from_goal(&self) -> nalgebra::Isometry3<f64> {
        self.target.world_from_goal(self.time())
    }

    /// The DMP's goal frame in world (where the marker was when it was trained).
    pub fn world_from_dmp_goal(&self) -> nalgebra::Isometry3<f64> {
        self.target.world_from_dmp_goal
    }

    /// The detector's track of the marker (detected features with `vision.search = "track"`).
    pub fn track(&self) -> Option<&Track> {
        self.sensing.track()
    }

    /// Time spent so far in the blocks that take it: the camera stage and the physics. The
    /// rest of a step (kinematics, projection, the controller, the DLS) is what its wall time
    /// leaves, which [`crate::run::Run::run`] gives without a clock read a step.
    pub fn timings(&self) -> Timings {
        Timings {
            vision: self.sensing.timings,
            physics: self.plant.physics_time,
        }
    }

    /// Run one control step: one call per block of the paper's diagram, with the watchdog
    /// between the blocks that a non-finite state would hang or crash.
    pub fn step(&mut self) -> Result<StepRecord, StepError> {
        let t = self.time();
        let dt = self.control_dt();
        // 1. The simulated arm (or the free camera), and the target where it is now.
        let arm = self.plant.read();
        watchdog::arm(&arm, self.plant.joints(), self.step, t)?;
        let frames = self.target.at(t, &arm.world_from_camera);
        // 2. Camera & features, at the camera rate.
        let sensed = self.sensing.sense(
            t,
            self.plant.world(),
            &self.target.marker,
            &frames.world_from_marker,
            &arm.world_from_camera,
        )?;
        // 3–5. Supervisor (Algorithm 1), controller (DMP | IBVS), integrate.
        let control = self.controller.step(&Input {
            t,
            dt,
            pose: frames.pose,
            twist: self.plant.twist(),
            camera: sensed.camera,
        });
        watchdog::twist(&control.twist, self.step, t)?;
        // 6–7. Resolved rate, and the arm (or the free camera) moves.
        let actuation = self
            .plant
            .actuate(&arm, &control.twist, &frames.world_from_goal, dt);
        watchdog::time(t, self.time(), self.step)?;
        let record = StepRecord {
            step: self.step,
            t,
            link_poses: self.plant.link_poses(),
            fixtures: self.fixtures(t),
            arm,
            world_from_marker: frames.world_from_marker,
            world_from_goal: frames.world_from_goal,
            goal_from_camera: frames.pose.goal_from_camera,
            frame: sensed.frame,
            measurement: self.sensing.measurement().clone(),
            truth: sensed.truth,
            camera_frame: sensed.camera_frame,
            fault: sensed.fault,
            rejection: sensed.rejection,
            control,
            qdot_command: actuation.qdot_command,
            sigma_min: actuation.sigma_min,
            damping: actuation.damping,
        };
        self.step += 1;
        Ok(record)
    }

    /// Each fixture's presence at `t` and its pose.
    fn fixtures(&self, t: f64) -> Vec<FixtureState> {
        let world = self.plant.world();
        world
            .fixtures
            .iter()
            .map(|fixture| FixtureState {
                present: fixture.is_present(t),
                world_from_fixture: world.collider(fixture.collider).map(|(_, pose)| pose),
            })
            .collect()
    }
}
