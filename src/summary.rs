//! The end-of-run summary: switch instants and the paper's Table I norms (‖x‖, ‖ρ‖, ‖e_i‖,
//! ‖e_p‖ as the mean of the last 5 samples, one sample per camera frame), plus what the tests
//! check (each active interval's Lyapunov values, NaNs, divergence).

use crate::closed_loop::StepRecord;
use crate::supervisor::Mode;
use crate::theory::Condition;
use serde::Serialize;
use std::fmt;

/// Samples averaged for the final norms (the paper: "the average of the last 5 error data points").
pub const FINAL_SAMPLES: usize = 5;

/// One switch of σ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Switch {
    /// Time, seconds.
    pub t: f64,
    /// The subsystem switched to.
    pub to: Mode,
    /// Why.
    pub reason: String,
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
    /// [`StepRecord::v_v_measured`]).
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
    /// ‖e_p‖ exceeded `limits.max_pose_error` (the run was stopped).
    pub diverged: bool,
    /// Why the run stopped before its duration, if it did (IBVS-only without usable features).
    pub stopped: Option<String>,
    /// `limits.converged_pose_error`, the bound on the final ‖e_p‖.
    pub converged_pose_error: f64,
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
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    x: f64,
    rho: Option<f64>,
    e_i: Option<f64>,
    e_p: f64,
}

/// Accumulates step records into a [`Summary`].
#[derive(Debug, Default)]
pub struct SummaryBuilder {
    steps: u64,
    last_t: f64,
    corners_at_start: Option<usize>,
    initial_e_p: Option<f64>,
    switches: Vec<Switch>,
    intervals: Vec<Interval>,
    samples: Vec<Sample>,
    nan: bool,
    diverged: bool,
    stopped: Option<String>,
    rejected_frames: u64,
    faulted_frames: u64,
    /// Σ‖a_linear‖², Σ‖a_angular‖² and the step count of the current (or last) IBVS interval.
    ibvs_accel: Option<(f64, f64, u64)>,
}

impl SummaryBuilder {
    /// Take one step's record; `reason` explains a switch if this step switched.
    pub fn record(&mut self, r: &StepRecord, reason: Option<String>) {
        self.steps += 1;
        self.last_t = r.t;
        let e_p = r.e_p.norm();
        self.initial_e_p.get_or_insert(e_p);
        self.rejected_frames += u64::from(r.rejection.is_some());
        self.faulted_frames += u64::from(r.fault.is_some());
        if let Some(frame) = &r.frame {
            self.corners_at_start.get_or_insert(frame.visible_count());
            let rho = r
                .e_i
                .zip(r.e_i_rate)
                .map(|(e, rate)| (e.norm_squared() + rate.norm_squared()).sqrt());
            self.samples.push(Sample {
                x: r.x.norm(),
                rho,
                e_i: r.e_i.map(|e| e.norm()),
                e_p,
            });
        }
        if let Some(reason) = reason {
            self.switches.push(Switch {
                t: r.t,
                to: r.decision.mode,
                reason,
            });
        }
        let v = r.v_d.or(r.v_v).unwrap_or(f64::NAN);
        if r.decision.mode == Mode::Ibvs && !r.halted {
            let starts = self.intervals.last().is_none_or(|i| i.mode != Mode::Ibvs);
            let sums = self.ibvs_accel.get_or_insert((0.0, 0.0, 0));
            if starts {
                *sums = (0.0, 0.0, 0);
            }
            sums.0 += r.accel.fixed_rows::<3>(0).norm_squared();
            sums.1 += r.accel.fixed_rows::<3>(3).norm_squared();
            sums.2 += 1;
        }
        match self.intervals.last_mut() {
            Some(last) if last.mode == r.decision.mode => {
                last.end = r.t;
                last.v_end = v;
                last.e_p_end = e_p;
                if let (Some(ends), Some(now)) = (&mut last.v_measured, r.v_v_measured) {
                    ends[1] = now;
                }
            }
            _ => self.intervals.push(Interval {
                mode: r.decision.mode,
                start: r.t,
                end: r.t,
                v_start: v,
                v_end: v,
                e_p_start: e_p,
                e_p_end: e_p,
                v_measured: r.v_v_measured.map(|v| [v, v]),
            }),
        }
        let finite = r.x.iter().all(|v| v.is_finite())
            && r.accel.iter().all(|v| v.is_finite())
            && r.qdot_command.iter().all(|v| v.is_finite())
            && v.is_finite();
        self.nan |= !finite;
    }

    /// Mark the run as stopped early, with the reason.
    pub fn mark_stopped(&mut self, reason: String) {
        self.stopped = Some(reason);
    }

    /// Mark the run as diverged.
    pub fn mark_diverged(&mut self) {
        self.diverged = true;
    }

    /// The summary of everything recorded, with the theory's `conditions`; a run converged
    /// when its final ‖e_p‖ is at most `converged_pose_error`.
    pub fn finish(
        self,
        scene: &str,
        converged_pose_error: f64,
        conditions: Vec<Condition>,
    ) -> Summary {
        let tail = &self.samples[self.samples.len().saturating_sub(FINAL_SAMPLES)..];
        let mean = |f: &dyn Fn(&Sample) -> Option<f64>| {
            let values: Option<Vec<f64>> = tail.iter().map(f).collect();
            values
                .filter(|v| !v.is_empty())
                .map(|v| v.iter().sum::<f64>() / v.len() as f64)
        };
        let e_p = mean(&|s| Some(s.e_p)).unwrap_or(f64::NAN);
        let converged =
            !self.nan && !self.diverged && self.stopped.is_none() && e_p <= converged_pose_error;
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
            diverged: self.diverged,
            stopped: self.stopped,
            converged_pose_error,
            converged,
            last_ibvs_accel_rms: self.ibvs_accel.map(|(linear, angular, n)| {
                let n = n.max(1) as f64;
                [(linear / n).sqrt(), (angular / n).sqrt()]
            }),
            rejected_frames: self.rejected_frames,
            faulted_frames: self.faulted_frames,
            theory: conditions,
        }
    }
}

impl Summary {
    /// Why the run did not converge (empty when it did).
    pub fn verdict(&self) -> String {
        if self.converged {
            return String::new();
        }
        if let Some(reason) = &self.stopped {
            return format!("stopped: {reason}");
        }
        if self.nan {
            return "a NaN appeared in the state or a command".to_owned();
        }
        if self.diverged {
            return "‖e_p‖ exceeded limits.max_pose_error".to_owned();
        }
        format!(
            "final ‖e_p‖ = {} > limits.converged_pose_error = {}",
            number(self.final_norms.e_p),
            self.converged_pose_error
        )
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
            writeln!(f, "switch at {:8.3} s to {:?}: {}", s.t, s.to, s.reason)?;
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
        if let Some(reason) = &self.stopped {
            writeln!(f, "stopped: {reason}")?;
        }
        if self.diverged {
            writeln!(
                f,
                "diverged: ‖e_p‖ exceeded the scene's limits.max_pose_error"
            )?;
        }
        if !self.theory.is_empty() {
            writeln!(f, "the paper's conditions on this run:")?;
        }
        for c in &self.theory {
            writeln!(f, "  {:5} {}: {}", c.verdict.as_str(), c.label, c.detail)?;
        }
        if self.converged {
            writeln!(
                f,
                "converged: final ‖e_p‖ = {} ≤ limits.converged_pose_error = {}",
                number(n.e_p),
                self.converged_pose_error
            )?;
        } else {
            writeln!(f, "did not converge: {}", self.verdict())?;
        }
        Ok(())
    }
}
