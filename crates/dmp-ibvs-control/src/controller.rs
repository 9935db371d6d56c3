//! The switched system of the paper without its plant: what a robot's control loop calls once
//! per control step. The features of the latest camera frame (or their absence), the camera's
//! pose and twist and the time go in; the commanded camera acceleration ξ̇_{c*}, the twist to
//! command, σ and the supervisor's decision with its reason come out.
//!
//! One [`SwitchedController::step`] runs the blocks of the paper's diagram between the camera and
//! the resolved rate, each a private method over the state it owns: `sense` (the held features
//! and the ė̂_i filter), `supervise` (Algorithm 1 and the hand-over), `law` (the DMP of
//! (eq:Combined_DMP_dynamics) or IBVS of (eq:IBVS_control)), then the twist integrator.
//!
//! # Frames and units
//!
//! - The goal frame c* is the camera frame at the goal pose, where the goal features s* are
//!   seen. It is fixed in the world; the twist and the acceleration are expressed in it. A
//!   robot that does not know where the target has moved since the demonstration uses the goal
//!   it was taught: any fixed frame serves IBVS, which needs only the rotation between the
//!   camera and that frame (see [`CameraPose`]).
//! - A pose `T` is a rigid transform, translation in metres; a pose error
//!   `e_p = [t; 2 log q]` is in metres and radians.
//! - A twist ξ_{c*} = [v; ω] is the linear velocity of the camera's origin (m/s) and its
//!   angular velocity (rad/s), both in c* (see [`crate::twist`]); an acceleration ξ̇_{c*} is its
//!   derivative (m/s², rad/s²).
//! - Features are normalised image coordinates (dimensionless, see [`crate::features`]);
//!   times are seconds.

use crate::check::{Invalid, check, positive};
use crate::dmp::{self, DmpPhase, DmpResume, Phase, Weights};
use crate::features::{FeatureVector, POINTS};
use crate::handover::{Handover, HandoverSpec};
use crate::ibvs::{
    self, FeatureRateEstimator, Ibvs, IbvsSpec, InteractionPseudoInverse, PseudoInverses,
};
use crate::servo::{self, DepthSource, InteractionAt, ServoLaw, ServoSpec};
use crate::state::{self, CommonState};
use crate::supervisor::{Decision, Mode, Supervisor, SupervisorSpec, SwitchReason};
use crate::twist;
use nalgebra::{Isometry3, SMatrix, UnitQuaternion, Vector6};

/// Which controller runs: the paper's switched system, or one of its halves as a baseline.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
    strum::Display,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::EnumIter,
    strum::VariantNames,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum Controller {
    /// Algorithm 1 switches between the DMP and IBVS.
    #[default]
    Switched,
    /// The DMP alone, whatever the camera sees.
    Dmp,
    /// IBVS alone; the camera is stopped as soon as the features are not usable (it never
    /// moves blind).
    Ibvs,
}

/// The parameters of a [`SwitchedController`] beyond the fitted DMP and the goal features.
#[derive(Debug, Clone)]
pub struct Params {
    /// The IBVS law and its ė̂_i filter (k_p and k_v are every servo law's).
    pub ibvs: IbvsSpec,
    /// The visual-servo law σ = IBVS runs and its options (the paper's IBVS by default).
    pub servo: ServoSpec,
    /// Algorithm 1's constants and the usable band [ι̲, ῑ].
    pub supervisor: SupervisorSpec,
    /// The hand-over options beyond the paper (off by default).
    pub handover: HandoverSpec,
    /// How the DMP's phase runs while IBVS is active.
    pub phase: DmpPhase,
    /// What the DMP starts from when it takes over (the run's start, every hand-back).
    pub resume: DmpResume,
    /// ε₂ of P_d in (eq:DMP_Lyapunov).
    pub epsilon_2: f64,
    /// The camera's focal length, px: converts the Kalman filter's corner noise
    /// (`ibvs.kalman_measurement_px`) to normalised coordinates.
    pub focal_px: f64,
    /// The switched system or a baseline.
    pub controller: Controller,
}

impl Params {
    /// The first parameter out of its range, named by its key.
    pub fn check(&self) -> Result<(), Invalid> {
        self.ibvs.check()?;
        self.servo.check()?;
        self.supervisor.check()?;
        self.handover.check()?;
        positive(self.epsilon_2, "dmp.epsilon_2")?;
        positive(self.focal_px, "camera.fx")
    }

    /// The paper's parameters for a camera of focal length `focal_px` (px).
    pub fn paper(focal_px: f64) -> Self {
        Self {
            ibvs: IbvsSpec::default(),
            servo: ServoSpec::default(),
            supervisor: SupervisorSpec::default(),
            handover: HandoverSpec::default(),
            phase: DmpPhase::default(),
            resume: DmpResume::default(),
            epsilon_2: 1.0,
            focal_px,
            controller: Controller::default(),
        }
    }
}

/// The goal: s* and the depths Z* of its points (m), as the camera sees the target from the goal
/// pose c*, and the target's pose there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// s*.
    pub s_star: FeatureVector,
    /// Z*, metres.
    pub z_star: [f64; POINTS],
    /// T_t^{c*}: the target (the frame its points are given in) seen from c*, the pose-based
    /// laws' goal (`servo.law`; the paper's IBVS does not read it). Its origin must be in front
    /// of c*.
    pub goal_from_target: Isometry3<f64>,
}

/// The target's pose estimated from a frame's points (a PnP solve), for the laws that need it
/// ([`ServoSpec::needs_pose`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetPose {
    /// T_t^c, the target in the camera frame.
    pub camera_from_target: Isometry3<f64>,
    /// The depth of each point at that pose, metres, in the order of [`Goal::s_star`].
    pub depths: [f64; POINTS],
}

/// The camera's pose, as the two laws need it.
///
/// IBVS needs only the rotation between the camera and the frame the twist is expressed in
/// (`goal_from_camera`); the DMP needs the camera relative to the goal it was taught. On a robot
/// these are one frame (use [`CameraPose::in_goal_frame`] with the taught goal). A simulation
/// that knows where the target really is (it moved after the demonstration, as in the paper's
/// Experiment 3) gives the true c* and the taught goal apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// T_c^{c*}: the camera in the goal frame c*, the frame the twist and the acceleration are
    /// expressed in; `e_p` and x of the [`Output`] are relative to it.
    pub goal_from_camera: Isometry3<f64>,
    /// The camera in the frame of the goal the DMP was taught (the demonstration's goal).
    pub dmp_goal_from_camera: Isometry3<f64>,
    /// c*'s orientation in the DMP's goal frame: `dmp_goal_from_camera.rotation ·
    /// goal_from_camera.rotation⁻¹` (the identity when the two agree).
    pub dmp_from_goal: UnitQuaternion<f64>,
}

impl CameraPose {
    /// The pose when the DMP's goal is c* itself: the camera relative to the one goal frame.
    pub fn in_goal_frame(goal_from_camera: Isometry3<f64>) -> Self {
        Self {
            goal_from_camera,
            dmp_goal_from_camera: goal_from_camera,
            dmp_from_goal: UnitQuaternion::identity(),
        }
    }
}

/// What the camera gave since the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Camera {
    /// No new frame: the features of the last one hold.
    NoNewFrame,
    /// A frame in which all m points were found, at these normalised coordinates, in the order
    /// of [`Goal::s_star`].
    Found(FeatureVector),
    /// A frame in which all m points were found, and the target's pose estimated from them.
    FoundWithPose(FeatureVector, TargetPose),
    /// A frame in which they were not (not all in view, or not trusted).
    NotFound,
}

/// One control step's input.
#[derive(Debug, Clone, Copy)]
pub struct Input {
    /// Time, seconds, strictly increasing from step to step (Algorithm 1's instants; the ė̂_i
    /// filter divides by the time between frames).
    pub t: f64,
    /// The control period the command is held for, seconds: the DMP's phase advances and the
    /// twist integrates over it.
    pub dt: f64,
    /// Where the camera is.
    pub pose: CameraPose,
    /// ξ_{c*}, the camera's twist now (goal frame; m/s, rad/s): the twist the last step
    /// commanded, or what the robot achieved of it.
    pub twist: Vector6<f64>,
    /// The camera's news.
    pub camera: Camera,
}

/// Algorithm 1's counters after a step, as the paper names them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Counters {
    /// N_σ, switches counted since the last compensation.
    pub n_sigma: u32,
    /// t_e, elapsed time accumulated over the counted switches, seconds.
    pub t_e: f64,
    /// t_c, the compensation time, seconds.
    pub t_c: f64,
    /// τ_a, the average dwell time, seconds.
    pub tau_a: f64,
    /// N_0, the chatter bound.
    pub n_0: u32,
}

/// One control step's output.
#[derive(Debug, Clone)]
pub struct Output {
    /// σ, the active subsystem.
    pub mode: Mode,
    /// Why σ switched at this step, if it did.
    pub switch: Option<SwitchReason>,
    /// The features are usable, but the average dwell-time condition holds the DMP.
    pub held: bool,
    /// A hold began at this step (it did not hold at the step before).
    pub hold_begins: bool,
    /// The compensation time t_c this step set (N_σ reached N̄), seconds.
    pub compensation: Option<f64>,
    /// Compensation time left before IBVS may resume, seconds.
    pub compensation_left: f64,
    /// Algorithm 1's counters after the decision.
    pub counters: Counters,
    /// e_p = [t_c^{c*}; 2 log q_c^{c*}] (m, rad), of [`CameraPose::goal_from_camera`].
    pub e_p: Vector6<f64>,
    /// x = [e_p; ξ_{c*}] of (eq:State).
    pub x: CommonState,
    /// e_i = s − s* of the held features (all points found).
    pub e_i: Option<FeatureVector>,
    /// ė̂_i, the filter's feature-rate estimate, 1/s (all points found).
    pub e_i_rate: Option<FeatureVector>,
    /// All points found and e_i within [ι̲, ῑ].
    pub usable: bool,
    /// ξ̇_{c*}, the commanded acceleration (goal frame; m/s², rad/s²).
    pub accel: Vector6<f64>,
    /// ξ_{c*} to command over the next `dt` (m/s, rad/s, goal frame): the input twist (or the
    /// one handed over at a switch to the DMP) plus `accel · dt`; zero when halted.
    pub twist: Vector6<f64>,
    /// V_d of (eq:DMP_Lyapunov), of the DMP's own state, while the DMP is active.
    pub v_d: Option<f64>,
    /// V_v of (eq:IBVS_Lyapunov) of the e_i the law is fed (the filter's ê_i with
    /// `ibvs.filtered_error`), while IBVS is active.
    pub v_v: Option<f64>,
    /// V_v of the measured e_i (with the same ė̂_i), while IBVS is active.
    pub v_v_measured: Option<f64>,
    /// The canonical systems' phase after this step.
    pub phase: Phase,
    /// The per-component scale of the DMP's forcing term (ones as the paper; see
    /// [`DmpResume::FromState`]).
    pub forcing_scale: Vector6<f64>,
    /// IBVS alone without usable features: the camera is stopped (`twist` and `accel` are zero)
    /// rather than moved blind.
    pub halted: bool,
}

/// A change of the controller's gains while it runs.
#[derive(Debug, Clone)]
pub enum Tuning {
    /// k_p of (eq:IBVS_control), 1/s².
    KP(f64),
    /// k_v of (eq:IBVS_control), 1/s.
    KV(f64),
    /// ῑ, the upper end of the usable band (x, y), normalised image coordinates.
    IotaUpper([f64; 2]),
    /// τ_a, the average dwell time, seconds.
    TauA(f64),
    /// The DMP refitted (new gains change the fit), with P_d recomputed.
    Weights(Box<Weights>),
}

/// The law's output.
struct Command {
    accel: Vector6<f64>,
    v_d: Option<f64>,
    v_v: Option<f64>,
    v_v_measured: Option<f64>,
}

impl Command {
    /// No acceleration and no Lyapunov value: the camera is stopped.
    const STOPPED: Command = Command {
        accel: Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        v_d: None,
        v_v: None,
        v_v_measured: None,
    };

    /// A servo law's camera-frame acceleration `xi_c_dot` converted to c*, with V_v of the fed
    /// and of the measured features when the law has one (the paper's IBVS).
    fn servo(
        pose: &CameraPose,
        xi_c: &Vector6<f64>,
        xi_c_dot: &Vector6<f64>,
        v_v: Option<(f64, f64)>,
    ) -> Command {
        Command {
            accel: twist::goal_acceleration_from_camera(
                &pose.goal_from_camera.rotation,
                xi_c,
                xi_c_dot,
            ),
            v_d: None,
            v_v: v_v.map(|(fed, _)| fed),
            v_v_measured: v_v.map(|(_, measured)| measured),
        }
    }
}

/// The image error of the held features.
struct ImageError {
    e_i: Option<FeatureVector>,
    e_i_rate: Option<FeatureVector>,
    usable: bool,
}

/// The paper's switched controller (or one of its halves), a step at a time.
#[derive(Debug, Clone)]
pub struct SwitchedController {
    params: Params,
    ibvs: Ibvs,
    /// `L̂_i^+` of the features of the current frame.
    pseudo_inverses: PseudoInverses,
    estimator: FeatureRateEstimator,
    weights: Weights,
    p_d: SMatrix<f64, 12, 12>,
    phase: Phase,
    /// The forcing term's scale for the DMP's current start.
    forcing_scale: Vector6<f64>,
    supervisor: Supervisor,
    handover: Handover,
    /// The features of the last frame in which all points were found, until one without.
    features: Option<FeatureVector>,
    /// The target's pose estimated in that frame, if it was.
    target_pose: Option<TargetPose>,
    /// T_t^{c*}, the pose-based laws' goal.
    goal_from_target: Isometry3<f64>,
    previous_mode: Option<Mode>,
    /// The DMP was held by the dwell-time condition since the features last became unusable.
    held: bool,
}

impl SwitchedController {
    /// A controller for the fitted DMP `weights` and the goal features `goal`, its phase at 1,
    /// the supervisor at Algorithm 1's lines 1–5, no features yet; or the first parameter out
    /// of its range, named by its key.
    pub fn new(params: Params, weights: Weights, goal: Goal) -> Result<Self, Invalid> {
        params.check()?;
        weights.gains.check()?;
        let goal_ok = goal.s_star.iter().all(|v| v.is_finite())
            && goal.z_star.iter().all(|z| z.is_finite() && *z > 0.0);
        check(goal_ok, "goal", "s* must be finite and every Z* positive")?;
        let target = goal.goal_from_target.to_homogeneous();
        check(
            target.iter().all(|v| v.is_finite()) && goal.goal_from_target.translation.z > 0.0,
            "goal",
            "the target must be in front of the goal camera c* (T_t^{c*} finite, z > 0)",
        )?;
        Ok(Self {
            ibvs: Ibvs::new(&params.ibvs, goal.s_star, goal.z_star),
            pseudo_inverses: PseudoInverses::default(),
            estimator: FeatureRateEstimator::new(&params.ibvs, params.focal_px),
            p_d: state::dmp_lyapunov_matrix(&weights.gains, params.epsilon_2),
            phase: Phase::START,
            forcing_scale: Vector6::repeat(1.0),
            supervisor: Supervisor::new(&params.supervisor),
            handover: Handover::new(&params.handover),
            features: None,
            target_pose: None,
            goal_from_target: goal.goal_from_target,
            previous_mode: None,
            held: false,
            weights,
            params,
        })
    }

    /// The parameters, with every [`Tuning`] applied.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The IBVS law (its gains, s*, Z*).
    pub fn ibvs(&self) -> &Ibvs {
        &self.ibvs
    }

    /// The fitted DMP.
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// P_d of (eq:DMP_Lyapunov).
    pub fn p_d(&self) -> &SMatrix<f64, 12, 12> {
        &self.p_d
    }

    /// Algorithm 1's state.
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// Change a gain from the next step on; a value its parameter's check refuses is refused
    /// with the same key and message, and nothing changes.
    pub fn retune(&mut self, tuning: Tuning) -> Result<(), Invalid> {
        let mut params = self.params.clone();
        match &tuning {
            Tuning::KP(k_p) => params.ibvs.k_p = *k_p,
            Tuning::KV(k_v) => params.ibvs.k_v = *k_v,
            Tuning::IotaUpper(iota_upper) => params.supervisor.iota_upper = *iota_upper,
            Tuning::TauA(tau_a) => params.supervisor.tau_a = Some(*tau_a),
            Tuning::Weights(weights) => weights.gains.check()?,
        }
        params.check()?;
        match tuning {
            Tuning::KP(k_p) => {
                self.ibvs.k_p = k_p;
                self.params.ibvs.k_p = k_p;
            }
            Tuning::KV(k_v) => {
                self.ibvs.k_v = k_v;
                self.params.ibvs.k_v = k_v;
            }
            Tuning::IotaUpper(iota_upper) => self.params.supervisor.iota_upper = iota_upper,
            Tuning::TauA(tau_a) => {
                self.supervisor.tau_a = tau_a;
                self.params.supervisor.tau_a = Some(tau_a);
            }
            Tuning::Weights(weights) => {
                self.p_d = state::dmp_lyapunov_matrix(&weights.gains, self.params.epsilon_2);
                self.weights = *weights;
            }
        }
        Ok(())
    }

    /// One control step: camera & features → supervisor → law → integrate.
    pub fn step(&mut self, input: &Input) -> Output {
        let pose = &input.pose;
        let e_p = state::pose_error(&pose.goal_from_camera);
        let x = state::common_state(&e_p, &input.twist);
        let xi_c = twist::camera_twist(&pose.goal_from_camera.rotation, &input.twist);
        self.sense(input.t, input.camera, &xi_c);
        let image = self.image_error();
        let (decision, switch, hold_begins) = self.supervise(input.t, image.usable);
        let twist = self.take_over(decision.mode, switch, pose, &input.twist);
        let halted = self.params.controller == Controller::Ibvs && !image.usable;
        let command = match halted {
            true => Command::STOPPED,
            false => self.law(decision.mode, pose, &twist, &xi_c, &image),
        };
        let twist = if halted { Vector6::zeros() } else { twist };
        let twist = twist::integrate(&twist, &command.accel, input.dt);
        self.advance_phase(decision.mode, input.dt);
        let s = &self.supervisor;
        Output {
            mode: decision.mode,
            switch,
            held: decision.held,
            hold_begins,
            compensation: decision.compensation_set.then_some(s.t_c),
            compensation_left: s.compensation_left(input.t),
            counters: Counters {
                n_sigma: s.n_sigma,
                t_e: s.t_e,
                t_c: s.t_c,
                tau_a: s.tau_a,
                n_0: s.n_0,
            },
            e_p,
            x,
            e_i: image.e_i,
            e_i_rate: image.e_i_rate,
            usable: image.usable,
            accel: command.accel,
            twist,
            v_d: command.v_d,
            v_v: command.v_v,
            v_v_measured: command.v_v_measured,
            phase: self.phase,
            forcing_scale: self.forcing_scale,
            halted,
        }
    }

    /// The twist the law and the integrator go on from. When the DMP takes over (at the first
    /// step, or from IBVS) it starts as `params.resume` says: from the current state at rest
    /// with its phase at 1 and its forcing term scaled to this start, or as the paper, with the
    /// twist IBVS left (bounded with `handover.max_twist`).
    fn take_over(
        &mut self,
        mode: Mode,
        switch: Option<SwitchReason>,
        pose: &CameraPose,
        twist: &Vector6<f64>,
    ) -> Vector6<f64> {
        let first = self.previous_mode.is_none();
        let handed_back = switch.map(SwitchReason::to) == Some(Mode::Dmp);
        self.previous_mode = Some(mode);
        let starts = mode == Mode::Dmp && (first || handed_back);
        match (starts, self.params.resume) {
            (true, DmpResume::FromState) => {
                self.phase = Phase::START;
                let e_p = state::pose_error(&pose.dmp_goal_from_camera);
                self.forcing_scale = self.weights.scale_for(&e_p);
                if first { *twist } else { Vector6::zeros() }
            }
            (true, DmpResume::AsPrinted) if handed_back => self.handover.inherited_twist(twist),
            _ => *twist,
        }
    }

    /// Camera & features: a new frame's features (and the target's pose, if estimated) are
    /// held, and ė̂_i's filter takes them with the model's rate `L_i(s, Z*) ξ_c` (the paper's
    /// matrix, whatever `servo.interaction` chooses for the law); a frame without them drops the
    /// held ones and resets it.
    fn sense(&mut self, t: f64, camera: Camera, xi_c: &Vector6<f64>) {
        let (s, target_pose) = match camera {
            Camera::NoNewFrame => return,
            Camera::Found(s) => (s, None),
            Camera::FoundWithPose(s, pose) => (s, Some(pose)),
            Camera::NotFound => {
                self.estimator.reset();
                self.features = None;
                self.target_pose = None;
                return;
            }
        };
        let e_i = self.ibvs.error(&s);
        let model = ibvs::model_feature_rate(&self.ibvs, &s, xi_c);
        self.estimator.update(t, &e_i, &model);
        self.features = Some(s);
        self.target_pose = target_pose;
    }

    /// `e_i`, ė̂_i and usability of the held features: within the band, and with the target's
    /// pose when the law needs it.
    fn image_error(&self) -> ImageError {
        let e_i = self.features.map(|s| self.ibvs.error(&s));
        ImageError {
            e_i,
            e_i_rate: e_i.map(|_| self.estimator.rate()),
            usable: e_i.is_some_and(|e| self.params.supervisor.within_band(&e))
                && !self.pose_missing(),
        }
    }

    /// The held features' e_i lies within [ι̲, ῑ].
    fn in_band(&self) -> bool {
        let e_i = self.features.map(|s| self.ibvs.error(&s));
        e_i.is_some_and(|e| self.params.supervisor.within_band(&e))
    }

    /// The law needs the target's pose and the held frame gave none.
    fn pose_missing(&self) -> bool {
        self.params.servo.needs_pose() && self.target_pose.is_none()
    }

    /// Algorithm 1 for the switched system (on the usability the hand-over's hysteresis lets
    /// through), a fixed subsystem for a baseline; the `restart` phase reading resets the
    /// canonical systems at a DMP activation. Returns the decision, why σ switched, and
    /// whether a hold by the dwell-time condition begins.
    fn supervise(&mut self, t: f64, usable: bool) -> (Decision, Option<SwitchReason>, bool) {
        let seen_usable = self.handover.debounce(t, usable);
        let fixed = |mode| Decision {
            mode,
            switched: false,
            held: false,
            compensation_set: false,
        };
        let decision = match self.params.controller {
            Controller::Switched => self.supervisor.decide(t, seen_usable),
            Controller::Dmp => fixed(Mode::Dmp),
            Controller::Ibvs => fixed(Mode::Ibvs),
        };
        if decision.mode == Mode::Dmp
            && self.params.phase == DmpPhase::Restart
            && self.previous_mode == Some(Mode::Ibvs)
        {
            self.phase = Phase::START;
        }
        let switch = decision.switched.then(|| match decision.mode {
            Mode::Ibvs if self.held => SwitchReason::CompensationElapsed,
            Mode::Ibvs => SwitchReason::FeaturesUsable,
            Mode::Dmp if self.pose_missing() && self.in_band() => SwitchReason::PoseLost,
            Mode::Dmp if self.features.is_some() => SwitchReason::LeftBand,
            Mode::Dmp => SwitchReason::FeaturesLost,
        });
        let hold_begins = decision.held && !self.held;
        self.held = decision.held || (self.held && decision.mode == Mode::Dmp && usable);
        (decision, switch, hold_begins)
    }

    /// The active subsystem's acceleration ξ̇_{c*} (goal frame) and Lyapunov value.
    fn law(
        &mut self,
        mode: Mode,
        pose: &CameraPose,
        twist: &Vector6<f64>,
        xi_c: &Vector6<f64>,
        image: &ImageError,
    ) -> Command {
        match (mode, self.features) {
            (Mode::Dmp, _) => self.dmp_law(pose, twist),
            (Mode::Ibvs, Some(measured)) if self.params.servo.law == ServoLaw::Ibvs => {
                self.ibvs_law(pose, xi_c, &measured, image)
            }
            (Mode::Ibvs, Some(_)) => self.pose_law(pose, xi_c),
            // IBVS runs on usable features only: the supervisor does not choose it without
            // them, and the IBVS-alone baseline is halted.
            (Mode::Ibvs, None) => Command::STOPPED,
        }
    }

    /// (eq:Combined_DMP_dynamics) in the DMP's own goal frame (which differs from c* only when
    /// the target moved after the demonstration); both frames are fixed, so the twist and its
    /// derivative convert by one rotation. V_d is of the DMP's own state.
    fn dmp_law(&self, pose: &CameraPose, twist: &Vector6<f64>) -> Command {
        let e_p_dmp = state::pose_error(&pose.dmp_goal_from_camera);
        let xi_dmp = twist::rotate_twist(&pose.dmp_from_goal, twist);
        let accel_dmp = dmp::acceleration(
            &self.weights,
            &e_p_dmp,
            &xi_dmp,
            &self.phase,
            &self.forcing_scale,
        );
        let x_dmp = state::common_state(&e_p_dmp, &xi_dmp);
        Command {
            accel: twist::rotate_twist(&pose.dmp_from_goal.inverse(), &accel_dmp),
            v_d: Some(state::dmp_lyapunov(&self.p_d, &x_dmp)),
            v_v: None,
            v_v_measured: None,
        }
    }

    /// (eq:IBVS_control) at the measured features (or the filter's, with
    /// `ibvs.filtered_error`), its camera-frame acceleration converted to c*.
    fn ibvs_law(
        &mut self,
        pose: &CameraPose,
        xi_c: &Vector6<f64>,
        measured: &FeatureVector,
        image: &ImageError,
    ) -> Command {
        let rate = image.e_i_rate.unwrap_or_default();
        let filtered = match (self.params.ibvs.filtered_error, self.estimator.error()) {
            (true, Some(e)) => Some(e + self.ibvs.s_star),
            _ => None,
        };
        let s = filtered.unwrap_or(*measured);
        let l_pinv = self.interaction_pseudo_inverse(&s);
        let (xi_c_dot, v_v) = match &self.params.servo.adaptive_gain {
            None => self.ibvs.law_with(&l_pinv, &s, &rate),
            Some(adaptive) => {
                let k_p = adaptive.gain((l_pinv * self.ibvs.error(&s)).amax());
                self.ibvs.law_with_gain(&l_pinv, &s, &rate, k_p)
            }
        };
        // V_v of the measured features too, so that "V_v falls" is checked on the plant and
        // not on the filter's ê_i (the same value without the filter).
        let v_v_measured = match filtered {
            Some(_) => {
                let l_pinv = self.interaction_pseudo_inverse(measured);
                self.ibvs
                    .lyapunov_with(&l_pinv, &self.ibvs.error(measured), &rate)
            }
            None => v_v,
        };
        Command::servo(pose, xi_c, &xi_c_dot, Some((v_v, v_v_measured)))
    }

    /// `L̂_i^+` at `s` as `servo.interaction` and `servo.depth` choose `L̂_i`: the paper's
    /// `L_i(s, Z*)` kept between frames ([`PseudoInverses`]), another computed at each step.
    fn interaction_pseudo_inverse(&mut self, s: &FeatureVector) -> InteractionPseudoInverse {
        let servo = &self.params.servo;
        if (servo.interaction, servo.depth) == (InteractionAt::Current, DepthSource::ZStar) {
            return self.pseudo_inverses.at(&self.ibvs, s);
        }
        let depths = self.target_pose.as_ref().map(|pose| &pose.depths);
        let l = servo::ibvs_interaction(servo, s, &self.ibvs.s_star, &self.ibvs.z_star, depths);
        ibvs::pseudo_inverse(&l)
    }

    /// A pose-based law ([`servo::pose_task`]) in the acceleration form of
    /// [`servo::acceleration`] with the IBVS gains (k_p adaptive if `servo.adaptive_gain`), its
    /// camera-frame acceleration converted to c*; no Lyapunov value (the paper's V_v is IBVS's).
    /// It runs on a pose only: the supervisor does not choose it without one.
    fn pose_law(&self, pose: &CameraPose, xi_c: &Vector6<f64>) -> Command {
        let servo = &self.params.servo;
        let task = self.target_pose.and_then(|target| {
            servo::pose_task(
                servo.law,
                &target.camera_from_target,
                &self.goal_from_target,
            )
        });
        let Some(task) = task else {
            return Command::STOPPED;
        };
        let twist_to_goal = task.twist_to_goal();
        let k_p = servo::gain(self.ibvs.k_p, servo.adaptive_gain.as_ref(), &twist_to_goal);
        let xi_c_dot = servo::acceleration(&twist_to_goal, k_p, self.ibvs.k_v, xi_c);
        Command::servo(pose, xi_c, &xi_c_dot, None)
    }

    /// Advance the canonical systems by `dt`, or hold them while IBVS runs in the `paused`
    /// reading.
    fn advance_phase(&mut self, mode: Mode, dt: f64) {
        if mode == Mode::Ibvs && self.params.phase == DmpPhase::Paused {
            return;
        }
        self.phase.advance(&self.weights.gains, dt);
    }
}

#[cfg(test)]
mod tests;
