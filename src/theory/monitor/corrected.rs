//! The corrected Theorem 1 on a run (`docs/theorem1.md`): V_c at every step with the marker in
//! front, its derivative measured over one control step against (eq:Vc_dot_ub) at each IBVS
//! sample, the envelope (eq:Vc_error_bound) over each IBVS interval, and μ between V_c and V_d.

use super::{Start, Worst};
use crate::closed_loop::StepRecord;
use dmp_ibvs_control::features::FeatureVector;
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
    /// (V̇_c − bound)/scale, the worst so far (−∞ before a sample).
    pub worst: Option<f64>,
    /// When, and the two numbers.
    pub t: f64,
    pub measured: f64,
    pub bound: f64,
    /// Samples compared.
    pub samples: u64,
}

impl Excess {
    /// Take a measured derivative, its bound and the bound's scale; true when over.
    fn observe(&mut self, measured: f64, bound: f64, scale: f64, t: f64) -> bool {
        let excess = (measured - bound) / scale.max(measured.abs()).max(f64::MIN_POSITIVE);
        self.samples += 1;
        if self.worst.is_none_or(|w| !(excess <= w)) {
            (self.worst, self.t, self.measured, self.bound) = (Some(excess), t, measured, bound);
        }
        !(excess <= DERIVATIVE_TOLERANCE)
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
    depths: [f64; 4],
    xi: Vector6<f64>,
    xi_dot: Vector6<f64>,
    x_norm: f64,
}

/// A completed IBVS sample, kept for the tail.
#[derive(Debug, Clone, Copy)]
struct Sampled {
    step: u64,
    t: f64,
    v: f64,
    measures: Measures,
}

/// The corrected Theorem 1 on the run's tail: from the earliest IBVS sample whose successors'
/// constants give λ_c > 0, the region the rest of the run stays in.
#[derive(Debug, Clone)]
pub(super) struct Tail {
    /// The tail's first sample, seconds.
    pub t: f64,
    /// The constants over the tail.
    pub constants: CorrectedConstants,
    /// V_c against the tail constants' envelope, from each IBVS interval's start in the tail.
    pub envelope: Worst,
    /// That envelope at each tail sample: (step, sim time, bound).
    pub bounds: Vec<(i64, f64, f64)>,
}

/// The corrected theorem's state along a run.
#[derive(Debug, Clone)]
pub(super) struct CorrectedCheck {
    ibvs: Ibvs,
    pub constants: CorrectedConstants,
    /// λ_c at s* (A = I, no feature motion): what the gains alone give.
    pub at_goal: f64,
    pending: Option<Pending>,
    start: Option<Start>,
    pub derivative: Excess,
    pub envelope: Worst,
    pub mu: MeasuredMu,
    history: Vec<Sampled>,
}

/// A violation the step found: which check, and its text.
pub(super) enum Found {
    Derivative(String),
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
            history: Vec::new(),
        }
    }

    /// The corrected theorem on the run's tail, if any tail has λ_c > 0. λ_c only falls as
    /// samples join (its constants are extremes), so the tail is found walking back from the end.
    pub fn tail(&self) -> Option<Tail> {
        let mut constants = CorrectedConstants::new(self.constants.lyapunov);
        let mut first = None;
        for (i, sampled) in self.history.iter().enumerate().rev() {
            constants.observe(&sampled.measures);
            if !(constants.lambda_c > 0.0) {
                break;
            }
            first = Some((i, constants.clone()));
        }
        let (first, constants) = first?;
        let mut envelope = Worst::default();
        let mut bounds = Vec::with_capacity(self.history.len() - first);
        let mut start: Option<(u64, Start)> = None;
        for s in &self.history[first..] {
            let begins = start.is_none_or(|(step, _)| step + 1 != s.step);
            let interval = match start {
                Some((_, interval)) if !begins => interval,
                _ => Start { t: s.t, v: s.v },
            };
            start = Some((s.step, interval));
            if let Some(bound) = constants.envelope(interval.v, s.t - interval.t) {
                envelope.observe(s.v, bound, s.t);
                bounds.push((s.step as i64, s.t, bound));
            }
        }
        Some(Tail {
            t: self.history[first].t,
            constants,
            envelope,
            bounds,
        })
    }

    /// Take a step whose true features are in front of the camera; `v_d` of the same state.
    pub fn observe(&mut self, r: &StepRecord, v_d: f64, found: &mut Vec<Found>) -> CorrectedValues {
        let c = &r.control;
        let rotation = &r.goal_from_camera.rotation;
        let xi = twist::camera_twist(rotation, &Vector6::from_column_slice(&c.x.as_slice()[6..]));
        let xi_dot = twist::camera_acceleration_from_goal(rotation, &xi, &c.accel);
        let (instant, _) =
            corrected::instant(&self.ibvs, &r.truth.s, &r.truth.depths, &xi, &xi_dot, None);
        let lyapunov = self.constants.lyapunov;
        let v_c = lyapunov.value(&instant.w, &instant.xi);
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
        let start = *self.start.get_or_insert(Start { t: r.t, v: v_c });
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
        let (instant, e_i_norm) = corrected::instant(
            &self.ibvs,
            &p.s,
            &p.depths,
            &p.xi,
            &p.xi_dot,
            Some(&e_i_rate),
        );
        let measures = Measures::of(&CorrectedSample {
            instant,
            e_i_norm,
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
        let (bound, scale) = (
            lyapunov.derivative_bound(&instant),
            lyapunov.largest_term(&instant),
        );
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
