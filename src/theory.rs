//! The paper's theorems checked on a run, a tap beside telemetry that never steers the loop.
//!
//! From every step's record it computes what Theorems 1–3 define, from the run's own
//! quantities: the DMP's constants and the envelope of (eq:Vd_soln) from each DMP interval's
//! start ([`dmp_bound`]); χ = ė_i − ė̂_i, λ_v along the run and the envelope of
//! (eq:IBVS_error_bound) when its premise holds ([`ibvs_bound`]); μ as measured, the average
//! dwell time over every window and (eq:Switched-bound) ([`switched`]). [`Monitor::conditions`]
//! says which held, which failed and which had a false premise, each with its number.

pub mod dmp_bound;
pub mod ibvs_bound;
mod monitor;
pub mod switched;

pub use monitor::{Monitor, Sample};

/// What a run says about one condition of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// It held at every sample it applies to.
    Holds,
    /// It failed somewhere (its detail says where and by how much).
    Fails,
    /// Its premise was false or nothing it applies to happened: it promises nothing here.
    NotApplicable,
}

impl Verdict {
    /// `holds`, `fails` or `n/a`, as tables show it.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "fails",
            Verdict::NotApplicable => "n/a",
        }
    }
}

/// One condition of the paper on one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Condition {
    /// A short stable key (a column of a sweep's `runs.csv`).
    pub key: &'static str,
    /// The paper's label (`eq:Vd_soln`, `Assumption 1`, …).
    pub label: &'static str,
    /// Whether it held.
    pub verdict: Verdict,
    /// The number it turns on (a ratio to its bound, λ_v, μ, …), if any.
    pub value: Option<f64>,
    /// What was compared, with the numbers.
    pub detail: String,
}

/// A condition's CSV cell: `holds:<number>`, `fails:<number>`, `n/a`, or the verdict alone
/// when it has no number.
pub fn csv_cell(verdict: Verdict, value: Option<f64>) -> String {
    match value {
        Some(v) if verdict != Verdict::NotApplicable => format!("{}:{v}", verdict.as_str()),
        _ => verdict.as_str().to_owned(),
    }
}

/// The keys of [`Monitor::conditions`], in its order.
pub const CONDITION_KEYS: [&str; 12] = [
    "dmp_gain_cond",
    "assumption_4",
    "vd_soln",
    "ibvs_gain_cond",
    "assumption_1",
    "assumption_3",
    "ibvs_error_bound",
    "multiple_lyapunov",
    "dwell_time_condition",
    "time_cond",
    "decay_rates",
    "switched_bound",
];

/// The larger of two values, NaN if either is: a NaN stays visible in a supremum.
fn max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The smaller of two values, NaN if either is.
fn min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}
