//! One control step of the switched system, wired as the paper's block diagram:
//! world (arm) → camera & features → supervisor (Algorithm 1) → controller (IBVS | DMP)
//! → twist integrator → resolved rate → world.

use crate::camera::{Marker, Pinhole};
use crate::demonstration::{Demonstration, DemonstrationError};
use crate::dmp::{self, FitError, Weights};
use crate::features::{self, FeatureVector, Measurement};
use crate::ibvs::{self, FeatureRateEstimator, Ibvs};
use crate::pose::rotation_from_rpy;
use crate::resolved_rate;
use crate::scene::{DmpPhase, FeatureSource, Scene};
use crate::state::{self, CommonState};
use crate::supervisor::{Decision, Mode, Supervisor};
use crate::twist::{self, TwistIntegrator};
use crate::vision::render::Degradation;
use crate::vision::{Detection, Detector, Renderer, VisionError};
use crate::world::arm::{ArmError, JointVector};
use crate::world::{ArmState, World};
use nalgebra::{Isometry3, SMatrix, Translation3, Vector3, Vector6};

/// A scene that cannot be simulated.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The arm could not be built.
    #[error(transparent)]
    Arm(#[from] ArmError),
    /// The demonstration could not be read.
    #[error(transparent)]
    Demonstration(#[from] DemonstrationError),
    /// The DMP could not be fitted.
    #[error("{file}: {source}")]
    Fit {
        /// The demonstration file.
        file: String,
        /// Why.
        source: FitError,
    },
    /// OpenCV could not build the renderer or the detector.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// The initial configuration is outside the joint limits.
    #[error(
        "key `robot.initial_q`: joint {joint} = {value} rad lies outside its limits [{lower}, {upper}]"
    )]
    InitialConfiguration {
        /// Joint name.
        joint: String,
        /// Requested angle.
        value: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
}

/// T_{c*}^w: the scene's goal camera frame, given relative to the marker.
pub fn world_from_goal(scene: &Scene, marker: &Marker) -> Isometry3<f64> {
    marker.world_from_marker
        * Isometry3::from_parts(
            Translation3::from(Vector3::from(scene.goal.position)),
            rotation_from_rpy(scene.goal.rpy),
        )
}

/// The DMP's goal frame: the goal relative to the marker pose the demonstration was recorded
/// with (`dmp.trained_marker_*`, default the marker's pose).
pub fn world_from_dmp_goal(scene: &Scene, marker: &Marker) -> Isometry3<f64> {
    let trained = Marker {
        world_from_marker: Isometry3::from_parts(
            Translation3::from(Vector3::from(
                scene
                    .dmp
                    .trained_marker_position
                    .unwrap_or(scene.marker.position),
            )),
            rotation_from_rpy(scene.dmp.trained_marker_rpy.unwrap_or(scene.marker.rpy)),
        ),
        ..marker.clone()
    };
    world_from_goal(scene, &trained)
}

/// The shipped demonstration's recipe applied to a scene: from the camera pose at
/// `robot.initial_q` (read from the simulated arm) to the goal, through `via` (goal frame;
/// default: the midpoint, 8 cm further from the marker).
pub fn demonstration_for(
    scene: &Scene,
    via: Option<Vector3<f64>>,
    duration: f64,
    rate_hz: f64,
) -> Result<Demonstration, SetupError> {
    let mut world = World::new(scene)?;
    let marker = Marker::from(&scene.marker);
    let goal_from_start =
        world_from_dmp_goal(scene, &marker).inverse() * world.arm_state().world_from_camera;
    let via = via.unwrap_or_else(|| {
        goal_from_start.translation.vector / 2.0 + Vector3::new(0.0, 0.0, -0.08)
    });
    Ok(Demonstration::minimum_jerk(
        &goal_from_start,
        &via,
        duration,
        rate_hz,
    ))
}

/// Which controller runs: the paper's switched system, or one of its halves as a baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
pub enum Controller {
    /// Algorithm 1 switches between the DMP and IBVS.
    #[default]
    Switched,
    /// The DMP alone, whatever the camera sees.
    Dmp,
    /// IBVS alone; the arm is stopped as soon as the features are not usable (it never moves
    /// blind).
    Ibvs,
}

/// Phase of the two canonical systems.
#[derive(Debug, Clone, Copy)]
struct Phase {
    z_p: f64,
    z_o: f64,
}

/// A rendered camera frame and what the detector made of it.
#[derive(Debug, Clone)]
pub struct CameraFrame {
    /// Gray levels, row-major, `width × height`.
    pub image: Vec<u8>,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// The detector's output (recorded pixels).
    pub detection: Detection,
    /// The analytic projection of the corners (ideal pixels), for comparison.
    pub projected: Measurement,
}

/// Wall-clock time spent in each block, accumulated over a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Timings {
    /// Rendering camera frames.
    pub render: std::time::Duration,
    /// ArUco detection.
    pub detect: std::time::Duration,
    /// Everything else in a control step: kinematics, projection, supervisor, controllers, DLS.
    pub control: std::time::Duration,
    /// Physics steps.
    pub physics: std::time::Duration,
    /// Telemetry (measured by the run loop).
    pub logging: std::time::Duration,
    /// Camera frames taken.
    pub frames: u64,
}

/// The renderer and detector of the `detected` feature source.
struct Vision {
    renderer: Renderer,
    detector: Detector,
}

/// Everything one control step produced, for telemetry and the summary.
#[derive(Debug, Clone)]
pub struct StepRecord {
    /// Control step index.
    pub step: u64,
    /// Simulated time at the start of the step, seconds.
    pub t: f64,
    /// The arm as read at the start of the step.
    pub arm: ArmState,
    /// T_c^{c*}.
    pub goal_from_camera: Isometry3<f64>,
    /// e_p.
    pub e_p: Vector6<f64>,
    /// x = [e_p; ξ_{c*}].
    pub x: CommonState,
    /// The camera frame taken at this step, if one was due.
    pub frame: Option<Measurement>,
    /// Features of the latest camera frame.
    pub measurement: Measurement,
    /// e_i of the latest frame (when all four corners were found).
    pub e_i: Option<FeatureVector>,
    /// ė̂_i (when all four corners were found).
    pub e_i_rate: Option<FeatureVector>,
    /// Features match and ι̲ ≤ e_i ≤ ῑ.
    pub usable: bool,
    /// Algorithm 1's decision.
    pub decision: Decision,
    /// Algorithm 1's state after the decision.
    pub supervisor: Supervisor,
    /// Compensation time left, seconds.
    pub compensation_left: f64,
    /// Commanded acceleration ξ̇_{c*} (goal frame).
    pub accel: Vector6<f64>,
    /// V_d, while the DMP is active.
    pub v_d: Option<f64>,
    /// V_v, while IBVS is active.
    pub v_v: Option<f64>,
    /// Commanded joint velocities after clamping, rad/s.
    pub qdot_command: JointVector,
    /// Smallest singular value of the camera Jacobian.
    pub sigma_min: f64,
    /// DLS damping used.
    pub damping: f64,
    /// Canonical variables (z_p, z_o).
    pub phase: (f64, f64),
    /// IBVS-only baseline without usable features: the arm was stopped instead of moved.
    pub halted: bool,
    /// The rendered frame of this step's camera frame (`features = "detected"`).
    pub camera_frame: Option<CameraFrame>,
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
    /// Build the world, fit the DMP to the scene's demonstration and record `s_i^*` at the goal.
    pub fn new(scene: Scene) -> Result<Self, SetupError> {
        let demonstration = Demonstration::read(&scene.dmp.demonstration)?;
        let weights = dmp::fit(
            &demonstration,
            (&scene.dmp).into(),
            scene.dmp.basis_p,
            scene.dmp.basis_o,
        )
        .map_err(|source| SetupError::Fit {
            file: scene.dmp.demonstration.display().to_string(),
            source,
        })?;
        Self::with_weights(scene, weights)
    }

    /// Build with already fitted weights.
    pub fn with_weights(scene: Scene, weights: Weights) -> Result<Self, SetupError> {
        let mut world = World::new(&scene)?;
        for (joint, value) in world.arm.joints.iter().zip(scene.robot.initial_q) {
            if !(joint.lower..=joint.upper).contains(&value) {
                return Err(SetupError::InitialConfiguration {
                    joint: joint.name.clone(),
                    value,
                    lower: joint.lower,
                    upper: joint.upper,
                });
            }
        }
        let pinhole = Pinhole::from(&scene.camera);
        let marker = Marker::from(&scene.marker);
        let world_from_goal = world_from_goal(&scene, &marker);
        let world_from_dmp_goal = world_from_dmp_goal(&scene, &marker);
        let at_goal = features::project(
            &pinhole,
            &world_from_goal.inverse(),
            &marker.corners_in_world(),
        );
        let ibvs = Ibvs::new(&scene.ibvs, at_goal.s, at_goal.depths);
        let arm = world.arm_state();
        let measurement = features::measure(&world, &pinhole, &marker, &arm.world_from_camera);
        let vision = match scene.features {
            FeatureSource::Projected => None,
            FeatureSource::Detected => {
                let v = &scene.vision;
                let detector = Detector::new(&pinhole, &marker, v.distortion)?;
                let degradation = Degradation {
                    noise_sigma: v.noise_sigma,
                    blur_sigma: v.blur_sigma,
                    brightness: v.brightness,
                    distortion: v.distortion,
                    seed: v.seed,
                };
                let renderer =
                    Renderer::new(&pinhole, &marker, detector.dictionary(), degradation)?;
                Some(Vision { renderer, detector })
            }
        };
        Ok(Self {
            timings: Timings::default(),
            vision,
            p_d: state::dmp_lyapunov_matrix(&weights.gains, scene.dmp.epsilon_2),
            rate_estimator: FeatureRateEstimator::new(&scene.ibvs),
            supervisor: Supervisor::new(&scene.supervisor),
            integrator: TwistIntegrator::default(),
            phase: Phase { z_p: 1.0, z_o: 1.0 },
            measurement,
            step: 0,
            frames_taken: 0,
            previous_mode: None,
            controller: Controller::Switched,
            scene,
            world,
            pinhole,
            marker,
            world_from_goal,
            world_from_dmp_goal,
            ibvs,
            weights,
        })
    }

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
                let xi_c_dot = self.ibvs.acceleration(&s, &rate);
                (
                    twist::goal_acceleration_from_camera(
                        &goal_from_camera.rotation,
                        &xi_c,
                        &xi_c_dot,
                    ),
                    None,
                    Some(self.ibvs.lyapunov(&s, &rate)),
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
            damping: solution.damping,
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
