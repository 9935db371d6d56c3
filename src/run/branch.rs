//! A run branched at an instant (issue 30, `run --branch-at`): the run to that instant, its
//! original future to the end, then the same instant restored with a change and the branch's
//! future to the end, every step handed to the same taps (telemetry then holds both futures).

use super::{Ended, Run, RunError, Tap};
use crate::closed_loop::{Change, ChangeError, Gain, SetupError};
use crate::scene::{KeyOverride, Scene};
use crate::summary::Stop;
use dmp_ibvs_control::controller::Controller;
use std::sync::atomic::{AtomicBool, Ordering};

/// A branch of a run: which one, where it began, and what was changed there.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// 1 for the first branch (the original future is branch 0 and has no entry).
    pub index: u32,
    /// Simulated time it began at, seconds.
    pub t: f64,
    /// The index of its first step.
    pub step: u64,
    /// What was changed there, in order (none: a replay of the original's future).
    pub changes: Vec<Change>,
}

impl std::fmt::Display for Branch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "branch {} from t = {:.3} s: ", self.index, self.t)?;
        if self.changes.is_empty() {
            return f.write_str("no change");
        }
        let changes: Vec<String> = self.changes.iter().map(Change::to_string).collect();
        f.write_str(&changes.join(", "))
    }
}

/// A branch that cannot be taken.
#[derive(Debug, thiserror::Error)]
pub enum BranchError {
    /// A key a branch cannot change: the scene's structure stays what the run was built on.
    #[error(
        "--set {key}: a branch changes what can change while the loop runs (the gains: {gains}); `{key}` is not one of them: the branch goes on in the run's own scene (its robot, marker, rates, layout), so run the scene again with it instead"
    )]
    Structural {
        /// The key.
        key: String,
        /// The keys a branch takes.
        gains: String,
    },
    /// A gain's value is not a number.
    #[error("--set {key}={value}: a gain is a number")]
    NotANumber {
        /// The key.
        key: String,
        /// What was given.
        value: String,
    },
    /// The branch instant is not inside the run.
    #[error("--branch-at {t}: not a time within the run's {duration} s")]
    OutsideRun {
        /// The instant asked for, seconds.
        t: f64,
        /// The run's duration, seconds.
        duration: f64,
    },
    /// The original run stopped before the branch instant.
    #[error("--branch-at {t}: the run stopped at {stopped:.3} s, before it")]
    StoppedBefore {
        /// The instant asked for, seconds.
        t: f64,
        /// When the original stopped, seconds.
        stopped: f64,
    },
    /// The original run was interrupted; its recording holds it up to then, and no branch.
    #[error("interrupted at t = {t:.3} s, before the branch")]
    Interrupted {
        /// When, seconds.
        t: f64,
    },
    /// A change was refused.
    #[error("the branch's change {change} is refused")]
    Change {
        /// The change.
        change: Change,
        /// Why.
        #[source]
        source: ChangeError,
    },
    /// The run could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The run failed.
    #[error(transparent)]
    Run(#[from] RunError),
}

/// The changes `set` asks of a branch: each key a gain's (`ibvs.k_v = 12`,
/// `supervisor.iota_upper = [x, y]` for both ῑ components).
pub fn changes(set: &[KeyOverride]) -> Result<Vec<Change>, BranchError> {
    let mut changes = Vec::new();
    for o in set {
        let gains: Vec<Gain> = Gain::all().filter(|g| g.scene_key() == o.key).collect();
        if gains.is_empty() {
            let mut keys: Vec<&str> = Gain::all().map(Gain::scene_key).collect();
            keys.dedup();
            return Err(BranchError::Structural {
                key: o.key.clone(),
                gains: keys.join(", "),
            });
        }
        let not_a_number = || BranchError::NotANumber {
            key: o.key.clone(),
            value: o.value.to_string(),
        };
        let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
        let values: Vec<f64> = match &o.value {
            toml::Value::Array(items) if gains.len() > 1 && items.len() == gains.len() => items
                .iter()
                .map(|v| number(v).ok_or_else(not_a_number))
                .collect::<Result<_, _>>()?,
            v if gains.len() == 1 => vec![number(v).ok_or_else(not_a_number)?],
            _ => return Err(not_a_number()),
        };
        changes.extend(
            gains
                .into_iter()
                .zip(values)
                .map(|(g, v)| Change::Gain(g, v)),
        );
    }
    Ok(changes)
}

/// Both futures of a branched run.
pub struct Branched {
    /// The original run to its end.
    pub original: Ended,
    /// The branch.
    pub branch: Branch,
    /// The branch to its end.
    pub branched: Ended,
}

/// Run `scene` with `controller` to `at` seconds, on to `duration`, then again from `at` with
/// `changes`, to `duration`: every step of both goes to `taps`, told by [`Tap::branch`] where
/// the branch begins. `interrupt` ends whichever is running.
pub fn run(
    scene: Scene,
    controller: Controller,
    at: f64,
    changes: Vec<Change>,
    duration: f64,
    interrupt: &AtomicBool,
    taps: &mut [&mut dyn Tap],
) -> Result<Branched, BranchError> {
    if !(at.is_finite() && at > 0.0 && at < duration) {
        return Err(BranchError::OutsideRun { t: at, duration });
    }
    let hz = scene.rates.control_hz;
    let mut original = Run::new(scene.clone(), controller)?;
    let weights = original.simulation().controller().weights().clone();
    // A change the branch would refuse is refused before anything runs.
    for change in &changes {
        original
            .simulation()
            .check(*change)
            .map_err(|source| BranchError::Change {
                change: *change,
                source,
            })?;
    }
    original.start(taps)?;
    let end = (duration * hz).round() as u64;
    let branch_step = (at * hz).round() as u64;
    steps(&mut original, branch_step, interrupt, taps)?;
    if let Some(Stop::Halted { t, .. } | Stop::Diverged { t, .. }) = original.stopped() {
        return Err(BranchError::StoppedBefore { t: at, stopped: t });
    }
    let snapshot = original.snapshot();
    steps(&mut original, end, interrupt, taps)?;
    let original = original.finish(taps, Ok(()))?;
    if interrupt.load(Ordering::Relaxed) {
        return Err(BranchError::Interrupted {
            t: original.summary.duration,
        });
    }
    let mut run = Run::with_weights(scene, controller, weights)?;
    run.restore(&snapshot);
    let branch = Branch {
        index: 1,
        t: run.simulation().time(),
        step: run.simulation().steps(),
        changes,
    };
    for tap in taps.iter_mut() {
        tap.branch(&branch).map_err(RunError::from)?;
    }
    for change in &branch.changes {
        run.apply(*change, taps)?
            .map_err(|source| BranchError::Change {
                change: *change,
                source,
            })?;
    }
    steps(&mut run, end, interrupt, taps)?;
    let branched = run.finish(taps, Ok(()))?;
    Ok(Branched {
        original,
        branch,
        branched,
    })
}

/// Step `run` until it has taken `until` steps, it stops, or `interrupt` is raised.
fn steps(
    run: &mut Run,
    until: u64,
    interrupt: &AtomicBool,
    taps: &mut [&mut dyn Tap],
) -> Result<(), RunError> {
    while run.simulation().steps() < until
        && run.stopped().is_none()
        && !interrupt.load(Ordering::Relaxed)
    {
        run.step(taps)?;
    }
    Ok(())
}
