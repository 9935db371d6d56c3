//! What a control step hands to telemetry, the summary and the report.

use crate::faults::Fault;
use crate::features::Measurement;
use crate::vision::Detection;
pub use crate::vision::trust::RejectedCorners;
use crate::world::ArmState;
use crate::world::arm::JointVector;
use dmp_ibvs_control::controller::Output;
use nalgebra::Isometry3;

/// A rendered camera frame and what the detector made of it.
#[derive(Debug, Clone)]
pub struct CameraFrame {
    /// Gray levels, row-major, `width × height`, of the frames telemetry shows
    /// (`vision.image_log_hz`); none on the others.
    pub image: Option<Vec<u8>>,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// The detector's output (recorded pixels).
    pub detection: Detection,
    /// The analytic projection of the corners (ideal pixels), for comparison.
    pub projected: Measurement,
}

/// Wall-clock time the camera stage spent, accumulated over a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct VisionTimings {
    /// Rendering camera frames.
    pub render: std::time::Duration,
    /// ArUco detection.
    pub detect: std::time::Duration,
    /// Camera frames taken.
    pub frames: u64,
}

/// Wall-clock time spent in the blocks of the loop that take it, accumulated over a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Timings {
    /// The camera stage.
    pub vision: VisionTimings,
    /// Physics steps.
    pub physics: std::time::Duration,
}

/// A fixture at one step: whether it is there, and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixtureState {
    /// Present at this step (an occluder in one of its windows, or always).
    pub present: bool,
    /// Its box's pose in world.
    pub world_from_fixture: Option<Isometry3<f64>>,
}

/// Everything one control step produced, stage by stage, for the taps (telemetry, the theory,
/// the summary) and the report.
#[derive(Debug, Clone)]
pub struct StepRecord {
    /// Control step index.
    pub step: u64,
    /// Simulated time at the start of the step, seconds.
    pub t: f64,
    /// Stage 1: the arm as read at the start of the step (on the free camera, its pose alone:
    /// no joints, an empty q, q̇ and Jacobian).
    pub arm: ArmState,
    /// Stage 1: the pose of each arm link but the fixed root, in the arm's order (empty without
    /// the arm).
    pub link_poses: Vec<Option<Isometry3<f64>>>,
    /// The world's fixtures, in the world's order.
    pub fixtures: Vec<FixtureState>,
    /// The marker as it is at this step.
    pub world_from_marker: Isometry3<f64>,
    /// T_{c*}^w, the goal camera frame as it is at this step.
    pub world_from_goal: Isometry3<f64>,
    /// T_c^{c*}.
    pub goal_from_camera: Isometry3<f64>,
    /// Stage 2: the camera frame taken at this step, if one was due.
    pub frame: Option<Measurement>,
    /// Stage 2: the features held from the latest camera frame.
    pub measurement: Measurement,
    /// Stage 2: the corners' projection at this step, without occlusion.
    pub truth: Measurement,
    /// Stage 2: the rendered frame of this step's camera frame (`features = "detected"`), boxed:
    /// most steps have none, and every step's record is moved.
    pub camera_frame: Option<Box<CameraFrame>>,
    /// Stage 2: a fault injected into this step's camera frame.
    pub fault: Option<Fault>,
    /// Stage 2: a detection of this step's camera frame that the trust gates rejected.
    pub rejection: Option<RejectedCorners>,
    /// Stages 3–5: the controller's output (Algorithm 1's decision, the law's acceleration and
    /// Lyapunov value, the integrated twist).
    pub control: Output,
    /// Stage 6: commanded joint velocities after clamping, rad/s (none on the free camera).
    pub qdot_command: JointVector,
    /// Stage 6: smallest singular value of the camera Jacobian.
    pub sigma_min: f64,
    /// Stage 6: the damping λ the resolved-rate solve used at that singular value.
    pub damping: f64,
}
