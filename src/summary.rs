//! The end-of-run summary: switch instants and the paper's Table I norms (‖x‖, ‖ρ‖, ‖e_i‖,
//! ‖e_p‖ as the mean of the last 5 samples, one sample per camera frame), plus what the tests
//! check (each active interval's Lyapunov values, NaNs, divergence).

use crate::closed_loop::StepRecord;
use crate::features::CornerStatus;
use crate::theory::{Condition, Verdict};
use crate::vision::trust::Rejection;
use dmp_ibvs_control::features::POINTS;
use dmp_ibvs_control::supervisor::{Mode, SwitchReason};
use serde::Serialize;
use std::fmt;

/// Samples averaged for the final norms (the paper: "the average of the last 5 error data points").
pub const FINAL_SAMPLES: usize = 5;

/// One switch of σ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Switch {
    /// Time, seconds.
    pub t: f64,
    /// The subsystem switched to.
    pub to: Mode,
    /// Why.
    pub reason: SwitchReason,
    /// Why the features were lost, when IBVS gave way for want of them.
    pub lost: Option<Lost>,
    /// The compensation time t_c this switch set (N_σ reached N̄), seconds.
    pub compensation: Option<f64>,
}

/// Why the features were lost at a switch to the DMP.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Lost {
    /// The detector found the marker but a trust gate rejected the detection.
    Rejected(Rejection),
    /// Not all corners were found; each corner's status.
    Corners([CornerStatus; POINTS]),
}

impl Switch {
    /// The switch a step's record made, if it made one.
    pub fn of(r: &StepRecord) -> Option<Switch> {
        let reason = r.control.switch?;
        Some(Switch {
            t: r.t,
            to: reason.to(),
            reason,
            lost: (reason == SwitchReason::FeaturesLost).then_some(match &r.rejection {
                Some((rejection, _)) => Lost::Rejected(*rejection),
                None => Lost::Corners(r.measurement.status),
            }),
            compensation: r.control.compensation,
        })
    }
}

/// `n of 4 corners visible (corner 1 Hidden, …)`.
pub(crate) struct Corners<'a>(pub(crate) &'a [CornerStatus; POINTS]);

impl fmt::Display for Corners<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let visible = self
            .0
            .iter()
            .filter(|s| **s == CornerStatus::Visible)
            .count();
        let reasons: Vec<String> = self
            .0
            .iter()
            .enumerate()
            .filter(|(_, s)| **s != CornerStatus::Visible)
            .map(|(j, s)| format!("corner {} {:?}", j + 1, s))
            .collect();
        write!(f, "{visible} of 4 corners visible ({})", reasons.join(", "))
    }
}

impl fmt::Display for Switch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.reason, &self.lost) {
            (SwitchReason::FeaturesUsable, _) => {
                write!(f, "DMP → IBVS: all 4 corners visible and e_i within [ι̲, ῑ]")?
            }
            (SwitchReason::CompensationElapsed, _) => write!(
                f,
                "DMP → IBVS: features usable and the dwell-time compensation has elapsed"
            )?,
            (SwitchReason::LeftBand, _) => write!(f, "IBVS → DMP: e_i left [ι̲, ῑ]")?,
            (SwitchReason::FeaturesLost, Some(Lost::Rejected(rejection))) => {
                write!(f, "IBVS → DMP: detection rejected ({rejection})")?
            }
            (SwitchReason::FeaturesLost, Some(Lost::Corners(corners))) => {
                write!(f, "IBVS → DMP: marker lost, {}", Corners(corners))?
            }
            (SwitchReason::FeaturesLost, None) => write!(f, "IBVS → DMP: marker lost")?,
            (SwitchReason::PoseLost, _) => write!(
                f,
                "IBVS → DMP: all {POINTS} corners visible and e_i within [ι̲, ῑ], but no pose of the marker fits them (the servo law needs one)"
            )?,
        }
        if let Some(t_c) = self.compensation {
            write!(f, "; N_σ reached N̄: compensation t_c = {t_c:.3} s")?;
        }
        Ok(())
    }
}

/// Why a run stopped before its duration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// IBVS alone without usable features: the arm was stopped rather than moved blind.
    Halted {
        /// When, seconds.
        t: f64,
        /// Each corner's status then.
        corners: [CornerStatus; POINTS],
    },
    /// ‖e_p‖ exceeded `limits.max_pose_error`, or is not finite.
    Diverged {
        /// When, seconds.
        t: f64,
        /// ‖e_p‖ then.
        e_p: f64,
    },
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Stop::Halted { t, corners } => write!(
                f,
                "the servo law alone: the features are not usable at t = {t:.3} s ({}); the arm was stopped rather than moved blind",
                Corners(corners)
            ),
            Stop::Diverged { t, e_p } => write!(
                f,
                "diverged: ‖e_p‖ = {} exceeded limits.max_pose_error at t = {t:.3} s",
                number(*e_p)
            ),
        }
    }
}

/// How a run ended, the first that applies: stopped, a NaN, diverged, converged or not.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, strum::EnumDiscriminants)]
#[serde(rename_all = "snake_case")]
#[strum_discriminants(
    name(OutcomeKind),
    derive(
        Serialize,
        serde::Deserialize,
        strum::IntoStaticStr,
        strum::EnumString,
        strum::EnumIter,
        Hash,
        PartialOrd,
        Ord
    ),
    serde(rename_all = "snake_case"),
    strum(serialize_all = "snake_case")
)]
pub enum Outcome {
    /// Ran to the end, no NaN, and the final ‖e_p‖ within the bound.
    Converged {
        /// The final ‖e_p‖.
        e_p: f64,
        /// `limits.converged_pose_error`.
        bound: f64,
    },
    /// IBVS alone met features it could not use and stopped the arm.
    Halted {
        /// When, seconds.
        t: f64,
        /// Each corner's status then.
        corners: [CornerStatus; POINTS],
    },
    /// A NaN appeared in the state or a command.
    NonFinite,
    /// ‖e_p‖ exceeded `limits.max_pose_error` and the run was stopped.
    Diverged {
        /// When, seconds.
        t: f64,
        /// ‖e_p‖ then.
        e_p: f64,
    },
    /// Ran to the end, but the final ‖e_p‖ is above the bound.
    Far {
        /// The final ‖e_p‖.
        e_p: f64,
        /// `limits.converged_pose_error`.
        bound: f64,
    },
}

impl Outcome {
    /// The number the outcome turns on: the time of a stop, the final ‖e_p‖ otherwise.
    pub fn value(&self) -> Option<f64> {
        match *self {
            Outcome::Converged { e_p, .. } | Outcome::Far { e_p, .. } => Some(e_p),
            Outcome::Halted { t, .. } | Outcome::Diverged { t, .. } => Some(t),
            Outcome::NonFinite => None,
        }
    }
}

impl OutcomeKind {
    /// What runs of this kind say, with the range of their numbers ([`Outcome::value`]: the
    /// time of a stop, the final ‖e_p‖), for a count of runs.
    pub fn summarize(self, values: &[f64]) -> String {
        let low = values.iter().copied().fold(f64::INFINITY, f64::min);
        let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let range = |format: fn(f64) -> String| match (values.is_empty(), low == high) {
            (true, _) => "—".to_owned(),
            (false, true) => format(low),
            (false, false) => format!("{}–{}", format(low), format(high)),
        };
        let seconds = |t: f64| format!("{t:.3}");
        match self {
            OutcomeKind::Converged => format!("converged: final ‖e_p‖ = {}", range(number)),
            OutcomeKind::Halted => format!(
                "stopped: the servo law alone: the features are not usable at t = {} s; the arm was stopped rather than moved blind",
                range(seconds)
            ),
            OutcomeKind::NonFinite => "a NaN appeared in the state or a command".to_owned(),
            OutcomeKind::Diverged => format!(
                "‖e_p‖ exceeded limits.max_pose_error at t = {} s",
                range(seconds)
            ),
            OutcomeKind::Far => format!(
                "final ‖e_p‖ = {} > limits.converged_pose_error",
                range(number)
            ),
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Outcome::Converged { e_p, bound } => write!(
                f,
                "converged: final ‖e_p‖ = {} ≤ limits.converged_pose_error = {bound}",
                number(e_p)
            ),
            Outcome::Halted { t, corners } => {
                write!(f, "stopped: {}", Stop::Halted { t, corners })
            }
            Outcome::NonFinite => write!(f, "a NaN appeared in the state or a command"),
            Outcome::Diverged { t, e_p } => write!(f, "{}", Stop::Diverged { t, e_p }),
            Outcome::Far { e_p, bound } => write!(
                f,
                "final ‖e_p‖ = {} > limits.converged_pose_error = {bound}",
                number(e_p)
            ),
        }
    }
}

/// The Lyapunov function of one active interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Interval {
    /// Active subsystem.
    pub mode: Mode,
    /// Start, seconds.
    pub start: f64,
    /// End, seconds.
    pub end: f64,
    /// V_σ at the start.
    pub v_start: f64,
    /// V_σ at the end.
    pub v_end: f64,
    /// ‖e_p‖ at the start.
    pub e_p_start: f64,
    /// ‖e_p‖ at the end.
    pub e_p_end: f64,
    /// V_v of the measured e_i at the start and the end (IBVS intervals; see
    /// [`Output::v_v_measured`](dmp_ibvs_control::controller::Output::v_v_measured)).
    pub v_measured: Option<[f64; 2]>,
}

/// Final norms, mean of the last [`FINAL_SAMPLES`] camera-frame samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FinalNorms {
    /// ‖x‖.
    pub x: f64,
    /// ‖ρ‖ (absent when the features were not all visible at the end).
    pub rho: Option<f64>,
    /// ‖e_i‖ (same).
    pub e_i: Option<f64>,
    /// ‖e_p‖.
    pub e_p: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Scene name.
    pub scene: String,
    /// Simulated time covered, seconds.
    pub duration: f64,
    /// Control steps run.
    pub steps: u64,
    /// Corners visible in the first frame.
    pub corners_visible_at_start: usize,
    /// ‖e_p‖ at the start.
    pub initial_e_p: f64,
    /// Every switch, in order.
    pub switches: Vec<Switch>,
    /// Active intervals with their Lyapunov values.
    pub intervals: Vec<Interval>,
    /// Table I norms.
    pub final_norms: FinalNorms,
    /// A NaN appeared in the state or a command.
    pub nan: bool,
    /// Why the run stopped before its duration, if it did.
    pub stop: Option<Stop>,
    /// `limits.converged_pose_error`, the bound on the final ‖e_p‖.
    pub converged_pose_error: f64,
    /// How it ended.
    pub outcome: Outcome,
    /// Ran to the end, no NaN, and the final ‖e_p‖ within `converged_pose_error`.
    pub converged: bool,
    /// RMS of the commanded acceleration ξ̇_{c*} over the last IBVS interval, [linear (m/s²),
    /// angular (rad/s²)]: how much detector noise reaches the command.
    pub last_ibvs_accel_rms: Option<[f64; 2]>,
    /// Camera frames whose detection the trust gates rejected.
    pub rejected_frames: u64,
    /// Camera frames with an injected fault.
    pub faulted_frames: u64,
    /// Each condition of the paper's theorems on this run (see [`crate::theory`]).
    pub theory: Vec<Condition>,
    /// The corrected Theorem 1's envelope over the run's tail, per IBVS sample there. Only
    /// known at the end; drawn then, not serialised.
    #[serde(skip)]
    pub corrected_tail_envelope: Vec<crate::theory::TailBound>,
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    x: f64,
    rho: Option<f64>,
    e_i: Option<f64>,
    e_p: f64,
}

/// Accumulates step records into a [`Summary`].
#[derive(Debug, Clone, Default)]
pub struct SummaryBuilder {
    steps: u64,
    last_t: f64,
    corners_at_start: Option<usize>,
    initial_e_p: Option<f64>,
    switches: Vec<Switch>,
    intervals: Vec<Interval>,
    /// The last [`FINAL_SAMPLES`] camera-frame samples (all the summary reads of them, and a
    /// snapshot of the run copies no more).
    samples: std::collections::VecDeque<Sample>,
    nan: bool,
    stop: Option<Stop>,
    rejected_frames: u64,
    faulted_frames: u64,
    /// Σ‖a_linear‖², Σ‖a_angular‖² and the step count of the current (or last) IBVS interval.
    ibvs_accel: Option<(f64, f64, u64)>,
}

impl SummaryBuilder {
    /// The last switch so far.
    pub fn last_switch(&self) -> Option<Switch> {
        self.switches.last().copied()
    }

    /// Take one step's record.
    pub fn record(&mut self, r: &StepRecord) {
        let c = &r.control;
        self.steps += 1;
        self.last_t = r.t;
        let e_p = c.e_p.norm();
        self.initial_e_p.get_or_insert(e_p);
        self.rejected_frames += u64::from(r.rejection.is_some());
        self.faulted_frames += u64::from(r.fault.is_some());
        if let Some(frame) = &r.frame {
            self.corners_at_start.get_or_insert(frame.visible_count());
            let rho = c
                .e_i
                .zip(c.e_i_rate)
                .map(|(e, rate)| (e.norm_squared() + rate.norm_squared()).sqrt());
            if self.samples.len() == FINAL_SAMPLES {
                self.samples.pop_front();
            }
            self.samples.push_back(Sample {
                x: c.x.norm(),
                rho,
                e_i: c.e_i.map(|e| e.norm()),
                e_p,
            });
        }
        self.switches.extend(Switch::of(r));
        // A halted step runs no law, and a pose-based law has no V_v: no Lyapunov value.
        let lyapunov = c.v_d.or(c.v_v);
        let v = lyapunov.unwrap_or(f64::NAN);
        if c.mode == Mode::Ibvs && !c.halted {
            let starts = self.intervals.last().is_none_or(|i| i.mode != Mode::Ibvs);
            let sums = self.ibvs_accel.get_or_insert((0.0, 0.0, 0));
            if starts {
                *sums = (0.0, 0.0, 0);
            }
            sums.0 += c.accel.fixed_rows::<3>(0).norm_squared();
            sums.1 += c.accel.fixed_rows::<3>(3).norm_squared();
            sums.2 += 1;
        }
        match self.intervals.last_mut() {
            Some(last) if last.mode == c.mode => {
                last.end = r.t;
                last.v_end = v;
                last.e_p_end = e_p;
                if let (Some(ends), Some(now)) = (&mut last.v_measured, c.v_v_measured) {
                    ends[1] = now;
                }
            }
            _ => self.intervals.push(Interval {
                mode: c.mode,
                start: r.t,
                end: r.t,
                v_start: v,
                v_end: v,
                e_p_start: e_p,
                e_p_end: e_p,
                v_measured: c.v_v_measured.map(|v| [v, v]),
            }),
        }
        let finite = c.x.iter().all(|v| v.is_finite())
            && c.accel.iter().all(|v| v.is_finite())
            && r.qdot_command.iter().all(|v| v.is_finite())
            && lyapunov.is_none_or(f64::is_finite);
        self.nan |= !finite;
    }

    /// Mark the run as stopped before its duration, and why.
    pub fn mark_stopped(&mut self, stop: Stop) {
        self.stop = Some(stop);
    }

    /// The summary of everything recorded, with the theory's `conditions`; a run converged
    /// when its final ‖e_p‖ is at most `converged_pose_error`.
    pub fn finish(
        self,
        scene: &str,
        converged_pose_error: f64,
        conditions: Vec<Condition>,
    ) -> Summary {
        let tail = &self.samples;
        let mean = |f: &dyn Fn(&Sample) -> Option<f64>| {
            let values: Option<Vec<f64>> = tail.iter().map(f).collect();
            values
                .filter(|v| !v.is_empty())
                .map(|v| v.iter().sum::<f64>() / v.len() as f64)
        };
        let e_p = mean(&|s| Some(s.e_p)).unwrap_or(f64::NAN);
        let bound = converged_pose_error;
        let outcome = match self.stop {
            Some(Stop::Halted { t, corners }) => Outcome::Halted { t, corners },
            None | Some(Stop::Diverged { .. }) if self.nan => Outcome::NonFinite,
            Some(Stop::Diverged { t, e_p }) => Outcome::Diverged { t, e_p },
            None if e_p <= bound => Outcome::Converged { e_p, bound },
            None => Outcome::Far { e_p, bound },
        };
        Summary {
            scene: scene.to_owned(),
            duration: self.last_t,
            steps: self.steps,
            corners_visible_at_start: self.corners_at_start.unwrap_or(0),
            initial_e_p: self.initial_e_p.unwrap_or(f64::NAN),
            switches: self.switches,
            intervals: self.intervals,
            final_norms: FinalNorms {
                x: mean(&|s| Some(s.x)).unwrap_or(f64::NAN),
                rho: mean(&|s| s.rho),
                e_i: mean(&|s| s.e_i),
                e_p,
            },
            nan: self.nan,
            stop: self.stop,
            converged_pose_error,
            converged: matches!(outcome, Outcome::Converged { .. }),
            outcome,
            last_ibvs_accel_rms: self.ibvs_accel.map(|(linear, angular, n)| {
                let n = n.max(1) as f64;
                [(linear / n).sqrt(), (angular / n).sqrt()]
            }),
            rejected_frames: self.rejected_frames,
            faulted_frames: self.faulted_frames,
            theory: conditions,
            corrected_tail_envelope: Vec::new(),
        }
    }
}

/// Four decimals as the paper's Table I, scientific notation below 1e-3.
fn number(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

fn optional(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_owned(), number)
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "scene: {}", self.scene)?;
        writeln!(
            f,
            "simulated {:.2} s in {} control steps; corners visible at start: {}",
            self.duration, self.steps, self.corners_visible_at_start
        )?;
        if self.switches.is_empty() {
            writeln!(f, "no switch")?;
        }
        for s in &self.switches {
            writeln!(f, "switch at {:8.3} s to {:?}: {s}", s.t, s.to)?;
        }
        let n = &self.final_norms;
        writeln!(
            f,
            "final (mean of last {FINAL_SAMPLES}): ‖x‖ = {}  ‖ρ‖ = {}  ‖e_i‖ = {}  ‖e_p‖ = {}",
            number(n.x),
            optional(n.rho),
            optional(n.e_i),
            number(n.e_p)
        )?;
        if self.rejected_frames > 0 || self.faulted_frames > 0 {
            writeln!(
                f,
                "camera frames rejected by the trust gates: {}; with an injected fault: {}",
                self.rejected_frames, self.faulted_frames
            )?;
        }
        if self.nan {
            writeln!(f, "NaN detected")?;
        }
        if let Some(stop) = &self.stop {
            writeln!(f, "stopped: {stop}")?;
        }
        if !self.theory.is_empty() {
            writeln!(f, "the paper's conditions on this run:")?;
        }
        // Every condition n/a for one reason (a servo law not the paper's): the reason once.
        let first = self.theory.first();
        let one_reason = self.theory.len() > 1
            && self.theory.iter().all(|c| {
                c.verdict == Verdict::NotApplicable && Some(&c.detail) == first.map(|c| &c.detail)
            });
        if let Some(first) = first.filter(|_| one_reason) {
            writeln!(f, "  n/a   every condition: {}", first.detail)?;
        } else {
            for c in &self.theory {
                let verdict: &str = c.verdict.into();
                writeln!(f, "  {verdict:5} {}: {}", c.key.label(), c.detail)?;
            }
        }
        match self.outcome {
            Outcome::Converged { .. } => writeln!(f, "{}", self.outcome)?,
            _ => writeln!(f, "did not converge: {}", self.outcome)?,
        }
        Ok(())
    }
}
