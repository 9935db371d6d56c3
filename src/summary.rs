//! The end-of-run summary: switch instants and the paper's Table I norms (‖x‖, ‖ρ‖, ‖e_i‖,
//! ‖e_p‖ as the mean of the last 5 samples, one sample per camera frame), plus what the tests
//! check (each active interval's Lyapunov values, NaNs, divergence).

use crate::closed_loop::StepRecord;
use crate::supervisor::Mode;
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
}

impl SummaryBuilder {
    /// Take one step's record; `reason` explains a switch if this step switched.
    pub fn record(&mut self, r: &StepRecord, reason: Option<String>) {
        self.steps += 1;
        self.last_t = r.t;
        let e_p = r.e_p.norm();
        self.initial_e_p.get_or_insert(e_p);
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
        match self.intervals.last_mut() {
            Some(last) if last.mode == r.decision.mode => {
                last.end = r.t;
                last.v_end = v;
                last.e_p_end = e_p;
            }
            _ => self.intervals.push(Interval {
                mode: r.decision.mode,
                start: r.t,
                end: r.t,
                v_start: v,
                v_end: v,
                e_p_start: e_p,
                e_p_end: e_p,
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

    /// The summary of everything recorded.
    pub fn finish(self, scene: &str) -> Summary {
        let tail = &self.samples[self.samples.len().saturating_sub(FINAL_SAMPLES)..];
        let mean = |f: &dyn Fn(&Sample) -> Option<f64>| {
            let values: Option<Vec<f64>> = tail.iter().map(f).collect();
            values
                .filter(|v| !v.is_empty())
                .map(|v| v.iter().sum::<f64>() / v.len() as f64)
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
                e_p: mean(&|s| Some(s.e_p)).unwrap_or(f64::NAN),
            },
            nan: self.nan,
            diverged: self.diverged,
            stopped: self.stopped,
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
        Ok(())
    }
}
