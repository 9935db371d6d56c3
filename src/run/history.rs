//! Going back in a run (issue 30): snapshots of the whole run kept as it steps, and a rewind
//! to any step they cover, restoring the latest snapshot before it and replaying the steps
//! between (the loop is deterministic, so the replay lands on the very state the run had).

use super::{Run, RunError};
use crate::closed_loop::{Snapshot, StepRecord};
use crate::summary::{Stop, SummaryBuilder};
use crate::theory::Monitor;

/// A run between two steps: the simulation's stages and the run's own taps (the theory's
/// running constants, the summary so far, why it stopped).
#[derive(Clone)]
pub struct RunSnapshot {
    sim: Snapshot,
    monitor: Option<Monitor>,
    summary: SummaryBuilder,
    stop: Option<Stop>,
}

impl RunSnapshot {
    /// Simulated time of the next step, seconds.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }
}

impl Run {
    /// The whole run now, between two steps.
    pub fn snapshot(&self) -> RunSnapshot {
        RunSnapshot {
            sim: self.sim.snapshot(),
            monitor: self.monitor.clone(),
            summary: self.summary.clone(),
            stop: self.stop,
        }
    }

    /// Go back to `snapshot`, taken of this run: the next step is the one that followed it.
    pub fn restore(&mut self, snapshot: &RunSnapshot) {
        self.sim.restore(&snapshot.sim);
        self.monitor.clone_from(&snapshot.monitor);
        self.summary.clone_from(&snapshot.summary);
        self.stop = snapshot.stop;
    }
}

/// A rewind that cannot be done.
#[derive(Debug, thiserror::Error)]
pub enum RewindError {
    /// The time asked for is not a number.
    #[error("cannot rewind to t = {0} s: not a time")]
    NotATime(f64),
    /// The time asked for is before the history's first snapshot (the run's start).
    #[error("cannot rewind to t = {t:.3} s: the run starts at {earliest} s")]
    BeforeStart {
        /// The time asked for, seconds.
        t: f64,
        /// The first snapshot's time, seconds.
        earliest: f64,
    },
    /// The time asked for has not been run yet.
    #[error("cannot rewind to t = {t:.3} s: the run has only reached {now:.3} s")]
    NotYetRun {
        /// The time asked for, seconds.
        t: f64,
        /// The run's time, seconds.
        now: f64,
    },
    /// A step of the replay failed.
    #[error("the replay to t = {t:.3} s failed")]
    Replay {
        /// The time asked for, seconds.
        t: f64,
        /// Why.
        #[source]
        source: RunError,
    },
}

/// Where a rewind landed.
#[derive(Debug, Clone)]
pub struct Rewound {
    /// Simulated time of the next step, seconds.
    pub t: f64,
    /// The snapshot's time it replayed from, seconds.
    pub from: f64,
    /// Steps replayed from the snapshot.
    pub replayed: u64,
    /// The record of the last step replayed: the frame the run is at (none at the start).
    pub last: Option<StepRecord>,
}

/// A snapshot and whether it may be dropped to make room.
struct Kept {
    snapshot: RunSnapshot,
    /// Taken right after a change (a gain, the sheet, a nudge): a replay must not cross it,
    /// since it replays steps, not changes, so it stays.
    pinned: bool,
}

/// The snapshots of one run: one at the start, one every `every` steps, one after every change.
/// When more than `capacity` are kept, every other one (but the start and the pinned) goes and
/// the spacing doubles, so a long run holds a bounded number at coarser spacing.
pub struct History {
    kept: Vec<Kept>,
    every: u64,
    capacity: usize,
}

/// How close two times are to be one step's time, seconds: far below any control period, far
/// above the rounding of `physics_steps / physics_hz`.
const SAME_STEP: f64 = 1e-9;

impl History {
    /// The history of `run` from now, a snapshot every `every` steps (at least 1), at most
    /// `capacity` of them (at least 2) but the pinned.
    pub fn new(run: &Run, every: u64, capacity: usize) -> Self {
        Self {
            kept: vec![Kept {
                snapshot: run.snapshot(),
                pinned: true,
            }],
            every: every.max(1),
            capacity: capacity.max(2),
        }
    }

    /// Snapshots kept now.
    pub fn len(&self) -> usize {
        self.kept.len()
    }

    /// Whether none is kept (never: the start always is).
    pub fn is_empty(&self) -> bool {
        self.kept.is_empty()
    }

    /// Steps between two snapshots now.
    pub fn every(&self) -> u64 {
        self.every
    }

    /// The earliest time a rewind reaches, seconds.
    pub fn earliest(&self) -> f64 {
        self.kept.first().map_or(0.0, |k| k.snapshot.time())
    }

    /// After a step of `run`: keep a snapshot when one is due.
    pub fn stepped(&mut self, run: &Run) {
        if run.simulation().steps().is_multiple_of(self.every) {
            self.keep(run, false);
        }
    }

    /// After a change to `run`: keep a snapshot that a replay does not cross.
    pub fn changed(&mut self, run: &Run) {
        self.keep(run, true);
    }

    fn keep(&mut self, run: &Run, pinned: bool) {
        self.kept.push(Kept {
            snapshot: run.snapshot(),
            pinned,
        });
        let unpinned = self.kept.iter().filter(|k| !k.pinned).count();
        if unpinned > self.capacity {
            let mut index = 0;
            self.kept.retain(|k| {
                let drop = !k.pinned && index % 2 == 0;
                index += usize::from(!k.pinned);
                !drop
            });
            self.every *= 2;
        }
    }

    /// Take `run` back to time `t`: the latest snapshot before it (at it, for the start), then
    /// the steps up to it replayed without taps, the last of which is the frame it lands on.
    /// The snapshots after `t` go: the run's future from there is the one it takes next.
    pub fn rewind(&mut self, run: &mut Run, t: f64) -> Result<Rewound, RewindError> {
        let now = run.simulation().time();
        if !t.is_finite() {
            return Err(RewindError::NotATime(t));
        }
        let earliest = self.earliest();
        if t < earliest - SAME_STEP {
            return Err(RewindError::BeforeStart { t, earliest });
        }
        if t > now + SAME_STEP {
            return Err(RewindError::NotYetRun { t, now });
        }
        let index = self
            .kept
            .iter()
            .rposition(|k| k.snapshot.time() < t - SAME_STEP)
            .unwrap_or(0);
        self.kept.truncate(index + 1);
        let from = self.kept[index].snapshot.time();
        run.restore(&self.kept[index].snapshot);
        let (mut replayed, mut last) = (0, None);
        while run.simulation().time() + SAME_STEP < t && run.stopped().is_none() {
            let record = run
                .step(&mut [])
                .map_err(|source| RewindError::Replay { t, source })?;
            last = Some(record);
            replayed += 1;
            self.stepped(run);
        }
        Ok(Rewound {
            t: run.simulation().time(),
            from,
            replayed,
            last,
        })
    }
}
