//! The closed-loop simulation of one scene, one control step at a time, wired as the paper's block
//! diagram:
//! world (arm) → camera & features → supervisor (Algorithm 1) → controller (IBVS | DMP)
//! → twist integrator → resolved rate → world.

use crate::camera::{Marker, Pinhole};
use crate::dmp::{self, Weights};
use crate::features::{self, FeatureVector, Measurement};
use crate::ibvs::{self, FeatureRateEstimator, Ibvs};
use crate::resolved_rate;
use crate::scene::{DmpPhase, Scene};
use crate::state;
use crate::supervisor::{Decision, Mode, Supervisor};
use crate::twist::{self, TwistIntegrator};
use crate::vision::{Detector, Renderer, VisionError};
use crate::world::World;
use nalgebra::{Isometry3, SMatrix, Vector6};

mod record;
mod setup;

pub use record::{CameraFrame, Controller, StepRecord, Timings};
pub use setup::{SetupError, demonstration_for, world_from_dmp_goal, world_from_goal};

/// Phase of the two canonical systems.
#[derive(Debug, Clone, Copy)]
struct Phase {
    z_p: f64,
    z_o: f64,
}

/// The renderer and detector of the `detected` feature source.
struct Vision {
    renderer: Renderer,
    detector: Detector,
}

/// The closed-loop simulation of one scene.
pub struct Simulation {
    /// The scene.
    pub scene: Scene,
    /// The physics world.
    pub world: World,
    /// The camera model.
    pub pinhole: Pinhole,
    /// The marker.
    pub marker: Marker,
    /// T_{c*}^w, the goal camera frame in world (relative to where the marker is).
    pub world_from_goal: Isometry3<f64>,
    /// The DMP's goal frame (relative to where the marker was when it was trained).
    pub world_from_dmp_goal: Isometry3<f64>,
    /// The IBVS controller.
    pub ibvs: Ibvs,
    /// The fitted DMP.
    pub weights: Weights,
    /// The controller that runs (default: the switched system).
    pub controller: Controller,
    /// Time spent per block so far.
    pub timings: Timings,
    vision: Option<Vision>,
    p_d: SMatrix<f64, 12, 12>,
    rate_estimator: FeatureRateEstimator,
    supervisor: Supervisor,
    integrator: TwistIntegrator,
    phase: Phase,
    measurement: Measurement,
    step: u64,
    frames_taken: u64,
    previous_mode: Option<Mode>,
}

impl Simulation {
    /// Simulated time, seconds.
    pub fn time(&self) -> f64 {
        self.world.time
    }

    /// Control period, seconds.
    pub fn control_dt(&self) -> f64 {
        1.0 / self.scene.rates.control_hz
    }

    /// Whether `e_i` lies within `[ι̲, ῑ]` element-wise (per corner x, y).
    fn within_thresholds(&self, e_i: &FeatureVector) -> bool {
        let upper = self.scene.supervisor.iota_upper;
        let lower = self
            .scene
            .supervisor
            .iota_lower
            .unwrap_or([-upper[0], -upper[1]]);
        e_i.iter()
            .enumerate()
            .all(|(k, e)| (lower[k % 2]..=upper[k % 2]).contains(e))
    }

    /// Measure the features of a camera frame: the analytic projection, and with the
    /// `detected` source the rendered frame through the ArUco detector.
    fn take_frame(
        &mut self,
        world_from_camera: &Isometry3<f64>,
    ) -> Result<(Measurement, Option<CameraFrame>), VisionError> {
        let projected =
            features::measure(&self.world, &self.pinhole, &self.marker, world_from_camera);
        let Some(vision) = &mut self.vision else {
            return Ok((projected, None));
        };
        let started = std::time::Instant::now();
        let eye = nalgebra::Point3::from(world_from_camera.translation.vector);
        let (table, objects) = self.world.surfaces(&eye);
        let image = vision
            .renderer
            .render(world_from_camera, &table, &objects)?;
        let rendered = std::time::Instant::now();
        let detection = vision.detector.detect(&image)?;
        let measurement = vision.detector.measurement(&detection, &projected)?;
        self.timings.render += rendered - started;
        self.timings.detect += rendered.elapsed();
        use opencv::prelude::MatTraitConstManual as _;
        let frame = CameraFrame {
            image: image.data_bytes()?.to_vec(),
            width: self.pinhole.width,
            height: self.pinhole.height,
            detection,
            projected,
        };
        Ok((measurement, Some(frame)))
    }

    /// Run one control step.
    pub fn step(&mut self) -> Result<StepRecord, VisionError> {
        let started = std::time::Instant::now();
        let vision_before = self.timings.render + self.timings.detect;
        let t = self.world.time;
        let dt = self.control_dt();
        // 1. The arm, read from the multibody.
        let arm = self.world.arm_state();
        let goal_from_camera = self.world_from_goal.inverse() * arm.world_from_camera;
        let e_p = state::pose_error(&goal_from_camera);
        let xi_goal = self.integrator.xi_goal;
        let x = state::common_state(&e_p, &xi_goal);
        let xi_c = twist::camera_twist(&goal_from_camera.rotation, &xi_goal);

        // 2. Camera & features, at the camera rate.
        let frame_due = t + 1e-9 >= self.frames_taken as f64 / self.scene.rates.camera_hz;
        let mut camera_frame = None;
        let frame = if frame_due {
            self.frames_taken += 1;
            self.timings.frames += 1;
            let (m, rendered) = self.take_frame(&arm.world_from_camera)?;
            camera_frame = rendered;
            if m.is_complete() {
                let e_i = self.ibvs.error(&m.s);
                let model = ibvs::model_feature_rate(&self.ibvs, &m.s, &xi_c);
                self.rate_estimator.update(t, &e_i, &model);
            } else {
                self.rate_estimator.reset();
            }
            self.measurement = m.clone();
            Some(m)
        } else {
            None
        };
        let complete = self.measurement.is_complete();
        let e_i = complete.then(|| self.ibvs.error(&self.measurement.s));
        let e_i_rate = complete.then(|| self.rate_estimator.rate());
        let usable = e_i.is_some_and(|e| self.within_thresholds(&e));

        // 3. Supervisor (Algorithm 1), or a fixed subsystem for the baselines.
        let fixed = |mode| Decision {
            mode,
            switched: false,
            held: false,
            compensation_set: false,
        };
        let decision = match self.controller {
            Controller::Switched => self.supervisor.decide(t, usable),
            Controller::Dmp => fixed(Mode::Dmp),
            Controller::Ibvs => fixed(Mode::Ibvs),
        };
        let halted = self.controller == Controller::Ibvs && !usable;
        if decision.mode == Mode::Dmp
            && self.scene.dmp.phase == DmpPhase::Restart
            && self.previous_mode == Some(Mode::Ibvs)
        {
            self.phase = Phase { z_p: 1.0, z_o: 1.0 };
        }
        self.previous_mode = Some(decision.mode);

        // 4. Controller.
        let (accel, v_d, v_v) = match decision.mode {
            Mode::Dmp => {
                // The DMP works in its own goal frame (which differs from c* only when the
                // marker moved after training); both frames are fixed, so the twist and its
                // derivative convert by one rotation. V_d is of the DMP's own state.
                let dmp_from_goal =
                    self.world_from_dmp_goal.rotation.inverse() * self.world_from_goal.rotation;
                let dmp_goal_from_camera =
                    self.world_from_dmp_goal.inverse() * arm.world_from_camera;
                let e_p_dmp = state::pose_error(&dmp_goal_from_camera);
                let xi_dmp = twist::rotate_twist(&dmp_from_goal, &xi_goal);
                let phase = (self.phase.z_p, self.phase.z_o);
                let accel_dmp =
                    dmp::acceleration(&self.weights, &e_p_dmp, &xi_dmp, phase.0, phase.1);
                let x_dmp = state::common_state(&e_p_dmp, &xi_dmp);
                (
                    twist::rotate_twist(&dmp_from_goal.inverse(), &accel_dmp),
                    Some(state::dmp_lyapunov(&self.p_d, &x_dmp)),
                    None,
                )
            }
            Mode::Ibvs => {
                let s = self.measurement.s;
                let rate = e_i_rate.unwrap_or_default();
                let (xi_c_dot, v_v) = self.ibvs.law(&s, &rate);
                (
                    twist::goal_acceleration_from_camera(
                        &goal_from_camera.rotation,
                        &xi_c,
                        &xi_c_dot,
                    ),
                    None,
                    Some(v_v),
                )
            }
        };

        // 5. Integrate the acceleration; 6. resolved rate; 7. advance the world.
        let accel = if halted { Vector6::zeros() } else { accel };
        if halted {
            self.integrator.xi_goal = Vector6::zeros();
        }
        self.integrator.integrate(&accel, dt);
        let twist_in_world =
            twist::rotate_twist(&self.world_from_goal.rotation, &self.integrator.xi_goal);
        let solution =
            resolved_rate::solve(&arm.jacobian, &twist_in_world, &self.scene.resolved_rate);
        let qdot_command = resolved_rate::clamp(&arm.q, &solution.qdot, &self.world.arm.joints, dt);
        // Anti-windup: keep in the integrator the twist the joints will actually produce, so a
        // direction the DLS damps (near a singularity) or a limit clamps does not accumulate.
        let achieved_in_world = &arm.jacobian * qdot_command;
        self.integrator.xi_goal = twist::rotate_twist(
            &self.world_from_goal.rotation.inverse(),
            &Vector6::from_column_slice(achieved_in_world.as_slice()),
        );
        let physics_started = std::time::Instant::now();
        self.world
            .step(&qdot_command, self.scene.physics_steps_per_control());
        let physics_time = physics_started.elapsed();
        self.timings.physics += physics_time;
        self.advance_phase(decision.mode, dt);

        let record = StepRecord {
            step: self.step,
            t,
            arm,
            goal_from_camera,
            e_p,
            x,
            frame,
            measurement: self.measurement.clone(),
            e_i,
            e_i_rate,
            usable,
            decision,
            compensation_left: self.supervisor.compensation_left(t),
            supervisor: self.supervisor.clone(),
            accel,
            v_d,
            v_v,
            qdot_command,
            sigma_min: solution.sigma_min,
            phase: (self.phase.z_p, self.phase.z_o),
            halted,
            camera_frame,
        };
        self.step += 1;
        let vision_after = self.timings.render + self.timings.detect;
        self.timings.control += started
            .elapsed()
            .saturating_sub(physics_time)
            .saturating_sub(vision_after.saturating_sub(vision_before));
        Ok(record)
    }

    /// Advance the canonical systems (eq:Canonical System) by `dt` (exact solution of
    /// `τ ż = −α_z z`), or hold them while IBVS runs in the `paused` reading.
    fn advance_phase(&mut self, mode: Mode, dt: f64) {
        if mode == Mode::Ibvs && self.scene.dmp.phase == DmpPhase::Paused {
            return;
        }
        let g = &self.weights.gains;
        self.phase.z_p *= dmp::canonical(g.alpha_zp, g.tau, dt);
        self.phase.z_o *= dmp::canonical(g.alpha_zo, g.tau, dt);
    }
}
