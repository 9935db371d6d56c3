//! A run of a scene: the one recipe that `dmp-ibvs run`, the report, sweeps, the workbench and
//! the tests share. A [`Run`] steps a [`Simulation`] and hands each step's record to the taps:
//! its own theory [`Monitor`] and summary, and the caller's ([`Tap`]: telemetry, a report's
//! figure trace, a sweep's camera path). Taps receive what a step produced; none of them
//! reaches into the simulation.

pub mod branch;
mod gains;
mod history;

pub use branch::{Branch, BranchError, Branched};
pub use gains::{GainCondition, gain_conditions, gain_report};
pub use history::{History, RewindError, Rewound, RunSnapshot};

use crate::closed_loop::{
    Change, ChangeError, SetupError, Simulation, StepError, StepRecord, Timings,
};
use crate::scene::Scene;
use crate::summary::{Stop, Summary, SummaryBuilder, Switch};
use crate::telemetry::TelemetryError;
use crate::theory::{Condition, ConditionKey, Monitor, Sample, Verdict};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::dmp::Weights;
use nalgebra::Isometry3;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A run that could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Telemetry failed.
    #[error(transparent)]
    Telemetry(#[from] TelemetryError),
    /// A step could not be taken: OpenCV failed, or the watchdog ended the run.
    #[error(transparent)]
    Step(#[from] StepError),
    /// A step was asked of a run that cannot go on.
    #[error("the run has ended: {0}")]
    Ended(Stop),
}

/// What happened at a step that the event log tells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The first step.
    Start,
    /// σ switched.
    Switch(Switch),
    /// The features are usable but Algorithm 1 holds the DMP by the average dwell-time
    /// condition, for this many seconds more.
    Held(f64),
    /// The run cannot go on.
    Stop(Stop),
}

/// Where a message of the run's start belongs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topic {
    /// The gain conditions (eq:DMP_gain_cond) and (eq:IBVS_gain_cond).
    Gains,
    /// The theorems' constants and premises.
    Theory,
}

/// A message of the run's start (or of a gain change): what it says and whether all is well.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// Where it belongs.
    pub topic: Topic,
    /// What it says.
    pub text: String,
    /// Whether the condition it states holds.
    pub holds: bool,
}

/// One step as the taps see it.
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// What every stage produced.
    pub record: &'a StepRecord,
    /// What the theory said of it (none when the scene turns the theory off).
    pub theory: Option<&'a Sample>,
    /// What the event log tells of it, in order.
    pub events: &'a [Event],
}

/// Something that watches a run: it receives what each step produced.
pub trait Tap {
    /// Before the first step: the static scene and the start-up messages.
    fn start(&mut self, _sim: &Simulation, _messages: &[Message]) -> Result<(), TelemetryError> {
        Ok(())
    }

    /// Every step.
    fn step(&mut self, step: &Step<'_>) -> Result<(), TelemetryError>;

    /// Messages after a change (a gain's new theory constants).
    fn messages(&mut self, _messages: &[Message]) -> Result<(), TelemetryError> {
        Ok(())
    }

    /// The marker was moved between steps (a nudge): where it and the goal c* are now.
    fn marker_moved(
        &mut self,
        _world_from_marker: &Isometry3<f64>,
        _world_from_goal: &Isometry3<f64>,
    ) -> Result<(), TelemetryError> {
        Ok(())
    }

    /// A branch begins (see [`branch`]): the steps from now on are its future, not the one
    /// handed so far, and they start again at an earlier instant.
    fn branch(&mut self, _branch: &Branch) -> Result<(), TelemetryError> {
        Ok(())
    }

    /// At the end, whatever ended the run: its summary.
    fn finish(&mut self, _summary: &Summary) -> Result<(), TelemetryError> {
        Ok(())
    }
}

impl<F: FnMut(&StepRecord)> Tap for F {
    fn step(&mut self, step: &Step<'_>) -> Result<(), TelemetryError> {
        self(step.record);
        Ok(())
    }
}

/// The wall time a run spent in its taps.
#[derive(Debug, Clone, Copy, Default)]
pub struct TapTimings {
    /// The theory's checks.
    pub theory: Duration,
    /// The caller's taps (telemetry).
    pub logging: Duration,
}

/// A finished run: its summary and where the time went.
#[derive(Debug, Clone)]
pub struct Ended {
    /// The summary.
    pub summary: Summary,
    /// The simulation's stages that time themselves: the camera stage and the physics.
    pub timings: Timings,
    /// The taps.
    pub taps: TapTimings,
    /// The rest of the steps' wall time: kinematics, projection, the controller, the DLS
    /// (what the steps [`Run::run`] took left after the stages above and the taps; zero for a
    /// run stepped one [`Run::step`] at a time).
    pub control: Duration,
}

/// A run of one scene with one controller.
pub struct Run {
    sim: Simulation,
    /// The theory tap, unless the scene turns it off (`theory.enabled = false`).
    monitor: Option<Monitor>,
    summary: SummaryBuilder,
    stop: Option<Stop>,
    timings: TapTimings,
    /// The wall time of the steps [`Run::run`] took, read once around them (a clock read a
    /// step is a few per cent of the free camera's loop).
    stepping: Duration,
    /// The events of the step the taps are handed, kept to be refilled (no allocation a step).
    events: Vec<Event>,
}

impl Run {
    /// Set up `scene` with `controller` (the switched system or a baseline); the DMP is fitted
    /// to the scene's demonstration.
    pub fn new(scene: Scene, controller: Controller) -> Result<Self, SetupError> {
        Ok(Self::of(Simulation::new(scene, controller)?))
    }

    /// Set up `scene` with `controller` and already fitted `weights`.
    pub fn with_weights(
        scene: Scene,
        controller: Controller,
        weights: Weights,
    ) -> Result<Self, SetupError> {
        Ok(Self::of(Simulation::with_weights(
            scene, controller, weights,
        )?))
    }

    /// Set up `scene` with `controller` for a person to work in (see
    /// [`Simulation::interactive`]).
    pub fn interactive(scene: Scene, controller: Controller) -> Result<Self, SetupError> {
        Ok(Self::of(Simulation::interactive(scene, controller)?))
    }

    fn of(sim: Simulation) -> Self {
        let checked = sim.scene().checks_theory();
        Self {
            monitor: checked.then(|| Monitor::new(sim.controller(), sim.control_dt())),
            sim,
            summary: SummaryBuilder::default(),
            stop: None,
            timings: TapTimings::default(),
            stepping: Duration::ZERO,
            events: Vec::with_capacity(2),
        }
    }

    /// The simulation, to look at.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// What the run says before its first step: the gain conditions and the theorems'
    /// constants, with each false premise.
    pub fn messages(&self) -> Vec<Message> {
        let mut messages = gain_report(self.sim.controller());
        messages.extend(self.theory_messages());
        messages
    }

    /// The theorems' constants, with each false premise; or why they do not apply to the
    /// scene's servo law.
    fn theory_messages(&self) -> Vec<Message> {
        let premises = self.monitor.iter().flat_map(Monitor::start_messages);
        let not_applicable = self
            .theory_not_applicable()
            .map(|why| (format!("Theorems 1–3: n/a, {why}"), true));
        premises
            .chain(not_applicable)
            .map(|(text, holds)| Message {
                topic: Topic::Theory,
                text,
                holds,
            })
            .collect()
    }

    /// Why the theorems are not checked on a run that asks for them: its servo law is not the
    /// paper's (`servo`).
    fn theory_not_applicable(&self) -> Option<String> {
        let scene = self.sim.scene();
        let why = scene.servo.theory_not_applicable()?;
        scene.theory.enabled.then_some(why)
    }

    /// Every condition of the paper as the run so far says: none with the theory off, each n/a
    /// with the reason when the servo law is not the paper's.
    pub fn theory_conditions(&self) -> Vec<Condition> {
        if let Some(why) = self.theory_not_applicable() {
            return ConditionKey::all()
                .map(|key| Condition {
                    key,
                    verdict: Verdict::NotApplicable,
                    value: None,
                    detail: why.clone(),
                })
                .collect();
        }
        self.monitor
            .as_ref()
            .map(Monitor::conditions)
            .unwrap_or_default()
    }

    /// The last switch so far.
    pub fn last_switch(&self) -> Option<Switch> {
        self.summary.last_switch()
    }

    /// Why the run stopped before its duration, once it has.
    pub fn stopped(&self) -> Option<Stop> {
        self.stop
    }

    /// Hand the taps the static scene and the start-up messages.
    pub fn start(&mut self, taps: &mut [&mut dyn Tap]) -> Result<(), RunError> {
        let messages = self.messages();
        for tap in taps.iter_mut() {
            tap.start(&self.sim, &messages)?;
        }
        Ok(())
    }

    /// Run one control step and hand it to the taps; its record. After it, [`Run::stopped`]
    /// says why the run cannot go on when it cannot (IBVS alone without usable features, or
    /// diverged); a stopped run takes no more steps ([`RunError::Ended`]).
    pub fn step(&mut self, taps: &mut [&mut dyn Tap]) -> Result<StepRecord, RunError> {
        if let Some(stop) = self.stop {
            return Err(RunError::Ended(stop));
        }
        let record = self.sim.step()?;
        let theory = self.monitor.as_mut().map(|monitor| {
            let checking = Instant::now();
            let sample = monitor.observe(&record);
            self.timings.theory += checking.elapsed();
            sample
        });
        let events = &mut self.events;
        events.clear();
        match Switch::of(&record) {
            Some(switch) => events.push(Event::Switch(switch)),
            None if record.control.hold_begins => {
                events.push(Event::Held(record.control.compensation_left))
            }
            None if record.step == 0 => events.push(Event::Start),
            None => {}
        }
        let e_p = record.control.e_p.norm();
        let limit = self.sim.scene().limits.max_pose_error;
        let stop = if record.control.halted {
            Some(Stop::Halted {
                t: record.t,
                corners: record.measurement.status,
            })
        } else if e_p > limit || !e_p.is_finite() {
            Some(Stop::Diverged { t: record.t, e_p })
        } else {
            None
        };
        events.extend(stop.map(Event::Stop));
        if !taps.is_empty() {
            let logging = Instant::now();
            let step = Step {
                record: &record,
                theory: theory.as_ref(),
                events,
            };
            for tap in taps.iter_mut() {
                tap.step(&step)?;
            }
            self.timings.logging += logging.elapsed();
        }
        self.summary.record(&record);
        if let Some(stop) = stop {
            self.summary.mark_stopped(stop);
            self.stop = Some(stop);
        }
        Ok(record)
    }

    /// Apply what a person changes (see [`Change`]); after a gain, the theory's constants anew,
    /// handed to the taps with each false premise. On an error nothing changed.
    pub fn apply(
        &mut self,
        change: Change,
        taps: &mut [&mut dyn Tap],
    ) -> Result<Result<(), ChangeError>, RunError> {
        if let Err(error) = self.sim.apply(change) {
            return Ok(Err(error));
        }
        if let Change::NudgeMarker { .. } = change {
            let sim = &self.sim;
            let world_from_marker = sim.marker().world_from_marker_at(sim.time());
            let world_from_goal = sim.world_from_goal();
            for tap in taps.iter_mut() {
                tap.marker_moved(&world_from_marker, &world_from_goal)?;
            }
        }
        if let Change::Gain(..) = change {
            if let Some(monitor) = &mut self.monitor {
                monitor.retune(self.sim.controller(), self.sim.control_dt());
            }
            let messages = self.theory_messages();
            for tap in taps.iter_mut() {
                tap.messages(&messages)?;
            }
        }
        Ok(Ok(()))
    }

    /// Run to `duration` seconds of simulated time, or until `interrupt` is raised or the run
    /// cannot go on, then finish: the summary covers what ran, and the taps get it whatever
    /// ended the run (a failed run leaves a readable recording). The first error, the run's
    /// then the taps', is returned.
    pub fn run(
        mut self,
        duration: f64,
        interrupt: &AtomicBool,
        taps: &mut [&mut dyn Tap],
    ) -> Result<Ended, RunError> {
        let outcome = self.run_steps(duration, interrupt, taps);
        self.finish(taps, outcome)
    }

    fn run_steps(
        &mut self,
        duration: f64,
        interrupt: &AtomicBool,
        taps: &mut [&mut dyn Tap],
    ) -> Result<(), RunError> {
        self.start(taps)?;
        let steps = (duration * self.sim.scene().rates.control_hz).round() as u64;
        let started = Instant::now();
        let mut stepped = Ok(());
        for _ in 0..steps {
            if interrupt.load(Ordering::Relaxed) || self.stop.is_some() {
                break;
            }
            if let Err(error) = self.step(taps) {
                stepped = Err(error);
                break;
            }
        }
        self.stepping += started.elapsed();
        stepped
    }

    /// The summary of what ran, handed to the taps whatever `outcome` was. The first error
    /// (`outcome`'s, then the taps') is returned.
    pub fn finish(
        self,
        taps: &mut [&mut dyn Tap],
        outcome: Result<(), RunError>,
    ) -> Result<Ended, RunError> {
        let conditions = self.theory_conditions();
        let scene = self.sim.scene();
        let mut summary =
            self.summary
                .finish(&scene.name, scene.limits.converged_pose_error, conditions);
        if let Some(monitor) = &self.monitor {
            summary.corrected_tail_envelope = monitor.corrected_tail_envelope();
        }
        let mut finished = Ok(());
        for tap in taps.iter_mut() {
            let logged = tap.finish(&summary);
            finished = finished.and(logged);
        }
        outcome.and(finished.map_err(RunError::from))?;
        let timings = self.sim.timings();
        let timed = timings.vision.render
            + timings.vision.detect
            + timings.physics
            + self.timings.theory
            + self.timings.logging;
        Ok(Ended {
            summary,
            timings,
            taps: self.timings,
            control: self.stepping.saturating_sub(timed),
        })
    }
}
