//! Rerun telemetry: taps every block of the loop and never steers it.
//!
//! Entity paths are the interface people script against; the README's "Telemetry" table is
//! their documentation and must stay in step with this file.

mod background;
mod blueprint;
mod camera_path;
mod coalesce;
mod columns;
mod grpc;
mod robot;
mod sinks;
mod static_scene;

pub use coalesce::CoalescingSink;
pub use sinks::{
    Sinks, TelemetryError, WebServe, WebViewer, coalesced_file_sink, file_sink, has_display,
};

use crate::closed_loop::{Simulation, StepRecord};
use crate::features::CornerStatus;
use crate::run::{Branch, Event, Message, Step, Tap, Topic};
use crate::summary::Summary;
use crate::world::Fixture;
use dmp_ibvs_control::supervisor::Mode;
use nalgebra::{Isometry3, Point2};
use rerun::RecordingStream;
use std::borrow::Cow;
use std::time::{Duration, Instant};

/// Timeline of simulated time.
pub const SIM_TIME: &str = "sim_time";
/// Timeline of control steps.
pub const STEP: &str = "step";

/// How soon what a step logs reaches the sinks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Delivery {
    /// Nobody watches while it runs (a file only): per-step columns go out every 240 steps
    /// (`columns::FLUSH_ROWS`), for throughput.
    #[default]
    Batched,
    /// A viewer watches (the window, `--spawn`, `--connect`, `--serve-web`): the columns go out
    /// every [`LIVE_PERIOD`] of wall time, and the SDK's batcher ticks at the same period
    /// ([`live_batcher`]); [`Telemetry::send_now`] sends everything at once.
    Live,
}

/// The longest wall time buffered rows wait for a live viewer: the bound of the live issue
/// (15), and how often a live run sends, not more often. Every send costs a chunk per entity
/// in each sink (encoding, compression, a gRPC message): watched by a real receiver, Experiment 1
/// with a send per camera frame once 16.7 ms (a 60 Hz viewer's frame) had passed, and the
/// batcher's 8 ms tick, took 1.5-2.2× its file-only time; at this period, 1.00-1.21× with a
/// receiver that has shown a run (`docs/performance.md`, sessions 19 and 20).
pub const LIVE_PERIOD: Duration = Duration::from_millis(50);

/// The SDK's batching for a live run: what is logged row by row (camera features, images,
/// events) goes out every [`LIVE_PERIOD`], with the columns, instead of every 8 ms
/// (`ChunkBatcherConfig::LOW_LATENCY`), which cost a chunk per feature entity per tick.
pub fn live_batcher() -> rerun::log::ChunkBatcherConfig {
    rerun::log::ChunkBatcherConfig {
        flush_tick: LIVE_PERIOD,
        ..rerun::log::ChunkBatcherConfig::LOW_LATENCY
    }
}

/// A recording stream (or none) plus what it needs to remember between steps.
pub struct Telemetry {
    rec: RecordingStream,
    delivery: Delivery,
    /// When the columns last went out.
    sent: Instant,
    /// The web viewer served beside the stream (`--serve-web`), kept alive with it.
    web: Option<WebViewer>,
    /// Simulated time and index of the last logged step.
    last_step: Option<(f64, i64)>,
    /// What the scene holds that steps refer to, from [`Tap::start`].
    scene: SceneLayout,
    present: Vec<bool>,
    columns: columns::Columns,
    /// The branch whose future the steps are now (none: the original's).
    branch: Option<u32>,
    /// The mode lane's state is due at the next step (a branch's first).
    mode_due: bool,
    /// The camera's path of the future running.
    path: camera_path::CameraPath,
}

/// Where branch `n` logs what the original logs at `path`.
pub fn branch_path(path: &str, n: u32) -> String {
    format!("{path}/branches/{n}")
}

/// The colour of the original's camera path, and of each branch's in turn (a branch's
/// series are drawn in it too).
const PATH_COLOURS: [[u8; 3]; 4] = [
    [90, 200, 255],
    [255, 255, 255],
    [255, 200, 80],
    [150, 255, 120],
];

/// The colour of future `n` (0: the original).
fn future_colour(n: u32) -> [u8; 3] {
    PATH_COLOURS[n as usize % PATH_COLOURS.len()]
}

/// What telemetry keeps of the static scene to log the steps: the names behind the indices of
/// a step's record.
#[derive(Default)]
struct SceneLayout {
    /// `world/robot/<link>` of each arm link but the fixed root, in the arm's order.
    link_paths: Vec<String>,
    /// The world's fixtures, in its order.
    fixtures: Vec<Fixture>,
    /// The joints that carry the camera (a branch's series are named after them).
    joints: Vec<crate::world::arm::Joint>,
    /// Whether the marker moves (its pose is then logged every step).
    marker_moves: bool,
}

impl SceneLayout {
    fn of(sim: &Simulation) -> Self {
        Self {
            link_paths: sim
                .world()
                .arm
                .links
                .iter()
                .skip(1)
                .map(|link| format!("world/robot/{}", link.name))
                .collect(),
            fixtures: sim.world().fixtures.clone(),
            joints: sim.joints().to_vec(),
            marker_moves: sim.marker().moves(),
        }
    }
}

/// A gray frame for the JPEG encoder, handed on a row at a time (the encoder's own gray
/// image pushes it pixel by pixel).
struct GrayRows<'a> {
    image: &'a [u8],
    width: u16,
    height: u16,
}

impl jpeg_encoder::ImageBuffer for GrayRows<'_> {
    fn get_jpeg_color_type(&self) -> jpeg_encoder::JpegColorType {
        jpeg_encoder::JpegColorType::Luma
    }

    fn width(&self) -> u16 {
        self.width
    }

    fn height(&self) -> u16 {
        self.height
    }

    fn fill_buffers(&self, y: u16, buffers: &mut [Vec<u8>; 4]) {
        let width = usize::from(self.width);
        let start = usize::from(y) * width;
        buffers[0].extend_from_slice(&self.image[start..start + width]);
    }
}

/// JPEG bytes of a rendered gray frame, `image` row-major of `width × height`. A frame wider or
/// taller than JPEG's 65 535 px cannot be encoded (the scene allows 8192).
fn encode_jpeg(
    image: &[u8],
    width: u32,
    height: u32,
) -> Result<Vec<u8>, jpeg_encoder::EncodingError> {
    let side = |n: u32| u16::try_from(n).unwrap_or(0);
    let (width, height) = (side(width), side(height));
    let required = usize::from(width) * usize::from(height);
    if image.len() < required || required == 0 {
        return Err(jpeg_encoder::EncodingError::BadImageData {
            length: image.len(),
            required,
        });
    }
    let mut buffer = Vec::new();
    jpeg_encoder::Encoder::new(&mut buffer, 85).encode_image(GrayRows {
        image,
        width,
        height,
    })?;
    Ok(buffer)
}

fn translation_rotation(iso: &Isometry3<f64>) -> ([f32; 3], rerun::Quaternion) {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    (
        [t.x as f32, t.y as f32, t.z as f32],
        rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

fn transform(iso: &Isometry3<f64>) -> rerun::Transform3D {
    let (translation, rotation) = translation_rotation(iso);
    rerun::Transform3D::from_translation_rotation(translation, rotation)
}

/// Buffer the poses of the marker and of the goal c* that moves with it.
fn buffer_marker(
    columns: &mut columns::Columns,
    world_from_marker: &Isometry3<f64>,
    world_from_goal: &Isometry3<f64>,
    t: f64,
    step: i64,
) {
    let (translation, rotation) = translation_rotation(world_from_marker);
    columns.transform("world/marker", t, step, translation, rotation);
    let (translation, rotation) = translation_rotation(world_from_goal);
    columns.transform("world/goal_camera", t, step, translation, rotation);
}

/// log10 of a Lyapunov value for panel (d), where V_d (hundreds) and V_v (down to 1e-7) share
/// one axis; a value of 0 is drawn at -300 rather than as -∞.
fn log10(v: f64) -> f64 {
    v.max(1e-300).log10()
}

/// Buffer the theory's values under `signals/theory/`, each bound beside its value.
fn buffer_theory(c: &mut columns::Columns, s: &crate::theory::Sample, t: f64, step: i64) {
    c.scalars("signals/theory/V_d", t, step, [s.v_d]);
    let optional = [
        ("signals/theory/V_v", s.v_v),
        ("signals/theory/V_d_bound", s.v_d_bound),
        ("signals/theory/log10_V_d_bound", s.v_d_bound.map(log10)),
        ("signals/theory/V_v_bound", s.v_v_bound),
        ("signals/theory/log10_V_v_bound", s.v_v_bound.map(log10)),
        ("signals/theory/chi", s.chi),
        ("signals/theory/chi_bar", s.chi_bar),
        ("signals/theory/lambda_v", s.lambda_v),
        ("signals/theory/mu", s.mu),
        ("signals/theory/mu_bound", s.mu.map(|_| s.mu_bound)),
        ("signals/theory/V_c", s.corrected.v_c),
        ("signals/theory/log10_V_c", s.corrected.v_c.map(log10)),
        ("signals/theory/V_c_bound", s.corrected.v_c_bound),
        (
            "signals/theory/log10_V_c_bound",
            s.corrected.v_c_bound.map(log10),
        ),
        ("signals/theory/V_c_dot", s.corrected.v_c_dot),
        ("signals/theory/V_c_dot_bound", s.corrected.v_c_dot_bound),
        ("signals/theory/lambda_c", s.corrected.lambda_c),
    ];
    for (path, value) in optional {
        if let Some(value) = value {
            c.scalars(path, t, step, [value]);
        }
    }
    if let Some(forcing) = s.forcing {
        c.scalars("signals/theory/forcing", t, step, forcing);
    }
    c.scalars("signals/theory/N_sigma", t, step, [s.n_sigma as f64]);
    c.scalars("signals/theory/N_sigma_bound", t, step, [s.n_sigma_bound]);
}

fn points2d(points: impl IntoIterator<Item = Point2<f64>>) -> Vec<[f32; 2]> {
    points
        .into_iter()
        .map(|p| [p.x as f32, p.y as f32])
        .collect()
}

impl Telemetry {
    /// Open the sinks (nothing is sent when no sink is asked for); the blueprint goes out at
    /// the run's start, laid out for what the run records. Delivery is [`Delivery::Live`] when
    /// a viewer is among the sinks.
    pub fn open(name: &str, sinks: &Sinks) -> Result<Self, TelemetryError> {
        let (rec, web) = sinks.open(name)?;
        let mut telemetry = Self::on_stream(rec, sinks.delivery());
        telemetry.web = web;
        Ok(telemetry)
    }

    /// Stream to the given sinks (the workbench's viewer and file, and its web viewer if any),
    /// delivered live; the blueprint goes out at the run's start.
    pub fn with_sinks(
        name: &str,
        sinks: Vec<Box<dyn rerun::sink::LogSink>>,
    ) -> Result<Self, TelemetryError> {
        Ok(Self::on_stream(
            sinks::open_with(name, sinks, Delivery::Live)?,
            Delivery::Live,
        ))
    }

    /// The address to open in a browser, when a web viewer is served (`--serve-web`).
    pub fn web_url(&self) -> Option<&str> {
        self.web.as_ref().map(WebViewer::url)
    }

    fn on_stream(rec: RecordingStream, delivery: Delivery) -> Self {
        Self {
            rec,
            delivery,
            sent: Instant::now(),
            web: None,
            last_step: None,
            scene: SceneLayout::default(),
            present: Vec::new(),
            columns: columns::Columns::default(),
            branch: None,
            mode_due: false,
            path: camera_path::CameraPath::new("original", future_colour(0)),
        }
    }

    /// Where a signal or an event of the future running goes: `path` for the original's,
    /// `path/branches/<n>` for a branch's, so that the views of `path/**` overlay them (the
    /// world and the camera image are the present: a branch's take the original's place).
    fn named<'a>(&self, path: &'a str) -> Cow<'a, str> {
        match self.branch {
            Some(n) => Cow::Owned(branch_path(path, n)),
            None => Cow::Borrowed(path),
        }
    }

    /// Log one control step and what the theory said of it (if it was asked): poses and signals go to column
    /// buffers sent as [`Delivery`] says, camera frames and fixture changes are logged at once.
    fn log_step(
        &mut self,
        r: &StepRecord,
        theory: Option<&crate::theory::Sample>,
    ) -> Result<(), TelemetryError> {
        let (t, step) = (r.t, r.step as i64);
        self.last_step = Some((t, step));
        let c = &mut self.columns;
        // The root link is fixed: its pose went out once, as static.
        for (pose, path) in r.link_poses.iter().zip(&self.scene.link_paths) {
            if let Some(pose) = pose {
                let (translation, rotation) = translation_rotation(pose);
                c.transform(path, t, step, translation, rotation);
            }
        }
        let (translation, rotation) = translation_rotation(&r.arm.world_from_camera);
        c.transform("world/camera", t, step, translation, rotation);
        if self.scene.marker_moves {
            buffer_marker(c, &r.world_from_marker, &r.world_from_goal, t, step);
        }
        let control = &r.control;
        c.scalars("signals/q", t, step, r.arm.q.iter().copied());
        c.scalars("signals/qdot", t, step, r.arm.qdot.iter().copied());
        c.scalars(
            "signals/qdot_command",
            t,
            step,
            r.qdot_command.iter().copied(),
        );
        c.scalars("signals/e_p", t, step, control.e_p.iter().copied());
        c.scalars(
            "signals/xi",
            t,
            step,
            control.x.fixed_rows::<6>(6).iter().copied(),
        );
        c.scalars("signals/accel", t, step, control.accel.iter().copied());
        if let Some(e_i) = control.e_i {
            c.scalars("signals/e_i", t, step, e_i.iter().copied());
        }
        if let Some(v_d) = control.v_d {
            c.scalars("signals/V_d", t, step, [v_d]);
            c.scalars("signals/log10_V_d", t, step, [log10(v_d)]);
        }
        if let Some(v_v) = control.v_v {
            c.scalars("signals/V_v", t, step, [v_v]);
            c.scalars("signals/log10_V_v", t, step, [log10(v_v)]);
        }
        c.scalars("signals/mode", t, step, [control.mode.as_signal()]);
        c.scalars(
            "signals/usable",
            t,
            step,
            [f64::from(u8::from(control.usable))],
        );
        let s = &control.counters;
        c.scalars(
            "signals/supervisor",
            t,
            step,
            [f64::from(s.n_sigma), s.t_e, s.t_c],
        );
        c.scalars(
            "signals/compensation_left",
            t,
            step,
            [control.compensation_left],
        );
        c.scalars("signals/sigma_min", t, step, [r.sigma_min]);
        c.scalars("signals/dls_damping", t, step, [r.damping]);
        c.scalars(
            "signals/phase",
            t,
            step,
            [control.phase.z_p, control.phase.z_o],
        );
        if let Some(theory) = theory {
            buffer_theory(c, theory, t, step);
        }
        let full = c.end_row();
        let live_due = self.delivery == Delivery::Live && self.sent.elapsed() >= LIVE_PERIOD;
        if full || live_due {
            c.flush(&self.rec)?;
            self.sent = Instant::now();
        }

        let rec = &self.rec;
        rec.set_duration_secs(SIM_TIME, t);
        rec.set_time_sequence(STEP, step);
        let fixtures = self.scene.fixtures.iter().zip(&r.fixtures);
        for (index, (fixture, state)) in fixtures.enumerate() {
            let present = state.present;
            if present != self.present[index] || (r.step == 0 && fixture.is_occluder()) {
                static_scene::log_fixture(
                    rec,
                    fixture,
                    state.world_from_fixture.as_ref(),
                    present,
                )?;
                if fixture.is_occluder() {
                    let state = if present { "covering" } else { "away" };
                    rec.log(
                        self.named(&format!("events/occluders/{}", fixture.name))
                            .as_ref(),
                        &rerun::StateChange::single(state),
                    )?;
                }
                self.present[index] = present;
            }
        }
        if let Some(frame) = &r.camera_frame {
            self.log_camera_frame(frame)?;
        }
        self.log_frame_verdict(r)?;
        let rec = &self.rec;
        if r.frame.is_some() {
            let (translation, _) = translation_rotation(&r.arm.world_from_camera);
            self.path.push(rec, translation)?;
            let m = &r.measurement;
            let (found, missing): (Vec<_>, Vec<_>) = (0..m.pixels.len())
                .filter(|&j| m.status[j] != CornerStatus::Behind)
                .partition(|&j| m.status[j] == CornerStatus::Visible);
            rec.log(
                "world/camera/image/features/current",
                &rerun::Points2D::new(points2d(found.iter().map(|&j| m.pixels[j])))
                    .with_labels(found.iter().map(|j| format!("{}", j + 1)))
                    .with_colors([[40, 220, 60]])
                    .with_radii([4.0]),
            )?;
            rec.log(
                "world/camera/image/features/missing",
                &rerun::Points2D::new(points2d(missing.iter().map(|&j| m.pixels[j])))
                    .with_colors([[230, 60, 40]])
                    .with_radii([3.0]),
            )?;
        }
        Ok(())
    }

    /// Log what the trust gates and the fault injector did to this step's camera frame: the
    /// rejected corners with the reason (cleared on a frame without one) and an event each.
    fn log_frame_verdict(&self, r: &StepRecord) -> Result<(), TelemetryError> {
        if r.frame.is_none() {
            return Ok(());
        }
        let rec = &self.rec;
        let path = "world/camera/image/features/rejected";
        match &r.rejection {
            Some((reason, corners)) => {
                let mut strip = points2d(corners.iter().copied());
                strip.push(strip[0]);
                rec.log(
                    path,
                    &rerun::LineStrips2D::new([strip])
                        .with_labels([reason.to_string()])
                        .with_colors([[255, 60, 60]]),
                )?;
                rec.log(
                    self.named("events/vision").as_ref(),
                    &rerun::TextLog::new(format!("t = {:.3} s: detection rejected: {reason}", r.t))
                        .with_level("WARN"),
                )?;
            }
            None => rec.log(path, &rerun::LineStrips2D::clear_fields())?,
        }
        if let Some(fault) = &r.fault {
            rec.log(
                self.named("events/faults").as_ref(),
                &rerun::TextLog::new(format!("t = {:.3} s: injected {fault:?}", r.t))
                    .with_level("DEBUG"),
            )?;
        }
        Ok(())
    }

    /// Log a rendered frame (at `vision.image_log_hz`), and what the detector saw in it: the
    /// detected corners, the projected ones, and the candidates ArUco turned down.
    fn log_camera_frame(
        &mut self,
        frame: &crate::closed_loop::CameraFrame,
    ) -> Result<(), TelemetryError> {
        let rec = &self.rec;
        if let Some(image) = &frame.image {
            let jpeg =
                encode_jpeg(image, frame.width, frame.height).map_err(TelemetryError::Jpeg)?;
            rec.log(
                "world/camera/image",
                &rerun::EncodedImage::from_file_contents(jpeg)
                    .with_media_type(rerun::MediaType::JPEG),
            )?;
        }
        let detected: Vec<[f32; 2]> = frame.detection.corners.map(points2d).unwrap_or_default();
        rec.log(
            "world/camera/image/features/detected",
            &rerun::Points2D::new(detected)
                .with_colors([[250, 200, 0]])
                .with_radii([2.5]),
        )?;
        let p = &frame.projected;
        let projected: Vec<_> = (0..p.pixels.len())
            .filter(|&j| p.status[j] != CornerStatus::Behind)
            .map(|j| p.pixels[j])
            .collect();
        rec.log(
            "world/camera/image/features/projected",
            &rerun::Points2D::new(points2d(projected))
                .with_colors([[200, 0, 200]])
                .with_radii([1.5]),
        )?;
        let rejected: Vec<Vec<[f32; 2]>> = frame
            .detection
            .rejected
            .iter()
            .map(|c| {
                let mut strip = points2d(c.iter().copied());
                if let Some(first) = strip.first().copied() {
                    strip.push(first);
                }
                strip
            })
            .collect();
        rec.log(
            "world/camera/image/features/candidates",
            &rerun::LineStrips2D::new(rejected).with_colors([[255, 160, 60]]),
        )?;
        Ok(())
    }

    /// Log where the marker and the goal c* are now, at the last logged step, and send it: a
    /// nudge between steps shows at once.
    fn log_marker_moved(
        &mut self,
        world_from_marker: &Isometry3<f64>,
        world_from_goal: &Isometry3<f64>,
    ) -> Result<(), TelemetryError> {
        if let Some((t, step)) = self.last_step {
            buffer_marker(
                &mut self.columns,
                world_from_marker,
                world_from_goal,
                t,
                step,
            );
        }
        self.send_now()
    }

    /// Log a step's events on the event log, and the mode lane at a switch and at the start.
    fn log_events(&mut self, r: &StepRecord, events: &[Event]) -> Result<(), TelemetryError> {
        for event in events {
            let (text, level) = match event {
                Event::Start => ("start".to_owned(), "DEBUG"),
                Event::Switch(switch) => (switch.to_string(), "INFO"),
                Event::Held(left) => (
                    format!(
                        "features usable but DMP held by the average dwell-time condition for {left:.3} s more"
                    ),
                    "DEBUG",
                ),
                Event::Stop(stop) => (stop.to_string(), "WARN"),
            };
            self.rec.log(
                self.named("events/switch").as_ref(),
                &rerun::TextLog::new(format!("t = {:.3} s: {text}", r.t)).with_level(level),
            )?;
        }
        let switched = events.iter().any(|e| matches!(e, Event::Switch(_)));
        if switched && let Some(v_sigma) = r.control.v_d.or(r.control.v_v) {
            self.rec.log(
                self.named("signals/log10_V_switch").as_ref(),
                &rerun::Scalars::single(log10(v_sigma)),
            )?;
        }
        if switched || r.step == 0 || std::mem::take(&mut self.mode_due) {
            let state = match r.control.mode {
                Mode::Dmp => "DMP",
                Mode::Ibvs => "IBVS",
            };
            self.rec.log(
                self.named("events/mode").as_ref(),
                &rerun::StateChange::single(state),
            )?;
        }
        Ok(())
    }

    /// Log start-up (or gain-change) messages, a WARN for each condition that does not hold.
    fn log_messages(&self, messages: &[Message]) -> Result<(), TelemetryError> {
        for m in messages {
            let path = match m.topic {
                Topic::Gains => "events/startup",
                Topic::Theory => "events/theory",
            };
            self.log_text(path, &m.text, if m.holds { "INFO" } else { "WARN" })?;
        }
        Ok(())
    }

    /// Log an action taken in the workbench's panel at simulated time `t`: a text under
    /// `events/ui` and, for a changed value, the value as a scalar under `signals/ui/<key>`.
    pub fn log_ui(
        &self,
        t: f64,
        text: &str,
        value: Option<(&str, f64)>,
    ) -> Result<(), TelemetryError> {
        self.rec.set_duration_secs(SIM_TIME, t);
        self.rec.log(
            self.named("events/ui").as_ref(),
            &rerun::TextLog::new(format!("t = {t:.3} s: {text}")).with_level("INFO"),
        )?;
        if let Some((key, value)) = value {
            self.rec.log(
                self.named(&format!("signals/ui/{key}")).as_ref(),
                &rerun::Scalars::single(value),
            )?;
        }
        Ok(())
    }

    /// Log a free-form message (start-up checks, the final summary).
    pub fn log_text(&self, path: &str, text: &str, level: &str) -> Result<(), TelemetryError> {
        self.rec.log(
            self.named(path).as_ref(),
            &rerun::TextLog::new(text).with_level(level),
        )?;
        Ok(())
    }

    /// Send everything buffered towards the sinks now, without waiting for them: what a
    /// viewer shows catches up with the last logged step (the workbench calls it after every
    /// command and whenever time stops).
    pub fn send_now(&mut self) -> Result<(), TelemetryError> {
        self.columns.flush(&self.rec)?;
        self.sent = Instant::now();
        self.rec
            .flush_async()
            .map_err(|e| TelemetryError::Flush(Box::new(e)))
    }

    /// Send the buffered columns and flush every sink; files get their footer when the stream
    /// is dropped.
    pub fn flush(&mut self) -> Result<(), TelemetryError> {
        self.columns.flush(&self.rec)?;
        self.rec
            .flush_blocking()
            .map_err(|e| TelemetryError::Flush(Box::new(e)))
    }
}

impl Tap for Telemetry {
    fn start(&mut self, sim: &Simulation, messages: &[Message]) -> Result<(), TelemetryError> {
        if self.rec.is_enabled() {
            let contents = blueprint::Contents {
                joints: !sim.joints().is_empty(),
                theory: sim.scene().checks_theory(),
            };
            // The blueprint is built on a stream of its own, whose threads are the SDK's too.
            let (blueprint, activation) = background::spawning_background_threads(|| {
                blueprint::default_blueprint_messages(contents)
            })?;
            self.rec.send_blueprint(blueprint, activation);
        }
        static_scene::log(&self.rec, sim)?;
        self.scene = SceneLayout::of(sim);
        self.present = vec![false; self.scene.fixtures.len()];
        self.log_messages(messages)
    }

    fn step(&mut self, step: &Step<'_>) -> Result<(), TelemetryError> {
        if !self.rec.is_enabled() {
            return Ok(());
        }
        self.log_step(step.record, step.theory)?;
        for text in step.theory.iter().flat_map(|s| &s.violations) {
            self.log_text("events/theory", text, "WARN")?;
        }
        self.log_events(step.record, step.events)
    }

    fn messages(&mut self, messages: &[Message]) -> Result<(), TelemetryError> {
        self.log_messages(messages)
    }

    fn marker_moved(
        &mut self,
        world_from_marker: &Isometry3<f64>,
        world_from_goal: &Isometry3<f64>,
    ) -> Result<(), TelemetryError> {
        self.log_marker_moved(world_from_marker, world_from_goal)
    }

    fn branch(&mut self, branch: &Branch) -> Result<(), TelemetryError> {
        self.columns.flush(&self.rec)?;
        self.path.send(&self.rec)?;
        let n = branch.index;
        self.branch = Some(n);
        // A nudge before the branch's first step is logged at its instant, not the old future's.
        self.last_step = Some((branch.t, branch.step as i64));
        self.columns.set_branch(n);
        self.path = camera_path::CameraPath::new(&format!("branch_{n}"), future_colour(n));
        self.mode_due = true;
        static_scene::log_series(
            &static_scene::Future {
                rec: &self.rec,
                branch: Some(n),
            },
            &self.scene.joints,
        )?;
        self.rec.set_duration_secs(SIM_TIME, branch.t);
        self.rec.log(
            "events/branches",
            &rerun::TextLog::new(branch.to_string()).with_level("INFO"),
        )?;
        self.send_now()
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), TelemetryError> {
        self.path.send(&self.rec)?;
        for b in &summary.corrected_tail_envelope {
            let step = b.step as i64;
            self.columns
                .scalars("signals/theory/V_c_tail_bound", b.t, step, [b.bound]);
            self.columns.scalars(
                "signals/theory/log10_V_c_tail_bound",
                b.t,
                step,
                [log10(b.bound)],
            );
        }
        let logged = self.log_text("events/summary", &summary.to_string(), "INFO");
        let flushed = self.flush();
        logged.and(flushed)
    }
}
