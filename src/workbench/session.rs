//! The simulation thread: one scene's run, a step at a time, between the commands it receives.

use super::{Command, Options, RunState, Shared, Speed, Status, WorkbenchError, sibling_scenes};
use crate::closed_loop::{Change, Gain, StepRecord};
use crate::run::{self, Branch, GainCondition, History, Run, RunError, Tap};
use crate::scene::{self, FeatureSource};
use crate::telemetry::Telemetry;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::servo::ServoLaw;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// How long a paused thread waits for a command before it looks again.
const IDLE: Duration = Duration::from_millis(20);

/// How often a running thread publishes its status.
const PUBLISH: Duration = Duration::from_millis(10);

/// Simulated seconds between two snapshots of the run, for a rewind (a rewind replays at most
/// this much: under 20 ms on Experiment 1, `cargo bench --bench snapshots`).
const SNAPSHOT_EVERY: f64 = 1.0;

/// Snapshots kept, beside those after a change: beyond them the spacing doubles (see
/// [`History`]), so that a long run's snapshots stay bounded (`docs/performance.md`).
const SNAPSHOTS: usize = 128;

/// The run in progress.
struct Active {
    run: Run,
    telemetry: Telemetry,
    last: Option<StepRecord>,
    /// The snapshots a rewind goes back to.
    history: History,
    /// Branches begun in this run.
    branches: u32,
    /// The branch running (none: the original future).
    branch: Option<Branch>,
    /// Paused at a rewind to this time: the next action starts a branch from it.
    rewound: Option<f64>,
}

/// Every message of an error and of its sources, for the panel.
fn chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        text.push_str(&format!(": {cause}"));
        source = cause.source();
    }
    text
}

/// Where simulated time was against the wall clock when the pacing last changed.
struct Pace {
    wall: Instant,
    sim: f64,
}

/// The thread's state.
pub(super) struct Session {
    scene_file: PathBuf,
    options: Options,
    active: Active,
    state: RunState,
    speed: Speed,
    pace: Pace,
    /// Run until this simulated time, then pause.
    until: Option<f64>,
    next_controller: Controller,
    next_features: Option<FeatureSource>,
    /// The servo law the next Reset uses (none: the scene's).
    next_law: Option<ServoLaw>,
    generation: u64,
    error: Option<String>,
    /// The picker's scene files, read at each (re)start.
    scenes: Vec<PathBuf>,
    /// The gain conditions, evaluated at each (re)start and gain change.
    conditions: Vec<(GainCondition, bool)>,
    status: Arc<Mutex<Status>>,
}

/// Load a scene and start a run of it with its own recording.
fn start_run(
    scene_file: &Path,
    controller: Controller,
    features: Option<FeatureSource>,
    law: Option<ServoLaw>,
    options: &Options,
    generation: u64,
) -> Result<Active, WorkbenchError> {
    let mut scene = scene::load(scene_file)?;
    if let Some(features) = features {
        scene.features = features;
    }
    if let Some(law) = law {
        scene.servo.law = law;
    }
    let name = if generation == 0 {
        scene.name.clone()
    } else {
        format!("{} (reset {generation})", scene.name)
    };
    let mut run = Run::interactive(scene, controller)?;
    let sinks = options
        .sinks
        .iter()
        .map(|s| Box::new(Shared(Arc::clone(s))) as Box<dyn rerun::sink::LogSink>)
        .collect();
    let mut telemetry = Telemetry::with_sinks(&name, sinks)?;
    run.start(&mut [&mut telemetry])?;
    let every = (SNAPSHOT_EVERY * run.simulation().scene().rates.control_hz).round() as u64;
    Ok(Active {
        history: History::new(&run, every, SNAPSHOTS),
        run,
        telemetry,
        last: None,
        branches: 0,
        branch: None,
        rewound: None,
    })
}

impl Active {
    /// Apply a person's change to the run, the taps told; the change's own error, if any.
    /// At a rewind, the change starts a branch.
    fn apply(&mut self, change: Change) -> Result<Result<(), String>, RunError> {
        if let Err(e) = self.run.simulation().check(change) {
            return Ok(Err(chain(&e)));
        }
        self.branch_if_rewound(Some(change))?;
        let taps: &mut [&mut dyn Tap] = &mut [&mut self.telemetry];
        let applied = self.run.apply(change, taps)?.map_err(|e| chain(&e));
        if applied.is_ok() {
            self.history.changed(&self.run);
        }
        Ok(applied)
    }

    /// Begin a branch when paused at a rewind, with the `change` that starts it (none: time
    /// runs on without one): from now on the telemetry logs the branch's future.
    fn branch_if_rewound(&mut self, change: Option<Change>) -> Result<(), RunError> {
        let Some(t) = self.rewound.take() else {
            return Ok(());
        };
        self.branches += 1;
        let branch = Branch {
            index: self.branches,
            t,
            step: self.run.simulation().steps(),
            changes: change.into_iter().collect(),
        };
        self.telemetry.branch(&branch)?;
        self.branch = Some(branch);
        Ok(())
    }
}

impl Session {
    /// Load the scene and prepare its run (paused unless `options.run`).
    pub(super) fn new(scene_file: &Path, options: Options) -> Result<Self, WorkbenchError> {
        let active = start_run(scene_file, Controller::Switched, None, None, &options, 0)?;
        let state = if options.run {
            RunState::Running
        } else {
            RunState::Paused
        };
        let session = Self {
            scenes: sibling_scenes(scene_file),
            conditions: run::gain_conditions(active.run.simulation().controller()),
            scene_file: scene_file.to_path_buf(),
            speed: options.speed,
            options,
            active,
            state,
            pace: Pace {
                wall: Instant::now(),
                sim: 0.0,
            },
            until: None,
            next_controller: Controller::Switched,
            next_features: None,
            next_law: None,
            generation: 0,
            error: None,
            status: Arc::new(Mutex::new(Status::default())),
        };
        session.publish();
        Ok(session)
    }

    /// The status the thread keeps up to date.
    pub(super) fn status_handle(&self) -> Arc<Mutex<Status>> {
        Arc::clone(&self.status)
    }

    /// Serve commands until Quit (or the channel closes), stepping while time runs; the run's
    /// summary and recording are finished either way.
    pub(super) fn serve(mut self, commands: &Receiver<Command>) {
        let mut published = Instant::now();
        loop {
            let command = if self.state == RunState::Running {
                commands.try_recv().ok()
            } else {
                match commands.recv_timeout(IDLE) {
                    Ok(command) => Some(command),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => Some(Command::Quit),
                }
            };
            let commanded = command.is_some();
            if let Some(command) = command {
                if command == Command::Quit {
                    break;
                }
                self.apply(command);
                self.send_now();
            }
            if self.state == RunState::Running {
                self.advance();
                if self.state != RunState::Running {
                    self.send_now();
                }
            }
            // While time runs, the status goes out at most every PUBLISH (a step can be far
            // shorter); after a command, or when time stops, at once.
            if commanded || self.state != RunState::Running || published.elapsed() >= PUBLISH {
                self.publish();
                published = Instant::now();
            }
        }
        self.publish();
        let status = Arc::clone(&self.status);
        if let Err(e) = finish(self.active) {
            status.lock().unwrap_or_else(PoisonError::into_inner).state =
                RunState::Failed(chain(&e));
        }
    }

    /// Carry out one command, logging it to the recording.
    fn apply(&mut self, command: Command) {
        self.error = None;
        let t = self.time();
        let logged = match &command {
            Command::Run => self.resume(),
            Command::Pause => self.pause(),
            Command::Step => self.pause().and_then(|()| {
                self.step_frame();
                self.log_ui(t, "step one camera frame", None)
            }),
            Command::RunUntil(until) => {
                self.until = Some(*until);
                self.resume()
            }
            Command::Reset => self.restart(self.scene_file.clone()),
            Command::Speed(speed) => {
                self.speed = *speed;
                self.rebase();
                self.log_ui(t, &format!("speed: {}", speed.label()), None)
            }
            Command::Controller(c) => {
                self.next_controller = *c;
                self.log_ui(t, &format!("controller at the next Reset: {c:?}"), None)
            }
            Command::Features(f) => {
                self.next_features = Some(*f);
                self.log_ui(t, &format!("features at the next Reset: {f:?}"), None)
            }
            Command::ServoLaw(law) => {
                self.next_law = Some(*law);
                self.log_ui(t, &format!("servo law at the next Reset: {law}"), None)
            }
            Command::Change(Change::Gain(gain, value)) => self.set_gain(*gain, *value),
            Command::Change(Change::Cover(covered)) => self.cover(*covered),
            Command::Change(Change::NudgeMarker { dx, dy, yaw }) => self.nudge(*dx, *dy, *yaw),
            Command::Rewind(t) => self.rewind(*t),
            Command::Scene(path) => self.restart(path.clone()),
            Command::Quit => Ok(()),
        };
        if let Err(e) = logged {
            self.fail(chain(&e));
        }
    }

    /// Simulated time of the run.
    fn time(&self) -> f64 {
        self.active.run.simulation().time()
    }

    fn nudge(&mut self, dx: f64, dy: f64, yaw: f64) -> Result<(), RunError> {
        let t = self.time();
        let nudge = Change::NudgeMarker { dx, dy, yaw };
        if let Err(message) = self.active.apply(nudge)? {
            self.error = Some(message);
            return Ok(());
        }
        let p = self.active.run.simulation().marker_position();
        let text = format!("{nudge} to ({:.3}, {:.3}, {:.3})", p.x, p.y, p.z);
        self.log_ui(t, &text, None)
    }

    /// Pause and go back to `t`; a time the snapshots do not reach is refused in `error`.
    fn rewind(&mut self, t: f64) -> Result<(), RunError> {
        if let RunState::Failed(why) = &self.state {
            self.error = Some(format!(
                "cannot rewind a failed run ({why}); Reset starts again"
            ));
            return Ok(());
        }
        self.pause()?;
        let from = self.time();
        let a = &mut self.active;
        let rewound = match a.history.rewind(&mut a.run, t) {
            Ok(rewound) => rewound,
            Err(e) => {
                self.error = Some(chain(&e));
                return Ok(());
            }
        };
        a.last = rewound.last;
        a.rewound = Some(rewound.t);
        self.state = RunState::Paused;
        self.until = None;
        self.conditions = run::gain_conditions(a.run.simulation().controller());
        let text = format!(
            "rewound to t = {:.3} s from {from:.3} s (replayed {} steps from the snapshot at {:.3} s); the next action starts branch {}",
            rewound.t,
            rewound.replayed,
            rewound.from,
            a.branches + 1
        );
        self.log_ui(rewound.t, &text, None)
    }

    fn resume(&mut self) -> Result<(), RunError> {
        if self.state == RunState::Paused {
            self.state = RunState::Running;
            self.rebase();
            return self.log_ui(self.time(), "run", None);
        }
        Ok(())
    }

    fn pause(&mut self) -> Result<(), RunError> {
        if self.state == RunState::Running {
            self.state = RunState::Paused;
            self.until = None;
            return self.log_ui(self.time(), "pause", None);
        }
        Ok(())
    }

    fn set_gain(&mut self, gain: Gain, value: f64) -> Result<(), RunError> {
        let t = self.time();
        let change = Change::Gain(gain, value);
        if let Err(message) = self.active.apply(change)? {
            self.error = Some(message);
            return Ok(());
        }
        self.conditions = run::gain_conditions(self.active.run.simulation().controller());
        let failing: Vec<String> = self
            .conditions
            .iter()
            .filter(|(_, holds)| !holds)
            .map(|(condition, _)| condition.to_string())
            .collect();
        let verdict = if failing.is_empty() {
            "the gain conditions hold".to_owned()
        } else {
            format!("failing: {}", failing.join("; "))
        };
        self.log_ui(
            t,
            &format!("{change} ({verdict})"),
            Some((gain.key(), value)),
        )
    }

    fn cover(&mut self, covered: bool) -> Result<(), RunError> {
        if covered == self.active.run.simulation().covered() {
            return Ok(());
        }
        let change = Change::Cover(covered);
        if let Err(message) = self.active.apply(change)? {
            self.error = Some(message);
            return Ok(());
        }
        self.log_ui(
            self.time(),
            &change.to_string(),
            Some(("covered", f64::from(u8::from(covered)))),
        )
    }

    /// Start `scene_file` again from its file; when it does not load, the running scene goes
    /// on and the error is shown.
    fn restart(&mut self, scene_file: PathBuf) -> Result<(), RunError> {
        let generation = self.generation + 1;
        let started = start_run(
            &scene_file,
            self.next_controller,
            self.next_features,
            self.next_law,
            &self.options,
            generation,
        );
        match started {
            Ok(active) => {
                let t = self.time();
                self.log_ui(t, &format!("reset: {}", scene_file.display()), None)?;
                let previous = std::mem::replace(&mut self.active, active);
                self.conditions = run::gain_conditions(self.active.run.simulation().controller());
                self.scenes = sibling_scenes(&scene_file);
                self.scene_file = scene_file;
                self.generation = generation;
                self.state = RunState::Paused;
                self.until = None;
                finish(previous)
            }
            Err(e) => {
                self.error = Some(chain(&e));
                Ok(())
            }
        }
    }

    /// Advance one control step, paced; pause at `until`.
    fn advance(&mut self) {
        if let Err(e) = self.step_once() {
            self.fail(chain(&e));
            return;
        }
        if self.ended() {
            return;
        }
        let t = self.time();
        if self.until.is_some_and(|until| t + 1e-9 >= until) {
            self.state = RunState::Paused;
            self.until = None;
            return;
        }
        if let Some(factor) = self.speed.factor() {
            let due = self.pace.wall + Duration::from_secs_f64((t - self.pace.sim) / factor);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
    }

    /// Run control steps until one takes a camera frame.
    fn step_frame(&mut self) {
        let frames = self.active.run.simulation().camera_frames();
        while self.active.run.simulation().camera_frames() == frames && !self.ended() {
            if let Err(e) = self.step_once() {
                self.fail(chain(&e));
                return;
            }
        }
    }

    fn ended(&self) -> bool {
        matches!(self.state, RunState::Ended(_) | RunState::Failed(_))
    }

    fn step_once(&mut self) -> Result<(), RunError> {
        if self.ended() {
            return Ok(());
        }
        let a = &mut self.active;
        a.branch_if_rewound(None)?;
        let record = a.run.step(&mut [&mut a.telemetry])?;
        a.history.stepped(&a.run);
        a.last = Some(record);
        if let Some(stop) = a.run.stopped() {
            self.state = RunState::Ended(stop);
        }
        Ok(())
    }

    fn rebase(&mut self) {
        self.pace = Pace {
            wall: Instant::now(),
            sim: self.time(),
        };
    }

    fn fail(&mut self, message: String) {
        self.state = RunState::Failed(message);
    }

    /// Push what the recording has buffered to the viewer now (after a command, and when time
    /// stops), so that it shows the state the panel does. A failure already shown stays.
    fn send_now(&mut self) {
        if let Err(e) = self.active.telemetry.send_now()
            && !matches!(self.state, RunState::Failed(_))
        {
            self.fail(chain(&e));
        }
    }

    fn log_ui(&self, t: f64, text: &str, value: Option<(&str, f64)>) -> Result<(), RunError> {
        Ok(self.active.telemetry.log_ui(t, text, value)?)
    }

    fn publish(&self) {
        let a = &self.active;
        let sim = a.run.simulation();
        let scene = sim.scene();
        let mut status = Status {
            scene_file: self.scene_file.clone(),
            scene_name: scene.name.clone(),
            scenes: self.scenes.clone(),
            generation: self.generation,
            state: self.state.clone(),
            speed: self.speed,
            controller: sim.controller_kind(),
            features: Some(scene.features),
            law: Some(scene.servo.law),
            next_controller: self.next_controller,
            next_features: self.next_features,
            next_law: self.next_law,
            t: sim.time(),
            frames: sim.camera_frames(),
            last_switch: a.run.last_switch(),
            gains: Gain::all().map(|g| (g, sim.gain(g))).collect(),
            conditions: self.conditions.clone(),
            theory: a.run.theory_conditions(),
            covered: sim.covered(),
            marker: {
                let p = sim.marker_position();
                [p.x, p.y, p.z]
            },
            branch: a.branch.clone(),
            rewound: a.rewound,
            earliest: a.history.earliest(),
            error: self.error.clone(),
            ..Status::default()
        };
        if let Some(r) = &a.last {
            let c = &r.control;
            status.steps = r.step + 1;
            status.mode = Some(c.mode);
            status.n_sigma = c.counters.n_sigma;
            status.t_e = c.counters.t_e;
            status.t_c_left = c.compensation_left;
            status.e_p = c.e_p.norm();
            status.v_sigma = c.v_d.or(c.v_v);
            status.corners_visible = r.measurement.visible_count();
            status.usable = c.usable;
        }
        *self.status.lock().unwrap_or_else(PoisonError::into_inner) = status;
    }
}

/// A run's summary logged and its recording flushed.
fn finish(active: Active) -> Result<(), RunError> {
    let Active {
        run, mut telemetry, ..
    } = active;
    run.finish(&mut [&mut telemetry], Ok(())).map(|_| ())
}
