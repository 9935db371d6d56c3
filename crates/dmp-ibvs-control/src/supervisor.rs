//! Algorithm 1: switching between IBVS and the DMP on feature visibility, keeping the
//! average-dwell-time condition (eq:Dwell_time_condition) with the compensation time `t_c`.

use crate::check::{Invalid, check, check_switch_counts, iota_lower_below_upper, positive};
use crate::features::FeatureVector;
use serde::Deserialize;

/// How Algorithm 1 counts switches (the paper's printed algorithm and its reported Experiment 2
/// disagree; see the README).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SupervisorReading {
    /// Algorithm 1 exactly as printed: N_σ = 0 and t_e = 0 at the start.
    AsPrinted,
    /// The initial DMP activation counts as a switch (N_σ starts at 1) and t_e starts at the
    /// first switch; this reproduces the paper's reported 57.08 s in Experiment 2.
    InitialSwitch,
}

/// Algorithm 1's constants.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorSpec {
    /// ῑ per corner (x, y), normalised image coordinates; ι̲ = −ῑ unless `iota_lower` is set.
    pub iota_upper: [f64; 2],
    /// ι̲ per corner (x, y); defaults to −ῑ.
    pub iota_lower: Option<[f64; 2]>,
    /// μ = κ̄ / κ̲ of (eq:Multiple_Lyapunov_Functions).
    pub mu: f64,
    /// Decay rate β̲.
    pub beta: f64,
    /// ε as a fraction of β̲ (paper: 0.01).
    pub epsilon_fraction: f64,
    /// N̄, switches over which the dwell-time condition is enforced.
    pub n_bar: u32,
    /// N_0, the chatter bound.
    pub n_0: u32,
    /// τ_a set directly, seconds; when absent, τ_a = ln μ / (β̲ − ε) as Algorithm 1 computes it.
    pub tau_a: Option<f64>,
    /// How switches are counted.
    pub reading: SupervisorReading,
}

impl Default for SupervisorSpec {
    fn default() -> Self {
        Self {
            iota_upper: [0.85, 0.42],
            iota_lower: None,
            mu: 10.67,
            beta: 0.77,
            epsilon_fraction: 0.01,
            n_bar: 5,
            n_0: 2,
            tau_a: None,
            reading: SupervisorReading::AsPrinted,
        }
    }
}

/// The active subsystem σ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Mode {
    /// σ = d: the DMP of (eq:Combined_DMP_dynamics).
    Dmp,
    /// σ = v: IBVS (eq:IBVS_control).
    Ibvs,
}

impl Mode {
    /// The value logged on `signals/mode`: 0 = DMP, 1 = IBVS.
    pub fn as_signal(self) -> f64 {
        match self {
            Mode::Dmp => 0.0,
            Mode::Ibvs => 1.0,
        }
    }
}

/// What Algorithm 1 decided at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The subsystem to run now.
    pub mode: Mode,
    /// Whether this differs from the previous decision.
    pub switched: bool,
    /// Features were usable but the DMP stays active until `t > t_v + t_c`.
    pub held: bool,
    /// Whether this decision set a new compensation time `t_c`.
    pub compensation_set: bool,
}

/// Algorithm 1's state, named as the paper names it.
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor {
    /// τ_a, the average dwell time, seconds.
    pub tau_a: f64,
    /// N̄.
    pub n_bar: u32,
    /// N_0.
    pub n_0: u32,
    /// t_d: last instant the DMP was active.
    pub t_d: f64,
    /// t_v: last instant IBVS was active.
    pub t_v: f64,
    /// t_e: elapsed time accumulated over the counted switches.
    pub t_e: f64,
    /// t_c: compensation time.
    pub t_c: f64,
    /// N_σ: switches counted since the last reset.
    pub n_sigma: u32,
    /// Which reading of the algorithm runs.
    pub reading: SupervisorReading,
    /// Under [`SupervisorReading::InitialSwitch`]: no switch has happened yet, so the first
    /// interval is not added to t_e.
    before_first_switch: bool,
    mode: Option<Mode>,
}

impl SupervisorSpec {
    /// The first constant out of its range, named by its key (`supervisor.mu`, …): the band
    /// positive with ι̲ below ῑ, μ ≥ 1, 0 < ε < β̲, N_0 ≥ 1 below N̄, τ_a positive when set.
    pub fn check(&self) -> Result<(), Invalid> {
        positive(self.iota_upper[0], "supervisor.iota_upper")?;
        positive(self.iota_upper[1], "supervisor.iota_upper")?;
        if let Some(lower) = self.iota_lower {
            iota_lower_below_upper(lower, self.iota_upper)?;
        }
        check(
            self.mu.is_finite() && self.mu >= 1.0,
            "supervisor.mu",
            format!("μ = κ̄/κ̲ must be at least 1, got {}", self.mu),
        )?;
        positive(self.beta, "supervisor.beta")?;
        check(
            self.epsilon_fraction > 0.0 && self.epsilon_fraction < 1.0,
            "supervisor.epsilon_fraction",
            "ε/β̲ must lie in (0, 1) so that 0 < ε < β̲",
        )?;
        check(self.n_bar >= 1, "supervisor.n_bar", "N̄ must be at least 1")?;
        check_switch_counts(self.n_bar, self.n_0)?;
        match self.tau_a {
            Some(tau_a) => positive(tau_a, "supervisor.tau_a"),
            None => Ok(()),
        }
    }

    /// Whether `e_i` lies within `[ι̲, ῑ]` element-wise (per point x, y): with all points
    /// found, Algorithm 1's "features usable".
    pub fn within_band(&self, e_i: &FeatureVector) -> bool {
        let upper = self.iota_upper;
        let lower = self.iota_lower.unwrap_or([-upper[0], -upper[1]]);
        e_i.iter()
            .enumerate()
            .all(|(k, e)| (lower[k % 2]..=upper[k % 2]).contains(e))
    }
}

/// Why σ switched.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, strum::IntoStaticStr,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum SwitchReason {
    /// DMP → IBVS: all points found and e_i within [ι̲, ῑ].
    FeaturesUsable,
    /// DMP → IBVS: the features were usable while the DMP was held by the average dwell-time
    /// condition, and the compensation time t_c has elapsed.
    CompensationElapsed,
    /// IBVS → DMP: all points found, but e_i left [ι̲, ῑ].
    LeftBand,
    /// IBVS → DMP: not all points found.
    FeaturesLost,
    /// IBVS → DMP: all points found, but the law needs the target's pose (`servo.law` PBVS or
    /// 2½D, or `servo.depth = "estimated"`) and the frame gave none.
    PoseLost,
}

impl SwitchReason {
    /// The subsystem σ switched to.
    pub fn to(self) -> Mode {
        match self {
            SwitchReason::FeaturesUsable | SwitchReason::CompensationElapsed => Mode::Ibvs,
            SwitchReason::LeftBand | SwitchReason::FeaturesLost | SwitchReason::PoseLost => {
                Mode::Dmp
            }
        }
    }
}

/// τ_a as Algorithm 1 computes it: `ln μ / (β̲ − ε)`.
pub fn average_dwell_time(mu: f64, beta: f64, epsilon: f64) -> f64 {
    mu.ln() / (beta - epsilon)
}

impl Supervisor {
    /// Lines 1–5 of Algorithm 1. τ_a is the scene's value when set, else `ln μ / (β̲ − ε)`.
    pub fn new(spec: &SupervisorSpec) -> Self {
        let epsilon = spec.epsilon_fraction * spec.beta;
        Self {
            tau_a: spec
                .tau_a
                .unwrap_or_else(|| average_dwell_time(spec.mu, spec.beta, epsilon)),
            n_bar: spec.n_bar,
            n_0: spec.n_0,
            t_d: 0.0,
            t_v: 0.0,
            t_e: 0.0,
            t_c: 0.0,
            n_sigma: match spec.reading {
                SupervisorReading::AsPrinted => 0,
                SupervisorReading::InitialSwitch => 1,
            },
            reading: spec.reading,
            before_first_switch: true,
            mode: None,
        }
    }

    /// `t_e ← t_e + interval`, except for the interval before the first switch under
    /// [`SupervisorReading::InitialSwitch`] (t_e starts at the first switch there).
    fn accumulate(&mut self, interval: f64) {
        let skip = self.reading == SupervisorReading::InitialSwitch && self.before_first_switch;
        if !skip {
            self.t_e += interval;
        }
        self.before_first_switch = false;
    }

    /// One pass of the `while` loop at time `t`. `usable` is "features match & ι̲ ≤ e_i ≤ ῑ".
    pub fn decide(&mut self, t: f64, usable: bool) -> Decision {
        let mut compensation_set = false;
        let held = usable && t <= self.t_v + self.t_c;
        let mode = if usable && t > self.t_v + self.t_c {
            if self.t_d > self.t_v {
                self.accumulate(self.t_d - self.t_v);
                self.n_sigma = self.n_sigma.saturating_add(1);
                self.t_c = 0.0;
            }
            self.t_v = t;
            Mode::Ibvs
        } else {
            if self.t_v > self.t_d {
                self.n_sigma = self.n_sigma.saturating_add(1);
                self.accumulate(self.t_v - self.t_d);
                if self.n_sigma >= self.n_bar {
                    // (N_σ − N_0) in f64: it cannot wrap whatever the counts
                    // ([`SupervisorSpec::check`] refuses N_0 ≥ N̄ in a scene).
                    let excess = f64::from(self.n_sigma) - f64::from(self.n_0);
                    self.t_c = excess * self.tau_a - self.t_e;
                    self.t_e = 0.0;
                    self.n_sigma = 0;
                    compensation_set = true;
                }
            }
            self.t_d = t;
            Mode::Dmp
        };
        let switched = self.mode.is_some_and(|previous| previous != mode);
        self.mode = Some(mode);
        Decision {
            mode,
            switched,
            held,
            compensation_set,
        }
    }

    /// Compensation time still to run before IBVS may resume: `max(0, t_v + t_c − t)`.
    pub fn compensation_left(&self, t: f64) -> f64 {
        (self.t_v + self.t_c - t).max(0.0)
    }
}

#[cfg(test)]
mod tests;
