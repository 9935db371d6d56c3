//! The corrected Theorem 1 on a run's tail: the earliest IBVS sample from which the constants of
//! the samples that follow give λ_c > 0, and V_c against that region's envelope from there.
//!
//! The region's constants are the extremes of the very samples then checked, so this is a check
//! of consistency with the theorem on the region the run stayed in, not a certificate: that
//! would need the sublevel set {V_c ≤ max(V_c(t₀), η_c/β_c)} to lie inside the region, which a
//! run cannot show (`docs/theorem1.md`).

use super::corrected::CorrectedCheck;
use super::{Start, Worst};
use crate::theory::TailBound;
use dmp_ibvs_control::theory::corrected::{CorrectedConstants, Measures};

/// A completed IBVS sample, kept for the tail.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sampled {
    /// Its control step.
    pub step: u64,
    /// Its time, seconds.
    pub t: f64,
    /// V_c there.
    pub v: f64,
    /// Its numbers for the constants.
    pub measures: Measures,
}

/// The corrected Theorem 1 on the run's tail.
#[derive(Debug, Clone)]
pub(super) struct Tail {
    /// The tail's first sample, seconds.
    pub t: f64,
    /// The constants over the tail.
    pub constants: CorrectedConstants,
    /// V_c against the tail constants' envelope after each IBVS interval's start in the tail
    /// (at the start the two are equal).
    pub envelope: Worst,
}

impl CorrectedCheck {
    /// The tail, if any tail has λ_c > 0.
    pub fn tail(&self) -> Option<Tail> {
        let (first, constants) = self.tail_start()?;
        let mut envelope = Worst::default();
        self.walk_tail(first, &constants, |s, bound, begins| {
            if !begins {
                envelope.observe(s.v, bound, s.t);
            }
        });
        Some(Tail {
            t: self.history.get(first)?.t,
            constants,
            envelope,
        })
    }

    /// The tail's envelope at each of its samples (empty without a tail): what is drawn at the
    /// end of a run.
    pub fn tail_bounds(&self) -> Vec<TailBound> {
        let Some((first, constants)) = self.tail_start() else {
            return Vec::new();
        };
        let mut bounds = Vec::with_capacity(self.history.len() - first);
        self.walk_tail(first, &constants, |s, bound, _| {
            bounds.push(TailBound {
                step: s.step,
                t: s.t,
                bound,
            });
        });
        bounds
    }

    /// The tail's first sample and its constants. λ_c only falls as samples join (its
    /// constants are extremes, and λ_min of M_c falls as a̲ falls and d̄, ι r_e grow, for ε_c
    /// in its range), so the tail is found walking back from the end.
    fn tail_start(&self) -> Option<(usize, CorrectedConstants)> {
        let mut constants = CorrectedConstants::new(self.constants.lyapunov);
        let mut first = None;
        let count = self.history.len();
        for (i, sampled) in (0..count).rev().zip(self.history.iter_from(0).rev()) {
            constants.observe(&sampled.measures);
            if constants.lambda_c.is_nan() || constants.lambda_c <= 0.0 {
                break;
            }
            first = Some((i, constants.clone()));
        }
        first
    }

    /// Hand each tail sample from `first` on to `visit` with its envelope from its IBVS
    /// interval's start, and whether it is that start.
    fn walk_tail(
        &self,
        first: usize,
        constants: &CorrectedConstants,
        mut visit: impl FnMut(&Sampled, f64, bool),
    ) {
        let mut start: Option<(u64, Start)> = None;
        for s in self.history.iter_from(first) {
            let interval = match start {
                Some((step, interval)) if step + 1 == s.step => interval,
                _ => Start { t: s.t, v: s.v },
            };
            start = Some((s.step, interval));
            if let Some(bound) = constants.envelope(interval.v, s.t - interval.t) {
                visit(s, bound, s.t == interval.t);
            }
        }
    }
}
