//! The scene schema: one struct per TOML table, with defaults from the paper where it gives them.

use dmp_ibvs_control::demonstration::Demonstration;
use dmp_ibvs_control::dmp::{self, DmpPhase, DmpResume, FitError, Gains, Weights};
use dmp_ibvs_control::handover::HandoverSpec;
use dmp_ibvs_control::ibvs::IbvsSpec;
use dmp_ibvs_control::servo::ServoSpec;
use dmp_ibvs_control::supervisor::SupervisorSpec;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A validated scene.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Human-readable name, shown in the viewer and the summary.
    pub name: String,
    /// Simulated duration of a run, seconds.
    pub duration: f64,
    /// Where the image features come from: OpenCV's ArUco detector on rendered frames (the
    /// paper's pipeline) or the analytic projection of the corners.
    #[serde(default = "d_features")]
    pub features: FeatureSource,
    /// Rendering and detection options (used with `features = "detected"`).
    #[serde(default)]
    pub vision: VisionSpec,
    /// Simulation, control and camera rates.
    #[serde(default)]
    pub rates: Rates,
    /// The arm and where it starts.
    pub robot: Robot,
    /// Pinhole intrinsics and resolution of the hand camera.
    #[serde(default)]
    pub camera: Camera,
    /// The table the marker lies on.
    pub table: Table,
    /// The ArUco marker whose four corners are the image features (m = 4).
    pub marker: Marker,
    /// The goal camera frame c*, relative to the marker.
    pub goal: Goal,
    /// Static boxes in the world (collide with the arm, hide the marker from the camera).
    #[serde(default)]
    pub obstacles: Vec<BoxSpec>,
    /// Boxes that hide the marker only during their time windows (no contact with the arm).
    #[serde(default)]
    pub occluders: Vec<Occluder>,
    /// The DMP of Eq. (eq:Combined_DMP_dynamics).
    pub dmp: DmpSpec,
    /// The IBVS law of Eq. (eq:IBVS_control).
    #[serde(default)]
    pub ibvs: IbvsSpec,
    /// The visual-servo law σ = IBVS runs (the paper's IBVS by default) and its options.
    #[serde(default)]
    pub servo: ServoSpec,
    /// Algorithm 1's constants and thresholds.
    #[serde(default)]
    pub supervisor: SupervisorSpec,
    /// Damped least-squares resolved-rate mapping.
    #[serde(default)]
    pub resolved_rate: ResolvedRateSpec,
    /// When a run counts as diverged, and when as converged.
    #[serde(default)]
    pub limits: RunLimits,
    /// Faults injected on purpose (none by default).
    #[serde(default)]
    pub faults: FaultSpec,
    /// Hand-over options beyond the paper (off by default).
    #[serde(default)]
    pub handover: HandoverSpec,
    /// Whether the paper's theorems are checked on the run (`crate::theory`).
    #[serde(default)]
    pub theory: TheorySpec,
}

/// The theory tap: Theorems 1–3 checked on every control step, or not at all.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TheorySpec {
    /// Check the theorems (default). Off, the run has no `signals/theory/*`, no theory events
    /// and an empty theory table; the loop itself is unchanged (the tap never steers it).
    pub enabled: bool,
}

impl Default for TheorySpec {
    fn default() -> Self {
        Self { enabled: true }
    }
}

/// The feature source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize, strum::Display)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum FeatureSource {
    /// Render the camera frame and detect the marker with OpenCV's ArUco module.
    Detected,
    /// Project the corners analytically (visibility by ray casts).
    Projected,
}

fn d_features() -> FeatureSource {
    FeatureSource::Detected
}

/// Rendering and detection options.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionSpec {
    /// σ of Gaussian pixel noise, gray levels.
    pub noise_sigma: f64,
    /// σ of a Gaussian blur, pixels (0: none).
    pub blur_sigma: f64,
    /// Brightness gain (1: unchanged).
    pub brightness: f64,
    /// Plumb-bob lens distortion [k1, k2, p1, p2, k3]; the detector path undistorts the corners.
    pub distortion: Option<[f64; 5]>,
    /// Seed of the pixel noise.
    pub seed: u64,
    /// Rate at which camera frames are logged to Rerun (JPEG), Hz; 0 logs none.
    pub image_log_hz: f64,
    /// OpenCV's corner refinement of the ArUco detector.
    pub corner_refinement: CornerRefinement,
    /// Where the detector looks in each frame.
    pub search: Search,
    /// The `track` search looks for a lost marker in the whole frame scaled by this factor,
    /// in [0.1, 1], and measures what it finds at full resolution around it (1: the whole frame
    /// at full resolution).
    pub find_scale: f64,
    /// Up to this many camera frames in a row without the marker (not found, rejected or
    /// dropped) keep the last complete features instead of losing them (0: as the paper).
    pub hold_frames: usize,
    /// When a detection is trusted.
    pub trust: TrustSpec,
}

/// Where the ArUco detector looks in a camera frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Search {
    /// A region around the corners found in the last frame, moved on by their last motion;
    /// the whole frame when the marker is not found there or there is no track.
    Track,
    /// The whole frame, every frame.
    FullFrame,
}

/// OpenCV's ArUco corner refinement (`cornerRefinementMethod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CornerRefinement {
    /// `CORNER_REFINE_SUBPIX`: `cornerSubPix` on each corner.
    Subpix,
    /// `CORNER_REFINE_CONTOUR`: lines fitted to the contour's sides, intersected.
    Contour,
    /// `CORNER_REFINE_APRILTAG`: AprilTag's edge refinement on a decimated image.
    Apriltag,
}

/// The trust gates a detection must pass before its corners reach the supervisor and IBVS.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrustSpec {
    /// Whether the gates run (off: every detection is handed on, as before issue 7).
    pub enabled: bool,
    /// A corner closer than this to the image border rejects the detection, px.
    pub border_margin_px: f64,
    /// Refinements restarted at (±0.7, ±0.7) px from a corner must return within this distance, px
    /// (`subpix` refinement only).
    pub refinement_tolerance_px: f64,
    /// Largest ratio of the longest to the shortest side of the quadrilateral.
    pub max_side_ratio: f64,
    /// Largest corner residual of the marker square's best-fitting pose, px.
    pub max_reprojection_px: f64,
    /// At the fitted pose, a quiet-zone or black-border sample further than this fraction of
    /// the contrast from its band's median rejects the detection (something covers part of the
    /// marker).
    pub contrast_tolerance: f64,
}

impl Default for TrustSpec {
    fn default() -> Self {
        Self {
            enabled: true,
            border_margin_px: 6.0,
            refinement_tolerance_px: 0.1,
            max_side_ratio: 4.0,
            max_reprojection_px: 1.0,
            contrast_tolerance: 0.25,
        }
    }
}

impl Default for VisionSpec {
    fn default() -> Self {
        Self {
            noise_sigma: 0.0,
            blur_sigma: 0.0,
            brightness: 1.0,
            distortion: None,
            seed: 1,
            image_log_hz: 5.0,
            corner_refinement: CornerRefinement::Subpix,
            search: Search::Track,
            find_scale: 0.5,
            hold_frames: 0,
            trust: TrustSpec::default(),
        }
    }
}

/// Rates of the three clocks, in Hz.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Rates {
    /// Physics step rate; must be a whole multiple of `control_hz`.
    pub physics_hz: f64,
    /// Control (supervisor + controller + resolved rate) rate.
    pub control_hz: f64,
    /// Camera frame rate (the paper: 30 fps).
    pub camera_hz: f64,
    /// Constraint-solver iterations per physics step (rapier's PGS; the joint servos are
    /// solved there).
    pub solver_iterations: usize,
}

impl Default for Rates {
    fn default() -> Self {
        Self {
            physics_hz: 120.0,
            control_hz: 120.0,
            camera_hz: 30.0,
            solver_iterations: 2,
        }
    }
}

/// What carries the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The simulated Baxter arm (rapier multibody), the camera on its hand.
    #[default]
    Arm,
    /// A free-flying camera whose twist is integrated directly, starting where the arm's camera
    /// is at `initial_q`.
    FreeCamera,
}

/// The simulated arm: its URDF, which of its joints are driven, where the camera sits on it and
/// where it stands (see [`super::chain`] for the defaults).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// The plant: the arm (default) or a free-flying camera.
    #[serde(default)]
    pub kind: PlantKind,
    /// URDF of the arm (relative to the scene file).
    pub urdf: PathBuf,
    /// Height of the URDF's root frame above the floor (world z), metres, with the root at the
    /// world's x = y = 0 and unturned (default 0.93, Baxter's pedestal). `base_position` and
    /// `base_rpy` place it anywhere instead.
    pub base_height: Option<f64>,
    /// The URDF's root frame in world, metres (instead of `base_height`).
    pub base_position: Option<[f64; 3]>,
    /// Its roll, pitch, yaw in world, radians.
    #[serde(default)]
    pub base_rpy: [f64; 3],
    /// The actuated joints, root first (default: every movable joint on the chain from the
    /// URDF's root to `camera_link`).
    pub joints: Option<Vec<String>>,
    /// The URDF link the camera is mounted on (default: the URDF's one end link).
    pub camera_link: Option<String>,
    /// The camera's optical frame (+z viewing direction, +x image right, +y image down) in
    /// `camera_link`'s frame, metres: a flange mount.
    #[serde(default)]
    pub camera_position: [f64; 3],
    /// Its roll, pitch, yaw in `camera_link`'s frame, radians.
    #[serde(default)]
    pub camera_rpy: [f64; 3],
    /// Initial joint angles, one per actuated joint in chain order, radians.
    pub initial_q: Vec<f64>,
}

/// The default height of the URDF's root above the floor, metres (Baxter's pedestal).
pub const DEFAULT_BASE_HEIGHT: f64 = 0.93;

impl Default for Robot {
    fn default() -> Self {
        Self {
            kind: PlantKind::default(),
            urdf: PathBuf::new(),
            base_height: None,
            base_position: None,
            base_rpy: [0.0; 3],
            joints: None,
            camera_link: None,
            camera_position: [0.0; 3],
            camera_rpy: [0.0; 3],
            initial_q: Vec::new(),
        }
    }
}

impl Robot {
    /// The URDF's root frame in world.
    pub fn world_from_base(&self) -> nalgebra::Isometry3<f64> {
        let position = self.base_position.unwrap_or([
            0.0,
            0.0,
            self.base_height.unwrap_or(DEFAULT_BASE_HEIGHT),
        ]);
        dmp_ibvs_control::pose::placed(position, self.base_rpy)
    }

    /// The camera's optical frame in `camera_link`'s frame.
    pub fn link_from_camera(&self) -> nalgebra::Isometry3<f64> {
        dmp_ibvs_control::pose::placed(self.camera_position, self.camera_rpy)
    }
}

/// Pinhole camera model.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            fx: 407.1,
            fy: 407.1,
            cx: 323.4,
            cy: 205.6,
            width: 640,
            height: 420,
        }
    }
}

/// The table: a box whose top face the marker lies on.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Centre of the top face in world, metres.
    pub top_center: [f64; 3],
    /// Full extents (x, y, thickness), metres.
    pub size: [f64; 3],
}

/// The ArUco marker.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    /// OpenCV predefined dictionary name, e.g. `DICT_4X4_50`.
    pub dictionary: String,
    /// Marker id in that dictionary.
    pub id: u32,
    /// Side length of the black square, metres.
    pub side: f64,
    /// Centre of the marker in world, metres.
    pub position: [f64; 3],
    /// Roll, pitch, yaw of the marker frame in world (z out of the marker face), radians.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// How the marker moves (the paper's future work); it stands still without this table.
    #[serde(default)]
    pub motion: Option<MotionSpec>,
}

/// The marker's motion: a translation of its centre from `marker.position`, in world, either at
/// a constant velocity or through waypoints (exactly one of the two).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// Constant velocity, m/s, from `start` to `end`.
    pub velocity: Option<[f64; 3]>,
    /// When the constant-velocity motion starts, seconds.
    #[serde(default)]
    pub start: f64,
    /// When it ends, seconds (default: never).
    pub end: Option<f64>,
    /// `[t, dx, dy, dz]` rows: the offset (m) at time t (s), linear in between, held before the
    /// first and after the last; times increasing.
    pub waypoints: Option<Vec<[f64; 4]>>,
}

/// The goal camera frame c*, given in the marker frame.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Goal {
    /// Position of c* in the marker frame, metres.
    pub position: [f64; 3],
    /// Roll, pitch, yaw of c* in the marker frame, radians.
    pub rpy: [f64; 3],
}

/// A box in world.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Name used for its entity path.
    pub name: String,
    /// Centre in world, metres.
    pub center: [f64; 3],
    /// Full extents, metres.
    pub size: [f64; 3],
    /// Roll, pitch, yaw in world, radians.
    #[serde(default)]
    pub rpy: [f64; 3],
}

/// A box that hides the marker during time windows.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Occluder {
    /// Name used for its entity path.
    pub name: String,
    /// Centre in world while it covers, metres.
    pub center: [f64; 3],
    /// Full extents, metres.
    pub size: [f64; 3],
    /// Roll, pitch, yaw in world, radians.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// `[start, end)` intervals of simulated time in which it is present, seconds.
    pub windows: Vec<[f64; 2]>,
}

/// DMP parameters (paper: Experiment 1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DmpSpec {
    /// Demonstration CSV the weights are fitted to (relative to the scene file).
    pub demonstration: PathBuf,
    /// α_v.
    #[serde(default = "d_alpha_v")]
    pub alpha_v: f64,
    /// β_v.
    #[serde(default = "d_beta_v")]
    pub beta_v: f64,
    /// α_ω.
    #[serde(default = "d_alpha_w")]
    pub alpha_w: f64,
    /// β_ω.
    #[serde(default = "d_beta_w")]
    pub beta_w: f64,
    /// α_{z_p}.
    #[serde(default = "d_one")]
    pub alpha_zp: f64,
    /// α_{z_o}.
    #[serde(default = "d_one")]
    pub alpha_zo: f64,
    /// τ, the temporal scaling constant, seconds.
    #[serde(default = "d_tau")]
    pub tau: f64,
    /// N_p, number of position basis functions.
    #[serde(default = "d_basis")]
    pub basis_p: usize,
    /// N_o, number of orientation basis functions.
    #[serde(default = "d_basis")]
    pub basis_o: usize,
    /// ε_2 of P_d in (eq:DMP_Lyapunov).
    #[serde(default = "d_one")]
    pub epsilon_2: f64,
    /// Canonical-system behaviour across switches.
    #[serde(default = "d_phase")]
    pub phase: DmpPhase,
    /// What the DMP starts from when it takes over: `from_state` (at rest, phase 1, forcing
    /// scaled to the current start) or `as_printed` (the paper: phase, forcing and the twist
    /// IBVS left go on).
    #[serde(default)]
    pub resume: DmpResume,
    /// Where the marker was when the demonstration was recorded (world, m); the DMP's goal is
    /// the scene's goal relative to this pose. Default: `marker.position` (Experiment 3 moves the
    /// marker without telling the DMP).
    #[serde(default)]
    pub trained_marker_position: Option<[f64; 3]>,
    /// Orientation of the marker at recording time (default: `marker.rpy`).
    #[serde(default)]
    pub trained_marker_rpy: Option<[f64; 3]>,
}

impl DmpSpec {
    /// The DMP's gains.
    pub fn gains(&self) -> Gains {
        Gains {
            alpha_v: self.alpha_v,
            beta_v: self.beta_v,
            alpha_w: self.alpha_w,
            beta_w: self.beta_w,
            alpha_zp: self.alpha_zp,
            alpha_zo: self.alpha_zo,
            tau: self.tau,
        }
    }

    /// Fit the weights (eq:Optimization) to `demonstration` with these gains and basis counts.
    pub fn fit(&self, demonstration: &Demonstration) -> Result<Weights, FitError> {
        dmp::fit(demonstration, self.gains(), self.basis_p, self.basis_o)
    }
}

fn d_alpha_v() -> f64 {
    Gains::PAPER.alpha_v
}
fn d_beta_v() -> f64 {
    Gains::PAPER.beta_v
}
fn d_alpha_w() -> f64 {
    Gains::PAPER.alpha_w
}
fn d_beta_w() -> f64 {
    Gains::PAPER.beta_w
}
fn d_one() -> f64 {
    1.0
}
fn d_tau() -> f64 {
    Gains::PAPER.tau
}
fn d_basis() -> usize {
    30
}
fn d_phase() -> DmpPhase {
    DmpPhase::Continuous
}

/// Damped least-squares parameters.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ResolvedRateSpec {
    /// Largest damping λ_max, applied as the smallest singular value reaches 0.
    pub damping_max: f64,
    /// Singular value below which damping starts to grow.
    pub singular_threshold: f64,
}

impl Default for ResolvedRateSpec {
    fn default() -> Self {
        Self {
            damping_max: 0.05,
            singular_threshold: 0.05,
        }
    }
}

/// When a run is declared diverged, and when converged.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunLimits {
    /// Largest ‖e_p‖ allowed at any time before the run is stopped as diverged.
    pub max_pose_error: f64,
    /// Largest final ‖e_p‖ (mean of the last camera-frame samples) of a converged run.
    pub converged_pose_error: f64,
}

impl Default for RunLimits {
    fn default() -> Self {
        Self {
            max_pose_error: 5.0,
            converged_pose_error: 0.02,
        }
    }
}

/// Faults injected on purpose, from a seeded generator.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultSpec {
    /// Seed of the fault generator.
    pub seed: u64,
    /// Probability per camera frame that a detection is dropped.
    pub dropout_probability: f64,
    /// Probability per camera frame that one corner of a detection is moved by `spike_px`.
    pub spike_probability: f64,
    /// Size of a false-detection spike, px.
    pub spike_px: f64,
    /// Features reach the supervisor this many camera frames late.
    pub latency_frames: usize,
}

impl Default for FaultSpec {
    fn default() -> Self {
        Self {
            seed: 7,
            dropout_probability: 0.0,
            spike_probability: 0.0,
            spike_px: 20.0,
            latency_frames: 0,
        }
    }
}

impl Scene {
    pub(super) fn resolve_paths(&mut self, folder: &Path) {
        for path in [&mut self.robot.urdf, &mut self.dmp.demonstration] {
            if path.is_relative() {
                *path = folder.join(&*path);
            }
        }
    }

    /// Whether a run of the scene checks the paper's theory: it is on (`theory.enabled`) and
    /// the servo law is the paper's, the law its constants are for.
    pub fn checks_theory(&self) -> bool {
        self.theory.enabled && self.servo.papers_law()
    }

    /// Number of physics steps per control step.
    pub fn physics_steps_per_control(&self) -> usize {
        (self.rates.physics_hz / self.rates.control_hz).round() as usize
    }
}
