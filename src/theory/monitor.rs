//! The tap: one step's record in, the theory's values and any new violation out.

use super::{ConditionKey, TailBound};
use crate::closed_loop::StepRecord;
use dmp_ibvs_control::controller::{Controller, SwitchedController};
use dmp_ibvs_control::dmp::Weights;
use dmp_ibvs_control::features::FeatureVector;
use dmp_ibvs_control::state::{self, DmpGainCheck};
use dmp_ibvs_control::supervisor::{Mode, SupervisorSpec};
use dmp_ibvs_control::theory::dmp_bound::DmpConstants;
use dmp_ibvs_control::theory::ibvs_bound::{IbvsSample, IbvsTheory};
use dmp_ibvs_control::theory::switched::{DwellTime, MeasuredMu};
use nalgebra::{SMatrix, Vector6};

mod conditions;
mod corrected;
mod corrected_conditions;
mod shared_log;
mod tail;

pub use corrected::CorrectedValues;
use corrected::{CorrectedCheck, Found};

/// A measured value is over its bound when it exceeds it by more than this fraction (the
/// arithmetic of the bound itself).
const BOUND_TOLERANCE: f64 = 1e-9;

/// What the theory says at one step, for telemetry.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    /// V_d(x) = xᵀP_d x of the common state (whichever subsystem runs).
    pub v_d: f64,
    /// V_v of the true ρ = [e_i; ė_i] with L̂⁺ at the measured features (all four corners found).
    pub v_v: Option<f64>,
    /// The envelope of (eq:Vd_soln) (DMP active).
    pub v_d_bound: Option<f64>,
    /// The envelope of (eq:IBVS_error_bound) (IBVS active, premise true).
    pub v_v_bound: Option<f64>,
    /// ‖ΘᵀΨ‖ and Assumption 4's bound Θ̄Ψ̄e^{−α̲(t−t₀)} (DMP active).
    pub forcing: Option<[f64; 2]>,
    /// ‖χ‖ = ‖ė_i − ė̂_i‖ (IBVS active).
    pub chi: Option<f64>,
    /// χ̄ so far.
    pub chi_bar: Option<f64>,
    /// λ_v of (eq:IBVS_gain_cond) at this step's features (IBVS active).
    pub lambda_v: Option<f64>,
    /// μ measured so far.
    pub mu: Option<f64>,
    /// Algorithm 1's μ (`supervisor.mu`), the bound μ measured is held to.
    pub mu_bound: f64,
    /// N_σ(t, 0), the switches so far.
    pub n_sigma: usize,
    /// N_0 + t/τ_a.
    pub n_sigma_bound: f64,
    /// The corrected Theorem 1's values (`docs/theorem1.md`).
    pub corrected: CorrectedValues,
    /// Violations that began at this step, as text naming the equation and the numbers.
    pub violations: Vec<String>,
}

/// An interval of one subsystem and where its bound started.
#[derive(Debug, Clone, Copy)]
struct Start {
    t: f64,
    v: f64,
}

/// The largest ratio of a measured value to its bound, and when.
#[derive(Debug, Clone, Copy, Default)]
struct Worst {
    ratio: f64,
    t: f64,
    samples: u64,
}

impl Worst {
    /// Take a value and its bound; true when the value is over it or either is NaN.
    fn observe(&mut self, value: f64, bound: f64, t: f64) -> bool {
        let ratio = match (value <= 0.0, bound > 0.0) {
            _ if value.is_nan() || bound.is_nan() => f64::NAN,
            (_, true) => value / bound,
            (true, false) => 0.0,
            (false, false) => f64::INFINITY,
        };
        self.samples += 1;
        // A NaN, once seen, stays the worst.
        let worse = self.samples == 1 || ratio.is_nan() || ratio > self.ratio;
        if worse && !self.ratio.is_nan() {
            self.ratio = ratio;
            self.t = t;
        }
        ratio.is_nan() || ratio > 1.0 + BOUND_TOLERANCE
    }

    /// Whether every value stayed within its bound.
    fn held(&self) -> bool {
        self.ratio <= 1.0 + BOUND_TOLERANCE
    }
}

/// Checks Theorems 1–3 on a run, step by step.
#[derive(Debug, Clone)]
pub struct Monitor {
    weights: Weights,
    dmp_gain: DmpGainCheck,
    /// The constants of the DMP interval running, whose forcing term is scaled by `dmp_scale`.
    dmp: DmpConstants,
    /// The forcing scale `dmp` was computed for.
    dmp_scale: Vector6<f64>,
    /// ε₂ of P_d, for the rescaled constants.
    epsilon_2: f64,
    p_d: SMatrix<f64, 12, 12>,
    ibvs_theory: IbvsTheory,
    supervisor: SupervisorSpec,
    control_dt: f64,
    previous_truth: Option<(f64, FeatureVector)>,
    dmp_start: Option<Start>,
    ibvs_start: Option<Start>,
    v_d: Worst,
    forcing: Worst,
    v_v: Worst,
    mu: MeasuredMu,
    dwell: DwellTime,
    n_0: u32,
    x_norm: f64,
    failing: Vec<ConditionKey>,
    corrected: CorrectedCheck,
    /// δ₁ as the run defines it: the largest ‖x‖ at an IBVS sample (Condition I holds with it).
    delta_1: f64,
    /// δ₂ as the run defines it: the smallest ‖x‖ at a step the DMP kept (Condition II holds
    /// with it).
    delta_2: f64,
    /// σ at the last step.
    last_mode: Option<Mode>,
    /// Whether the switched system runs (a baseline runs one subsystem).
    switched: bool,
}

impl Monitor {
    /// The constants of `controller` stepped every `control_dt` seconds; nothing observed yet.
    pub fn new(controller: &SwitchedController, control_dt: f64) -> Self {
        let params = controller.params();
        let weights = controller.weights();
        let epsilon_2 = params.epsilon_2;
        let dmp = DmpConstants::new(weights, epsilon_2);
        Self {
            weights: weights.clone(),
            dmp_gain: DmpGainCheck::new(&weights.gains, epsilon_2),
            dmp,
            dmp_scale: Vector6::repeat(1.0),
            epsilon_2,
            p_d: state::dmp_lyapunov_matrix(&weights.gains, epsilon_2),
            ibvs_theory: IbvsTheory::new(controller.ibvs()),
            supervisor: params.supervisor.clone(),
            control_dt,
            previous_truth: None,
            dmp_start: None,
            ibvs_start: None,
            v_d: Worst::default(),
            forcing: Worst::default(),
            v_v: Worst::default(),
            mu: MeasuredMu::default(),
            dwell: DwellTime::new(controller.supervisor().tau_a),
            n_0: controller.supervisor().n_0,
            x_norm: f64::NAN,
            failing: Vec::new(),
            corrected: CorrectedCheck::new(controller.ibvs()),
            delta_1: 0.0,
            delta_2: f64::INFINITY,
            last_mode: None,
            switched: params.controller == Controller::Switched,
        }
    }

    /// After a gain changed: the constants anew, and every check starts again from here (the
    /// switches so far still count towards the dwell time).
    pub fn retune(&mut self, controller: &SwitchedController, control_dt: f64) {
        let mut dwell = self.dwell.clone();
        *self = Self::new(controller, control_dt);
        dwell.set_tau_a(self.dwell.tau_a());
        self.dwell = dwell;
    }

    /// What the premises say before the first step: the constants, and a WARN for each
    /// premise that is false from the start.
    pub fn start_messages(&self) -> Vec<(String, bool)> {
        let d = &self.dmp;
        let g = &self.ibvs_theory.constants.at_goal;
        let mut out = vec![(
            format!(
                "(eq:Vd_soln) constants: λ_d = {:.4}, γ̲_d = {:.4}, γ̄_d = {:.4}, Θ̄ = {:.4}, Ψ̄ = {:.4}, α̲ = {:.4}/s, β₂ = {:.3e}/s, ϖ = {:.3e}, c̲₃ = {:.3e}/s, ϱ̄ = {:.3e}",
                d.lambda_d,
                d.gamma_d_lower,
                d.gamma_d_upper,
                d.theta_bar,
                d.psi_bar,
                d.alpha_lower,
                d.beta_2,
                d.varpi,
                d.c_3,
                d.varrho_bar
            ),
            d.premises_hold(),
        )];
        if g.lambda_v <= 0.0 {
            out.push((
                format!(
                    "(eq:IBVS_gain_cond) premise false at s*: λ_v = {:.4} ≤ 0, so β₁ = λ_v m̲/4 ≤ 0: (eq:IBVS_error_bound) and (eq:Switched-bound) promise nothing on this run",
                    g.lambda_v
                ),
                false,
            ));
        }
        let (beta, epsilon) = self.decay_rates();
        if beta > d.c_3 {
            out.push((
                format!(
                    "Theorem 3 premise false: β̲ = {beta} > c̲₃ = {:.3e}/s (and ε = {epsilon:.4}): the supervisor's decay rate is faster than the DMP's bound decays",
                    d.c_3
                ),
                false,
            ));
        }
        out
    }

    pub(super) fn decay_rates(&self) -> (f64, f64) {
        let beta = self.supervisor.beta;
        (beta, self.supervisor.epsilon_fraction * beta)
    }

    /// The corrected Theorem 1's envelope over the run's tail (`corrected_tail`), per IBVS
    /// sample there; empty without a tail.
    pub fn corrected_tail_envelope(&self) -> Vec<TailBound> {
        self.corrected.tail_bounds()
    }

    /// Take one step's record.
    pub fn observe(&mut self, r: &StepRecord) -> Sample {
        let t = r.t;
        let c = &r.control;
        self.x_norm = c.x.norm();
        self.last_mode = Some(c.mode);
        match c.mode {
            Mode::Ibvs => self.delta_1 = self.delta_1.max(self.x_norm),
            Mode::Dmp => self.delta_2 = self.delta_2.min(self.x_norm),
        }
        self.dwell.set_tau_a(c.counters.tau_a);
        self.n_0 = c.counters.n_0;
        if c.switch.is_some() {
            self.dwell.push(t);
        }
        let mut sample = Sample {
            v_d: state::dmp_lyapunov(&self.p_d, &c.x),
            n_sigma: self.dwell.count(),
            n_sigma_bound: f64::from(self.n_0) + t / self.dwell.tau_a(),
            ..Sample::default()
        };
        let mut failing = Vec::new();
        self.observe_dmp(r, &mut sample, &mut failing);
        self.observe_ibvs(r, &mut sample, &mut failing);
        sample.mu = self.mu.mu;
        sample.mu_bound = self.supervisor.mu;
        let dwell = self.dwell.worst;
        if dwell.excess > f64::from(self.n_0) {
            failing.push((
                ConditionKey::DwellTimeCondition,
                format!(
                    "(eq:Dwell_time_condition) fails: {} switches in [{:.3}, {:.3}] s, N_σ − (t − t̲)/τ_a = {:.3} > N_0 = {} (τ_a = {:.3} s)",
                    dwell.switches,
                    dwell.window[0],
                    dwell.window[1],
                    dwell.excess,
                    self.n_0,
                    self.dwell.tau_a()
                ),
            ));
        }
        if let Some(mu) = self.mu.mu
            && mu > self.supervisor.mu
        {
            failing.push((
                ConditionKey::MultipleLyapunov,
                format!(
                    "(eq:Multiple_Lyapunov_Functions) fails with Algorithm 1's μ = {}: V_v/V_d or V_d/V_v reached {mu:.4}",
                    self.supervisor.mu
                ),
            ));
        }
        for (key, text) in failing.iter() {
            if !self.failing.contains(key) {
                sample.violations.push(format!("t = {t:.3} s: {text}"));
            }
        }
        self.failing = failing.into_iter().map(|(key, _)| key).collect();
        sample
    }

    /// (eq:Vd_soln) and Assumption 4 at a DMP sample.
    fn observe_dmp(
        &mut self,
        r: &StepRecord,
        sample: &mut Sample,
        failing: &mut Vec<(ConditionKey, String)>,
    ) {
        let (Mode::Dmp, Some(v_d)) = (r.control.mode, r.control.v_d) else {
            self.dmp_start = None;
            return;
        };
        if self.dmp_start.is_none() && r.control.forcing_scale != self.dmp_scale {
            self.dmp_scale = r.control.forcing_scale;
            self.dmp = self
                .dmp
                .scaled(&self.weights, &self.dmp_scale, self.epsilon_2);
        }
        let start = *self.dmp_start.get_or_insert(Start { t: r.t, v: v_d });
        let elapsed = r.t - start.t;
        let bound = self.dmp.envelope(start.v, elapsed);
        sample.v_d_bound = Some(bound);
        if self.dmp.premises_hold() && self.v_d.observe(v_d, bound, r.t) {
            failing.push((
                ConditionKey::VdSoln,
                format!(
                    "(eq:Vd_soln) fails: V_d = {v_d:.4e} above its envelope {bound:.4e}, {elapsed:.3} s into the DMP interval from {:.3} s",
                    start.t
                ),
            ));
        }
        // The record's phase is the one after this step's advance.
        let phase = r.control.phase;
        let forcing = self
            .weights
            .forcing(phase.z_p, phase.z_o)
            .component_mul(&r.control.forcing_scale)
            .norm();
        let forcing_bound = self.dmp.forcing_bound(elapsed + self.control_dt);
        sample.forcing = Some([forcing, forcing_bound]);
        if self.forcing.observe(forcing, forcing_bound, r.t) {
            failing.push((
                ConditionKey::Assumption4,
                format!(
                    "Assumption 4 fails: ‖ΘᵀΨ‖ = {forcing:.4e} above Θ̄Ψ̄e^(−α̲(t−t₀)) = {forcing_bound:.4e}"
                ),
            ));
        }
    }

    /// χ, λ_v, (eq:IBVS_error_bound) and μ's V_v.
    fn observe_ibvs(
        &mut self,
        r: &StepRecord,
        sample: &mut Sample,
        failing: &mut Vec<(ConditionKey, String)>,
    ) {
        let truth = &r.truth;
        let in_front = truth.depths.iter().all(|z| *z > 0.0);
        let previous = self.previous_truth.take();
        if !in_front {
            self.ibvs_start = None;
            return;
        }
        let mut found = Vec::new();
        sample.corrected = self.corrected.observe(r, sample.v_d, &mut found);
        for f in found {
            failing.push(match f {
                Found::Derivative(text) => (ConditionKey::CorrectedDerivative, text),
                Found::Envelope(text) => (ConditionKey::CorrectedErrorBound, text),
            });
        }
        self.previous_truth = Some((r.t, truth.s));
        // ė_i of the plant: the backward difference of the true features over one control
        // step (it lags by half a step, 4 ms at 120 Hz).
        let Some((t_before, s_before)) = previous.filter(|(t_before, _)| r.t > *t_before) else {
            return;
        };
        let e_i_rate = (truth.s - s_before) / (r.t - t_before);
        let c = &r.control;
        let (Some(_), Some(estimate)) = (c.e_i, c.e_i_rate) else {
            self.ibvs_start = None;
            return;
        };
        let s = &r.measurement.s;
        let v_v = if c.mode == Mode::Ibvs {
            let seen = self.ibvs_theory.observe(&IbvsSample {
                s,
                s_true: &truth.s,
                depths: &truth.depths,
                e_i_rate: &e_i_rate,
                e_i_rate_estimate: &estimate,
                x: &c.x,
            });
            let v_v = seen.v_v;
            if seen.lhat_plus_l_min.is_nan() || seen.lhat_plus_l_min <= 0.0 {
                failing.push((
                    ConditionKey::Assumption3,
                    format!(
                        "Assumption 3 fails: sym{{L̂⁺L_i}} is not positive definite, smallest eigenvalue {:.4}",
                        seen.lhat_plus_l_min
                    ),
                ));
            }
            if !seen.chi.is_finite() {
                failing.push((
                    ConditionKey::Assumption1,
                    format!("Assumption 1 fails: ‖χ‖ = {}", seen.chi),
                ));
            }
            sample.chi = Some(seen.chi);
            sample.chi_bar = self.ibvs_theory.constants.chi_bar;
            sample.lambda_v = Some(seen.lambda_v);
            // The envelope with the constants as estimated so far (they only grow looser).
            let start = *self.ibvs_start.get_or_insert(Start { t: r.t, v: v_v });
            sample.v_v_bound = self.ibvs_theory.envelope(start.v, r.t - start.t);
            if let Some(bound) = sample.v_v_bound
                && self.v_v.observe(v_v, bound, r.t)
            {
                failing.push((
                    ConditionKey::IbvsErrorBound,
                    format!("(eq:IBVS_error_bound) fails: V_v = {v_v:.4e} above {bound:.4e}"),
                ));
            }
            v_v
        } else {
            self.ibvs_start = None;
            self.ibvs_theory.lyapunov(s, &truth.s, &e_i_rate)
        };
        sample.v_v = Some(v_v);
        if c.usable {
            self.mu.observe(sample.v_d, v_v);
        }
    }
}
