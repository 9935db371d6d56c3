//! A snapshot of the closed loop between two steps (issue 30): every stage's state, so that a
//! run can go back to that instant and take another future from it. Restored, the simulation
//! steps on bit for bit as it did from there (`tests/branch.rs`).

use super::{Simulation, plant, sense, target};
use crate::scene::Scene;
use dmp_ibvs_control::controller::SwitchedController;

/// The state of every stage of a [`Simulation`] between two steps: the scene with the changes
/// made so far, the physics (bodies, joints, contacts), the target, the camera stage's held
/// features, track, latency queue and random streams, and the controller (the supervisor's
/// counters, the DMP's phase, the ė̂_i filter, the integrator). The OpenCV objects, which carry
/// nothing from frame to frame, are not in it.
#[derive(Clone)]
pub struct Snapshot {
    scene: Scene,
    plant: plant::Plant,
    target: target::Target,
    sensing: sense::SensingState,
    controller: SwitchedController,
    step: u64,
}

impl Snapshot {
    /// Simulated time of the next step, seconds.
    pub fn time(&self) -> f64 {
        self.plant.world().time
    }

    /// The index of the next step.
    pub fn step(&self) -> u64 {
        self.step
    }
}

impl Simulation {
    /// The state of every stage now, between two steps.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            scene: self.scene.clone(),
            plant: self.plant.clone(),
            target: self.target.clone(),
            sensing: self.sensing.state(),
            controller: self.controller.clone(),
            step: self.step,
        }
    }

    /// Go back to `snapshot`, taken of this simulation (or of one set up from the same scene):
    /// the next step is the one that followed it. The time spent per block goes on counting.
    pub fn restore(&mut self, snapshot: &Snapshot) {
        let physics_time = self.plant.physics_time;
        self.scene = snapshot.scene.clone();
        self.plant = snapshot.plant.clone();
        self.plant.physics_time = physics_time;
        self.target = snapshot.target.clone();
        self.sensing.restore(&snapshot.sensing);
        self.controller = snapshot.controller.clone();
        self.step = snapshot.step;
    }
}
