//! A whole run: start-up checks, the control loop, switching reasons, telemetry and summary.

use crate::closed_loop::{Simulation, StepRecord};
use crate::features::CornerStatus;
use crate::ibvs;
use crate::state::DmpGainCheck;
use crate::summary::{Summary, SummaryBuilder};
use crate::supervisor::Mode;
use crate::telemetry::{Telemetry, TelemetryError};
use crate::theory::{Condition, Monitor};
use crate::vision::VisionError;
use std::sync::atomic::{AtomicBool, Ordering};

/// A run that could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Telemetry failed.
    #[error(transparent)]
    Telemetry(#[from] TelemetryError),
    /// OpenCV failed while rendering or detecting.
    #[error(transparent)]
    Vision(#[from] VisionError),
}

/// Start-up messages: the gain conditions (eq:DMP_gain_cond) and (eq:IBVS_gain_cond), with a
/// warning for each one that is violated.
pub fn gain_report(sim: &Simulation) -> Vec<(String, bool)> {
    let dmp = DmpGainCheck::new(&sim.weights.gains, sim.scene.dmp.epsilon_2);
    let mut out = vec![(
        format!(
            "DMP gain condition (eq:DMP_gain_cond): α_v = 4β_v {}, α_ω = 4β_ω {}, ε₂ = {} in (0, {:.3}) {}, β_v > 3ε₂/8τ {}, β_ω > 3ε₂/8τ {}, P_d > 0 {}",
            dmp.critically_damped_v,
            dmp.critically_damped_w,
            sim.scene.dmp.epsilon_2,
            dmp.epsilon_2_bound,
            dmp.epsilon_2_in_range,
            dmp.beta_v_large_enough,
            dmp.beta_w_large_enough,
            dmp.p_d_positive_definite
        ),
        dmp.holds(),
    )];
    let check = ibvs::gain_check(&sim.ibvs);
    out.push((
        format!(
            "IBVS gain condition (eq:IBVS_gain_cond) at s*: k̲ = {:.4}, k̄ = {:.4}, l̄ = {:.4}; λ_v = {:.4} with ε₁ = {} (best over ε₁: λ_v = {:.4} at ε₁ = {:.3})",
            check.k_lower,
            check.k_upper,
            check.l_bar,
            check.lambda_v,
            sim.ibvs.epsilon_1,
            check.best_lambda_v,
            check.best_epsilon_1
        ),
        check.lambda_v > 0.0,
    ));
    out
}

/// Each condition of (eq:DMP_gain_cond) and (eq:IBVS_gain_cond) on its own, and whether it
/// holds: the workbench shows them beside its sliders.
pub fn gain_conditions(sim: &Simulation) -> Vec<(String, bool)> {
    let dmp = DmpGainCheck::new(&sim.weights.gains, sim.scene.dmp.epsilon_2);
    let ibvs = ibvs::gain_check(&sim.ibvs);
    vec![
        (
            "(eq:DMP_gain_cond) α_v = 4β_v".to_owned(),
            dmp.critically_damped_v,
        ),
        (
            "(eq:DMP_gain_cond) α_ω = 4β_ω".to_owned(),
            dmp.critically_damped_w,
        ),
        (
            format!(
                "(eq:DMP_gain_cond) ε₂ = {} in (0, {:.3})",
                sim.scene.dmp.epsilon_2, dmp.epsilon_2_bound
            ),
            dmp.epsilon_2_in_range,
        ),
        (
            "(eq:DMP_gain_cond) β_v > 3ε₂/8τ".to_owned(),
            dmp.beta_v_large_enough,
        ),
        (
            "(eq:DMP_gain_cond) β_ω > 3ε₂/8τ".to_owned(),
            dmp.beta_w_large_enough,
        ),
        (
            "(eq:DMP_gain_cond) P_d > 0".to_owned(),
            dmp.p_d_positive_definite,
        ),
        (
            format!(
                "(eq:IBVS_gain_cond) λ_v = {:.4} > 0 at the scene's ε₁ = {}",
                ibvs.lambda_v, sim.ibvs.epsilon_1
            ),
            ibvs.lambda_v > 0.0,
        ),
        (
            format!(
                "(eq:IBVS_gain_cond) some ε₁ gives λ_v > 0 (best λ_v = {:.4} at ε₁ = {:.3})",
                ibvs.best_lambda_v, ibvs.best_epsilon_1
            ),
            ibvs.best_lambda_v > 0.0,
        ),
    ]
}

fn corners_text(r: &StepRecord) -> String {
    let m = &r.measurement;
    let reasons: Vec<String> = m
        .status
        .iter()
        .enumerate()
        .filter(|(_, s)| **s != CornerStatus::Visible)
        .map(|(j, s)| format!("corner {} {:?}", j + 1, s))
        .collect();
    format!(
        "{} of 4 corners visible ({})",
        m.visible_count(),
        reasons.join(", ")
    )
}

/// Why the supervisor did what it did this step, if it is worth an event.
fn event_text(r: &StepRecord, was_held: bool) -> Option<(String, bool)> {
    let d = &r.decision;
    if d.switched {
        let text = match (d.mode, &r.rejection) {
            (Mode::Ibvs, _) if was_held => {
                "DMP → IBVS: features usable and the dwell-time compensation has elapsed".to_owned()
            }
            (Mode::Ibvs, _) => "DMP → IBVS: all 4 corners visible and e_i within [ι̲, ῑ]".to_owned(),
            (Mode::Dmp, _) if r.measurement.is_complete() => {
                "IBVS → DMP: e_i left [ι̲, ῑ]".to_owned()
            }
            (Mode::Dmp, Some((reason, _))) => format!("IBVS → DMP: detection rejected ({reason})"),
            (Mode::Dmp, None) => format!("IBVS → DMP: marker lost, {}", corners_text(r)),
        };
        let text = if d.compensation_set {
            format!(
                "{text}; N_σ reached N̄: compensation t_c = {:.3} s",
                r.supervisor.t_c
            )
        } else {
            text
        };
        return Some((text, true));
    }
    if d.held && !was_held {
        return Some((
            format!(
                "features usable but DMP held by the average dwell-time condition for {:.3} s more",
                r.compensation_left
            ),
            false,
        ));
    }
    None
}

/// Run a simulation for `duration` seconds (or until `stop` is raised, or it diverges),
/// streaming every step to `telemetry`. The summary covers what ran even when stopped early.
pub fn run(
    sim: &mut Simulation,
    duration: f64,
    telemetry: &mut Telemetry,
    stop: &AtomicBool,
) -> Result<Summary, RunError> {
    run_observed(sim, duration, telemetry, stop, &mut |_| {})
}

/// [`run`], also handing every step's record to `observe` (the report draws figures from them).
pub fn run_observed(
    sim: &mut Simulation,
    duration: f64,
    telemetry: &mut Telemetry,
    stop: &AtomicBool,
    observe: &mut dyn FnMut(&StepRecord),
) -> Result<Summary, RunError> {
    let mut runner = Runner::default();
    let outcome = run_steps(sim, duration, telemetry, stop, &mut runner, observe);
    runner.finish(sim, telemetry, outcome)
}

fn run_steps(
    sim: &mut Simulation,
    duration: f64,
    telemetry: &mut Telemetry,
    stop: &AtomicBool,
    runner: &mut Runner,
    observe: &mut dyn FnMut(&StepRecord),
) -> Result<(), RunError> {
    runner.start(sim, telemetry)?;
    let steps = (duration * sim.scene.rates.control_hz).round() as u64;
    for _ in 0..steps {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let (record, ended) = runner.step(sim, telemetry)?;
        observe(&record);
        if ended {
            break;
        }
    }
    Ok(())
}

/// One run driven a step at a time (by [`run`], or by the workbench's thread): the telemetry
/// and switching reasons of every step, and the summary being built.
#[derive(Default)]
pub struct Runner {
    builder: SummaryBuilder,
    was_held: bool,
    /// The last switch, its time and reason.
    pub last_switch: Option<(f64, String)>,
    /// The paper's theorems checked on the run (from [`Self::start`] on).
    theory: Option<Monitor>,
}

impl Runner {
    /// Log what does not change and the gain conditions (eq:DMP_gain_cond),
    /// (eq:IBVS_gain_cond).
    pub fn start(&mut self, sim: &Simulation, telemetry: &mut Telemetry) -> Result<(), RunError> {
        telemetry.log_static(sim)?;
        for (text, holds) in gain_report(sim) {
            telemetry.log_text("events/startup", &text, if holds { "INFO" } else { "WARN" })?;
        }
        let monitor = Monitor::new(sim);
        for (text, holds) in monitor.start_messages() {
            telemetry.log_text("events/theory", &text, if holds { "INFO" } else { "WARN" })?;
        }
        self.theory = Some(monitor);
        Ok(())
    }

    /// Every condition of the paper as the run so far says (empty before [`Self::start`]).
    pub fn theory_conditions(&self) -> Vec<Condition> {
        self.theory
            .as_ref()
            .map(Monitor::conditions)
            .unwrap_or_default()
    }

    /// After a gain changed: the theory's constants anew (see [`Monitor::retune`]), logged
    /// with each false premise as at the start.
    pub fn retune(&mut self, sim: &Simulation, telemetry: &mut Telemetry) -> Result<(), RunError> {
        let Some(monitor) = &mut self.theory else {
            return Ok(());
        };
        monitor.retune(sim);
        for (text, holds) in monitor.start_messages() {
            telemetry.log_text("events/theory", &text, if holds { "INFO" } else { "WARN" })?;
        }
        Ok(())
    }

    /// Run and log one control step; `true` beside the record when the run cannot go on (IBVS
    /// alone without usable features, or diverged).
    pub fn step(
        &mut self,
        sim: &mut Simulation,
        telemetry: &mut Telemetry,
    ) -> Result<(StepRecord, bool), RunError> {
        let record = sim.step()?;
        let checking = std::time::Instant::now();
        let theory = self
            .theory
            .get_or_insert_with(|| Monitor::new(sim))
            .observe(sim, &record);
        sim.timings.theory += checking.elapsed();
        let logging = std::time::Instant::now();
        telemetry.log_step(sim, &record, &theory)?;
        for text in &theory.violations {
            telemetry.log_text("events/theory", text, "WARN")?;
        }
        let event = event_text(&record, self.was_held);
        if let Some((text, switched)) = &event {
            telemetry.log_event(&record, text, *switched)?;
            if *switched {
                self.last_switch = Some((record.t, text.clone()));
            }
        } else if record.step == 0 {
            telemetry.log_event(&record, "start", false)?;
        }
        self.was_held = record.decision.held
            || (self.was_held && record.decision.mode == Mode::Dmp && record.usable);
        sim.timings.logging += logging.elapsed();
        self.builder
            .record(&record, event.filter(|(_, s)| *s).map(|(t, _)| t));
        if record.halted {
            let reason = format!(
                "IBVS-only: the features are not usable at t = {:.3} s ({}); the arm was stopped rather than moved blind",
                record.t,
                corners_text(&record)
            );
            telemetry.log_text("events/switch", &reason, "WARN")?;
            self.builder.mark_stopped(reason);
            return Ok((record, true));
        }
        if record.e_p.norm() > sim.scene.limits.max_pose_error || !record.e_p.norm().is_finite() {
            self.builder.mark_diverged();
            return Ok((record, true));
        }
        Ok((record, false))
    }

    /// The summary of what ran, logged and flushed whatever `outcome` was: a failed run leaves
    /// a readable file. The first error (the run's, then the logging's) is returned.
    pub fn finish(
        self,
        sim: &Simulation,
        telemetry: &mut Telemetry,
        outcome: Result<(), RunError>,
    ) -> Result<Summary, RunError> {
        let theory = self.theory_conditions();
        let summary = self.builder.finish(
            &sim.scene.name,
            sim.scene.limits.converged_pose_error,
            theory,
        );
        let logged = telemetry.log_text("events/summary", &summary.to_string(), "INFO");
        let flushed = telemetry.flush();
        outcome
            .and(logged.map_err(RunError::from))
            .and(flushed.map_err(RunError::from))?;
        Ok(summary)
    }
}
