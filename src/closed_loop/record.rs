//! What a control step hands to telemetry, the summary and the report.

use crate::faults::Fault;
use crate::features::{FeatureVector, Measurement};
use crate::state::CommonState;
use crate::supervisor::{Decision, Supervisor};
use crate::vision::Detection;
pub use crate::vision::trust::RejectedCorners;
use crate::world::ArmState;
use crate::world::arm::JointVector;
use nalgebra::{Isometry3, Vector6};

/// Which controller runs: the paper's switched system, or one of its halves as a baseline.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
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

/// What the camera stage produced this step.
#[derive(Debug, Clone, Default)]
pub struct Sensed {
    /// The features of the camera frame taken at this step, if one was due.
    pub frame: Option<Measurement>,
    /// The rendered frame (`features = "detected"`).
    pub camera_frame: Option<CameraFrame>,
    /// A fault injected into this frame.
    pub fault: Option<Fault>,
    /// A detection the trust gates rejected.
    pub rejection: Option<RejectedCorners>,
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
    /// The theory's checks (measured by the run loop).
    pub theory: std::time::Duration,
    /// Camera frames taken.
    pub frames: u64,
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
    /// V_v, while IBVS is active, of the e_i the law is fed (the filter's ê_i with
    /// `ibvs.filtered_error`).
    pub v_v: Option<f64>,
    /// V_v of the measured e_i (and the same ė̂_i), while IBVS is active: what the plant does,
    /// whatever the filter says.
    pub v_v_measured: Option<f64>,
    /// Commanded joint velocities after clamping, rad/s.
    pub qdot_command: JointVector,
    /// Smallest singular value of the camera Jacobian.
    pub sigma_min: f64,
    /// The damping λ the resolved-rate solve used at that singular value.
    pub damping: f64,
    /// Canonical variables (z_p, z_o).
    pub phase: (f64, f64),
    /// IBVS-only baseline without usable features: the arm was stopped instead of moved.
    pub halted: bool,
    /// The rendered frame of this step's camera frame (`features = "detected"`).
    pub camera_frame: Option<CameraFrame>,
    /// A fault injected into this step's camera frame.
    pub fault: Option<Fault>,
    /// A detection of this step's camera frame that the trust gates rejected.
    pub rejection: Option<RejectedCorners>,
    /// The marker as it is at this step.
    pub world_from_marker: Isometry3<f64>,
}
