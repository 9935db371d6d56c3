//! The interactive workbench: a scene's closed loop on its own thread, driven by [`Command`]s
//! sent over a channel and reporting a [`Status`]; the egui [`panel`] sends the commands, and
//! the binary's window (feature `gui`) embeds the Rerun viewer beside it. The boundary is the
//! channel, so everything the panel can do is also tested without a window.

mod session;

pub mod interrupt;
pub mod panel;

use crate::closed_loop::{Change, Gain};
use crate::run::GainCondition;
use crate::scene::FeatureSource;
use crate::summary::{Stop, Switch};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::servo::ServoLaw;
use dmp_ibvs_control::supervisor::Mode;
use rerun::sink::LogSink;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How fast simulated time runs against the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Speed {
    /// A quarter of real time.
    Slow,
    /// Real time.
    #[default]
    RealTime,
    /// As fast as it goes.
    Fastest,
}

impl Speed {
    /// Simulated seconds per wall second (`None`: unpaced).
    pub fn factor(self) -> Option<f64> {
        match self {
            Speed::Slow => Some(0.25),
            Speed::RealTime => Some(1.0),
            Speed::Fastest => None,
        }
    }

    /// The panel's label.
    pub fn label(self) -> &'static str {
        match self {
            Speed::Slow => "¼× real time",
            Speed::RealTime => "real time",
            Speed::Fastest => "fastest",
        }
    }
}

/// What the panel (or a test) asks the simulation thread to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Let simulated time run.
    Run,
    /// Stop simulated time.
    Pause,
    /// Pause, then advance exactly one camera frame.
    Step,
    /// Start the scene again (re-read from its file), with the chosen controller and features.
    Reset,
    /// Run until simulated time reaches this many seconds, then pause.
    RunUntil(f64),
    /// Pace simulated time.
    Speed(Speed),
    /// The controller for the next Reset.
    Controller(Controller),
    /// The feature source for the next Reset.
    Features(FeatureSource),
    /// The servo law for the next Reset (`servo.law`).
    ServoLaw(ServoLaw),
    /// Change the running simulation now: a gain, the hand-held sheet, a nudge of the marker.
    Change(Change),
    /// Pause, and take the run back to this simulated time, seconds (the viewer's time cursor,
    /// or a time typed in): restored from the run's snapshots and replayed to that frame. The
    /// next action (a change, or Run or Step) starts a branch from there; its telemetry goes
    /// to `<path>/branches/<n>` beside the original's (see `docs/telemetry.md`). A time the
    /// run has not reached, or before its start, is refused in the status' `error`.
    Rewind(f64),
    /// Load another scene file and start it; on an error the running scene goes on.
    Scene(PathBuf),
    /// Finish the run (its summary and recording) and end the thread.
    Quit,
}

/// Whether simulated time runs.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum RunState {
    /// Waiting for Run or Step.
    #[default]
    Paused,
    /// Simulated time runs.
    Running,
    /// The run cannot go on (IBVS alone without features, or diverged); Reset starts again.
    Ended(Stop),
    /// The loop failed (telemetry, vision) or the simulation thread panicked; the recording
    /// holds what happened up to then.
    Failed(String),
}

/// What the simulation thread reports after every step and command.
#[derive(Debug, Clone, Default)]
pub struct Status {
    /// The scene file running.
    pub scene_file: PathBuf,
    /// Its name.
    pub scene_name: String,
    /// The scene files beside it (the panel's picker).
    pub scenes: Vec<PathBuf>,
    /// Counts Resets and scene loads (the panel reloads its sliders when it changes).
    pub generation: u64,
    /// Whether time runs.
    pub state: RunState,
    /// The pacing.
    pub speed: Speed,
    /// The controller running.
    pub controller: Controller,
    /// The feature source running.
    pub features: Option<FeatureSource>,
    /// The controller the next Reset uses.
    pub next_controller: Controller,
    /// The feature source the next Reset uses.
    pub next_features: Option<FeatureSource>,
    /// The servo law running.
    pub law: Option<ServoLaw>,
    /// The servo law the next Reset uses (none: the scene's).
    pub next_law: Option<ServoLaw>,
    /// Simulated time, seconds.
    pub t: f64,
    /// Control steps run.
    pub steps: u64,
    /// Camera frames taken.
    pub frames: u64,
    /// σ, the active subsystem (none before the first step).
    pub mode: Option<Mode>,
    /// N_σ, switches counted since the supervisor's last reset.
    pub n_sigma: u32,
    /// t_e, seconds.
    pub t_e: f64,
    /// t_c still to run, seconds.
    pub t_c_left: f64,
    /// ‖e_p‖.
    pub e_p: f64,
    /// V_σ: V_d under the DMP, V_v under IBVS.
    pub v_sigma: Option<f64>,
    /// Corners visible in the latest frame.
    pub corners_visible: usize,
    /// Whether the features are usable (all four corners, e_i within [ι̲, ῑ]).
    pub usable: bool,
    /// The last switch, with its time and reason.
    pub last_switch: Option<Switch>,
    /// Every gain and its value.
    pub gains: Vec<(Gain, f64)>,
    /// The gain conditions (eq:DMP_gain_cond), (eq:IBVS_gain_cond), each with whether it holds.
    pub conditions: Vec<(GainCondition, bool)>,
    /// The theorems' conditions as the run so far says (see [`crate::theory`]).
    pub theory: Vec<crate::theory::Condition>,
    /// Whether the sheet covers the marker.
    pub covered: bool,
    /// Where the marker is, world, metres.
    pub marker: [f64; 3],
    /// The branch running (none: the run's original future).
    pub branch: Option<crate::run::Branch>,
    /// Paused at this rewound time, seconds: the next action starts a branch from it.
    pub rewound: Option<f64>,
    /// The earliest time a rewind reaches, seconds.
    pub earliest: f64,
    /// The last command that could not be carried out, and why (e.g. a scene file's error).
    pub error: Option<String>,
}

/// The workbench could not start.
#[derive(Debug, thiserror::Error)]
pub enum WorkbenchError {
    /// The scene did not load.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The scene could not be simulated.
    #[error(transparent)]
    Setup(#[from] crate::closed_loop::SetupError),
    /// Its recording could not be opened.
    #[error(transparent)]
    Telemetry(#[from] crate::telemetry::TelemetryError),
    /// Its run could not start.
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    /// The thread could not be started.
    #[error("cannot start the simulation thread")]
    Thread(#[from] std::io::Error),
    /// The thread has ended.
    #[error("the simulation thread has ended")]
    Ended,
    /// The thread panicked.
    #[error("the simulation thread panicked")]
    Panicked,
}

/// How a workbench starts.
#[derive(Clone, Default)]
pub struct Options {
    /// Where every recording goes (the embedded viewer, a file); each Reset starts a new
    /// recording on the same sinks.
    pub sinks: Vec<Arc<dyn LogSink>>,
    /// Start with simulated time running.
    pub run: bool,
    /// Initial pacing.
    pub speed: Speed,
}

/// A sink shared by the recordings of successive Resets.
struct Shared(Arc<dyn LogSink>);

impl LogSink for Shared {
    fn send(&self, msg: rerun::log::LogMsg) {
        self.0.send(msg);
    }

    fn send_all(&self, messages: Vec<rerun::log::LogMsg>) {
        self.0.send_all(messages);
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), rerun::sink::SinkFlushError> {
        self.0.flush_blocking(timeout)
    }

    fn default_batcher_config(&self) -> rerun::log::ChunkBatcherConfig {
        self.0.default_batcher_config()
    }
}

/// The running workbench: the simulation thread, its command channel and its status.
pub struct Workbench {
    handle: Handle,
    thread: Option<JoinHandle<()>>,
}

/// What a user interface needs of a workbench: its command channel and its status.
#[derive(Clone)]
pub struct Handle {
    commands: Sender<Command>,
    status: Arc<Mutex<Status>>,
    /// Raised when the simulation thread is done (its run finished, or it panicked).
    finished: Arc<AtomicBool>,
}

impl Handle {
    /// Send a command; fails once the thread has ended (its last status says why).
    pub fn send(&self, command: Command) -> Result<(), WorkbenchError> {
        self.commands
            .send(command)
            .map_err(|_| WorkbenchError::Ended)
    }

    /// The latest status.
    pub fn status(&self) -> Status {
        self.status
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Whether the simulation thread is done: the run's summary and recording finished (or
    /// it panicked).
    pub fn finished(&self) -> bool {
        self.finished.load(Ordering::Acquire)
    }
}

impl Workbench {
    /// Load `scene` and start its loop on a thread (paused unless `options.run`).
    pub fn start(scene: &Path, options: Options) -> Result<Self, WorkbenchError> {
        let session = session::Session::new(scene, options)?;
        let status = session.status_handle();
        let (commands, receiver) = mpsc::channel();
        let published = Arc::clone(&status);
        let finished = Arc::new(AtomicBool::new(false));
        let done = Arc::clone(&finished);
        let thread = std::thread::Builder::new()
            .name("simulation".to_owned())
            .spawn(move || {
                serve_guarded(move || session.serve(&receiver), &published);
                done.store(true, Ordering::Release);
            })?;
        Ok(Self {
            handle: Handle {
                commands,
                status,
                finished,
            },
            thread: Some(thread),
        })
    }

    /// The command channel and status, for a user interface.
    pub fn handle(&self) -> Handle {
        self.handle.clone()
    }

    /// Send a command; fails once the thread has ended (its last status says why).
    pub fn send(&self, command: Command) -> Result<(), WorkbenchError> {
        self.handle.send(command)
    }

    /// The latest status.
    pub fn status(&self) -> Status {
        self.handle.status()
    }

    /// Wait until `done` holds for the status, or `timeout` passes; the last status either way.
    pub fn wait_for(&self, timeout: Duration, done: impl Fn(&Status) -> bool) -> (bool, Status) {
        let deadline = Instant::now() + timeout;
        loop {
            let status = self.status();
            if done(&status) {
                return (true, status);
            }
            if Instant::now() >= deadline {
                return (false, status);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Finish the run (summary, recording flushed) and join the thread.
    pub fn shutdown(mut self) -> Result<Status, WorkbenchError> {
        // The thread may have ended by itself; then Quit has nobody to reach and join returns.
        let _ended = self.send(Command::Quit);
        let joined = self.thread.take().map(JoinHandle::join);
        match joined {
            Some(Err(_)) => Err(WorkbenchError::Panicked),
            _ => Ok(self.status()),
        }
    }
}

impl Drop for Workbench {
    fn drop(&mut self) {
        if let Some(thread) = self.thread.take() {
            // As in `shutdown`; a panic on the thread is in its status (`serve_guarded`).
            let _ended = self.send(Command::Quit);
            let _joined = thread.join();
        }
    }
}

/// The start of the message a panic on the simulation thread leaves in the status.
const PANICKED: &str = "the simulation thread panicked";

/// Run `serve` (the simulation thread's work); when it panics, publish
/// `RunState::Failed("the simulation thread panicked: <message>")` in `status`, so that the
/// panel shows the failure and the window ends non-zero instead of reporting a run that goes on.
fn serve_guarded(serve: impl FnOnce(), status: &Mutex<Status>) {
    let Err(panic) = std::panic::catch_unwind(AssertUnwindSafe(serve)) else {
        return;
    };
    let message = panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".to_owned());
    status.lock().unwrap_or_else(PoisonError::into_inner).state =
        RunState::Failed(format!("{PANICKED}: {message}"));
}

/// The scene files in the folder of `scene` (itself included), sorted.
pub fn sibling_scenes(scene: &Path) -> Vec<PathBuf> {
    let folder = scene
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(folder)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect()
        })
        .unwrap_or_default();
    if !scenes.iter().any(|p| p == scene) {
        scenes.push(scene.to_path_buf());
    }
    scenes.sort();
    scenes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn running() -> Mutex<Status> {
        Mutex::new(Status {
            state: RunState::Running,
            ..Status::default()
        })
    }

    fn state(status: &Mutex<Status>) -> RunState {
        status
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .state
            .clone()
    }

    #[test]
    fn a_panic_while_serving_is_published_as_a_failure_with_its_message() {
        let status = running();
        let step = 7;
        serve_guarded(|| panic!("the physics blew up at step {step}"), &status);
        assert_eq!(
            state(&status),
            RunState::Failed(
                "the simulation thread panicked: the physics blew up at step 7".to_owned()
            )
        );
        let status = running();
        serve_guarded(|| panic!("a literal message"), &status);
        assert_eq!(
            state(&status),
            RunState::Failed("the simulation thread panicked: a literal message".to_owned())
        );
    }

    #[test]
    fn serving_to_the_end_leaves_the_status_alone() {
        let status = running();
        serve_guarded(|| (), &status);
        assert_eq!(state(&status), RunState::Running);
    }
}
