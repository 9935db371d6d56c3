//! The corrected Theorem 1 on a run (`docs/theorem1.md`): V_c at every step with the marker in
//! front, its derivative measured over one control step against (eq:Vc_dot_ub) at each IBVS
//! sample, the envelope (eq:Vc_error_bound) over each IBVS interval, and μ between V_c and V_d.

use super::tail::Sampled;
use super::{Start, Worst};
use crate::closed_loop::StepRecord;
use dmp_ibvs_control::features::{FeatureVector, POINTS};
use dmp_ibvs_control::ibvs::Ibvs;
use dmp_ibvs_control::supervisor::Mode;
use dmp_ibvs_control::theory::corrected::{self, CorrectedConstants, CorrectedSample, Measures};
use dmp_ibvs_control::theory::switched::MeasuredMu;
use dmp_ibvs_control::twist;
use nalgebra::Vector6;

/// How far the measured V̇_c may exceed (eq:Vc_dot_ub), as a fraction of the larger of |V̇_c|
/// and the bound's largest term: the difference over one control step is V̇_c at the step's
/// middle, the bound is of its start.
pub(super) const DERIVATIVE_TOLERANCE: f64 = 0.05;

/// What the corrected theorem says at one step, for telemetry.
#[derive(Debug, Clone, Copy, Default)]
pub struct CorrectedValues {
    /// V_c of (eq:Vc), of the true state (the marker in front).
    pub v_c: Option<f64>,
    /// V̇_c measured: the difference of V_c over the control step that ended here, after an IBVS
    /// sample.
    pub v_c_dot: Option<f64>,
    /// (eq:Vc_dot_ub) at that IBVS sample, the bound `v_c_dot` is held to.
    pub v_c_dot_bound: Option<f64>,
    /// The envelope (eq:Vc_error_bound) (IBVS active, λ_c > 0).
    pub v_c_bound: Option<f64>,
    /// λ_c of (eq:Vc_gain_cond) with the constants so far (IBVS active).
    pub lambda_c: Option<f64>,
}

/// The largest excess of a measured derivative over its bound.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Excess {
    /// (V̇_c − bound)/scale, the worst so far (none before a sample).
    pub worst: Option<f64>,
    /// When the worst was, seconds.
    pub t: f64,
    /// V̇_c measured there.
    pub measured: f64,
    /// Its bound there.
    pub bound: f64,
    /// Samples compared.
    pub samples: u64,
}

impl Excess {
    /// Take a measured derivative, its bound and the bound's scale; true when over.
    fn observe(&mut self, measured: f64, bound: f64, scale: f64, t: f64) -> bool {
        let excess = (measured - bound) / scale.max(measured.abs()).max(f64::MIN_POSITIVE);
        self.samples += 1;
        if self.worst.is_none_or(|w| excess > w || excess.is_nan()) {
            (self.worst, self.t, self.measured, self.bound) = (Some(excess), t, measured, bound);
        }
        excess > DERIVATIVE_TOLERANCE || excess.is_nan()
    }

    /// Whether every sample stayed within the bound's tolerance.
    pub fn held(&self) -> bool {
        self.worst.is_none_or(|w| w <= DERIVATIVE_TOLERANCE)
    }
}

/// An IBVS sample, completed at the next step: the plant's ν and the difference of V_c need the
/// features there.
#[derive(Debug, Clone, Copy)]
struct Pending {
    step: u64,
    t: f64,
    v: f64,
    s: FeatureVector,
    depths: [f64; POINTS],
    xi: Vector6<f64>,
    xi_dot: Vector6<f64>,
    x_norm: f64,
}

/// The corrected theorem's state along a run.
#[derive(Debug, Clone)]
pub(super) struct CorrectedCheck {
    ibvs: Ibvs,
    /// The constants over every IBVS sample so far.
    pub constants: CorrectedConstants,
    /// λ_c at s* (A = I, no feature motion): what the gains alone give.
    pub at_goal: f64,
    pending: Option<Pending>,
    start: Option<Start>,
    /// V̇_c measured against (eq:Vc_dot_ub).
    pub derivative: Excess,
    /// V_c against (eq:Vc_error_bound) with the constants so far.
    pub envelope: Worst,
    /// μ between V_c and V_d where the features are usable.
    pub mu: MeasuredMu,
    /// Every completed IBVS sample, for the tail.
    pub history: super::shared_log::SharedLog<Sampled>,
    /// The largest V_c at the start of an IBVS interval (0 before one).
    pub start_v_max: f64,
}

/// A violation the step found: which check, and its text.
pub(super) enum Found {
    /// (eq:Vc_dot_ub).
    Derivative(String),
    /// (eq:Vc_error_bound).
    Envelope(String),
}

impl CorrectedCheck {
    /// For the law `ibvs`; nothing observed yet.
    pub fn new(ibvs: &Ibvs) -> Self {
        let lyapunov = ibvs.corrected();
        Self {
            ibvs: ibvs.clone(),
            constants: CorrectedConstants::new(lyapunov),
            at_goal: lyapunov.lambda_c(1.0, 0.0, 0.0),
            pending: None,
            start: None,
            derivative: Excess::default(),
            envelope: Worst::default(),
            mu: MeasuredMu::default(),
            history: Default::default(),
            start_v_max: 0.0,
        }
    }

    /// Take a step whose true features are in front of the camera; `v_d` of the same state.
    pub fn observe(&mut self, r: &StepRecord, v_d: f64, found: &mut Vec<Found>) -> CorrectedValues {
        let c = &r.control;
        let rotation = &r.goal_from_camera.rotation;
        let xi = twist::camera_twist(rotation, &Vector6::from_column_slice(&c.x.as_slice()[6..]));
        let xi_dot = twist::camera_acceleration_from_goal(rotation, &xi, &c.accel);
        let lyapunov = self.constants.lyapunov;
        let v_c = lyapunov.value(&corrected::twist_error(&self.ibvs, &r.truth.s), &xi);
        let mut out = CorrectedValues {
            v_c: Some(v_c),
            ..CorrectedValues::default()
        };
        if let Some(p) = self
            .pending
            .take()
            .filter(|p| p.step + 1 == r.step && r.t > p.t)
        {
            self.complete(&p, r, v_c, &mut out, found);
        }
        if c.usable && v_d > 0.0 {
            self.mu.observe(v_d, v_c);
        }
        if c.mode != Mode::Ibvs || c.e_i.is_none() {
            self.start = None;
            return out;
        }
        self.pending = Some(Pending {
            step: r.step,
            t: r.t,
            v: v_c,
            s: r.truth.s,
            depths: r.truth.depths,
            xi,
            xi_dot,
            x_norm: c.x.norm(),
        });
        let start = *self.start.get_or_insert_with(|| {
            self.start_v_max = self.start_v_max.max(v_c);
            Start { t: r.t, v: v_c }
        });
        out.v_c_bound = self.constants.envelope(start.v, r.t - start.t);
        if let Some(bound) = out.v_c_bound
            && self.envelope.observe(v_c, bound, r.t)
        {
            found.push(Found::Envelope(format!(
                "(eq:Vc_error_bound) fails: V_c = {v_c:.4e} above {bound:.4e}, {:.3} s into the IBVS interval from {:.3} s",
                r.t - start.t,
                start.t
            )));
        }
        out.lambda_c = Some(self.constants.lambda_c);
        out
    }

    /// The IBVS sample `p` with the features one step later: ν over the step, the sample's
    /// constants, and V̇_c measured against (eq:Vc_dot_ub) at `p`.
    fn complete(
        &mut self,
        p: &Pending,
        r: &StepRecord,
        v_c: f64,
        out: &mut CorrectedValues,
        found: &mut Vec<Found>,
    ) {
        let dt = r.t - p.t;
        let e_i_rate = (r.truth.s - p.s) / dt;
        let state = corrected::loop_state(
            &self.ibvs,
            &p.s,
            &p.depths,
            &p.xi,
            &p.xi_dot,
            Some(&e_i_rate),
        );
        let measures = Measures::of(&CorrectedSample {
            state,
            e_i_norm: (p.s - self.ibvs.s_star).norm(),
            x_norm: p.x_norm,
        });
        self.constants.observe(&measures);
        self.history.push(Sampled {
            step: p.step,
            t: p.t,
            v: p.v,
            measures,
        });
        let lyapunov = self.constants.lyapunov;
        let terms = lyapunov.bound_terms(&state);
        let bound: f64 = terms.iter().sum();
        let scale = terms.iter().fold(0.0, |m: f64, t| m.max(t.abs()));
        let measured = (v_c - p.v) / dt;
        out.v_c_dot = Some(measured);
        out.v_c_dot_bound = Some(bound);
        if self.derivative.observe(measured, bound, scale, r.t) {
            found.push(Found::Derivative(format!(
                "(eq:Vc_dot_ub) fails: V̇_c = {measured:.4e} measured over [{:.3}, {:.3}] s, above its bound {bound:.4e} by more than {DERIVATIVE_TOLERANCE} × {scale:.4e}",
                p.t, r.t
            )));
        }
    }
}
