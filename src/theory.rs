//! The paper's theorems checked on a run, a tap beside telemetry that never steers the loop.
//!
//! From every step's record it computes what Theorems 1–3 define, from the run's own
//! quantities, with the bounds of the control crate ([`dmp_ibvs_control::theory`]): the DMP's
//! constants and the envelope of (eq:Vd_soln) from each DMP interval's start; χ = ė_i − ė̂_i,
//! λ_v along the run and the envelope of (eq:IBVS_error_bound) when its premise holds; μ as
//! measured, the average dwell time over every window and (eq:Switched-bound); and beside them
//! the corrected Theorem 1 (`docs/theorem1.md`) carried through Theorem 3.
//! [`Monitor::conditions`] says which held, which failed and which had a false premise, each
//! with its number.

mod monitor;

pub use monitor::{CorrectedValues, Monitor, Sample};

use std::fmt;

/// The corrected Theorem 1's envelope at one IBVS sample of a run's tail (`corrected_tail`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TailBound {
    /// The sample's control step.
    pub step: u64,
    /// Its simulated time, seconds.
    pub t: f64,
    /// The envelope (eq:Vc_error_bound) there.
    pub bound: f64,
}

/// What a run says about one condition of the paper.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    serde::Serialize,
    strum::Display,
    strum::EnumString,
    strum::IntoStaticStr,
)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// It held at every sample it applies to.
    #[strum(serialize = "holds")]
    Holds,
    /// It failed somewhere (its detail says where and by how much).
    #[strum(serialize = "fails")]
    Fails,
    /// Its premise was false or nothing it applies to happened: it promises nothing here.
    #[strum(serialize = "n/a")]
    NotApplicable,
}

impl Verdict {
    /// Holds or fails.
    pub fn of(holds: bool) -> Self {
        if holds {
            Verdict::Holds
        } else {
            Verdict::Fails
        }
    }
}

/// The conditions of the paper a run is checked against, in the order the tables list them.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    serde::Serialize,
    strum::Display,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::EnumIter,
    strum::EnumCount,
)]
#[serde(rename_all = "snake_case")]
#[strum(serialize_all = "snake_case")]
pub enum ConditionKey {
    /// (eq:DMP_gain_cond).
    DmpGainCond,
    /// Assumption 4: the forcing term's bound.
    #[strum(serialize = "assumption_4")]
    #[serde(rename = "assumption_4")]
    Assumption4,
    /// (eq:Vd_soln): V_d under its envelope.
    VdSoln,
    /// (eq:IBVS_gain_cond): λ_v > 0.
    IbvsGainCond,
    /// Assumption 1: χ bounded.
    #[strum(serialize = "assumption_1")]
    #[serde(rename = "assumption_1")]
    Assumption1,
    /// Assumption 3: sym{L̂⁺L_i} > 0.
    #[strum(serialize = "assumption_3")]
    #[serde(rename = "assumption_3")]
    Assumption3,
    /// (eq:IBVS_error_bound): V_v under its envelope.
    IbvsErrorBound,
    /// (eq:Multiple_Lyapunov_Functions): μ.
    MultipleLyapunov,
    /// (eq:Dwell_time_condition) over every window.
    DwellTimeCondition,
    /// (eq:time_cond): τ_a long enough.
    TimeCond,
    /// Theorem 3's decay rates.
    DecayRates,
    /// (eq:Switched-bound).
    SwitchedBound,
    /// (eq:time_cond) with the paper's μ = κ̄/κ̲.
    TimeCondKappa,
    /// (eq:Condition2), with δ₁ and δ₂ as the run defines them.
    #[strum(serialize = "condition_2")]
    #[serde(rename = "condition_2")]
    Condition2,
    /// Theorem 1's ultimate bound on ‖x‖.
    #[strum(serialize = "theorem_1_ultimate_bound")]
    #[serde(rename = "theorem_1_ultimate_bound")]
    Theorem1UltimateBound,
    /// The region where (eq:Vp_dot_ub2) is valid.
    #[strum(serialize = "vp_dot_ub2_region")]
    #[serde(rename = "vp_dot_ub2_region")]
    VpDotUb2Region,
    /// The corrected gain condition (eq:Vc_gain_cond): λ_c > 0 (`docs/theorem1.md`).
    CorrectedGainCond,
    /// (eq:Vc_dot_ub): V̇_c measured under its bound at every IBVS sample.
    CorrectedDerivative,
    /// (eq:Vc_error_bound): V_c under its envelope.
    CorrectedErrorBound,
    /// The corrected Theorem 1's ultimate bound on ‖x‖.
    CorrectedUltimateBound,
    /// The corrected Theorem 1 on the run's tail: λ_c > 0 over the region the run stays in
    /// from some time on, and V_c under that region's envelope.
    CorrectedTail,
    /// (eq:Multiple_Lyapunov_Functions) between V_c and V_d, measured.
    CorrectedMultipleLyapunov,
    /// (eq:time_cond) with the corrected constants and μ measured between V_c and V_d.
    CorrectedTimeCond,
    /// (eq:time_cond) with the corrected constants and μ = κ̄/κ̲.
    CorrectedTimeCondKappa,
    /// Theorem 3's decay rates with β_c: 0 < ε < β̲ ≤ min{β_c, c̲₃}.
    CorrectedDecayRates,
    /// (eq:Condition2) with the corrected κ̄, κ̲ and η_c.
    #[strum(serialize = "corrected_condition_2")]
    #[serde(rename = "corrected_condition_2")]
    CorrectedCondition2,
    /// (eq:Switched-bound) with the corrected constants.
    CorrectedSwitchedBound,
}

impl ConditionKey {
    /// Every key, in the tables' order.
    pub fn all() -> impl Iterator<Item = ConditionKey> {
        <ConditionKey as strum::IntoEnumIterator>::iter()
    }

    /// The number of keys.
    pub const COUNT: usize = <ConditionKey as strum::EnumCount>::COUNT;

    /// The paper's label (`eq:Vd_soln`, `Assumption 1`, …).
    pub fn label(self) -> &'static str {
        match self {
            ConditionKey::DmpGainCond => "eq:DMP_gain_cond",
            ConditionKey::Assumption4 => "Assumption 4",
            ConditionKey::VdSoln => "eq:Vd_soln",
            ConditionKey::IbvsGainCond => "eq:IBVS_gain_cond",
            ConditionKey::Assumption1 => "Assumption 1",
            ConditionKey::Assumption3 => "Assumption 3",
            ConditionKey::IbvsErrorBound => "eq:IBVS_error_bound",
            ConditionKey::MultipleLyapunov => "eq:Multiple_Lyapunov_Functions",
            ConditionKey::DwellTimeCondition => "eq:Dwell_time_condition",
            ConditionKey::TimeCond => "eq:time_cond (μ measured)",
            ConditionKey::DecayRates => "Theorem 3: 0 < ε < β̲ ≤ min{β₁/γ̄_v, c̲₃}",
            ConditionKey::SwitchedBound => "eq:Switched-bound",
            ConditionKey::TimeCondKappa => "eq:time_cond (μ = κ̄/κ̲)",
            ConditionKey::Condition2 => "eq:Condition2",
            ConditionKey::Theorem1UltimateBound => "Theorem 1: ultimate bound",
            ConditionKey::VpDotUb2Region => "eq:Vp_dot_ub2: its region",
            ConditionKey::CorrectedGainCond => "corrected eq:Vc_gain_cond: λ_c",
            ConditionKey::CorrectedDerivative => "corrected eq:Vc_dot_ub: V̇_c",
            ConditionKey::CorrectedErrorBound => "corrected eq:Vc_error_bound",
            ConditionKey::CorrectedUltimateBound => "corrected Theorem 1: ultimate bound",
            ConditionKey::CorrectedTail => "corrected Theorem 1 on the run's tail",
            ConditionKey::CorrectedMultipleLyapunov => {
                "corrected eq:Multiple_Lyapunov_Functions (V_c, V_d)"
            }
            ConditionKey::CorrectedTimeCond => "corrected eq:time_cond (μ measured)",
            ConditionKey::CorrectedTimeCondKappa => "corrected eq:time_cond (μ = κ̄/κ̲)",
            ConditionKey::CorrectedDecayRates => "corrected Theorem 3: 0 < ε < β̲ ≤ min{β_c, c̲₃}",
            ConditionKey::CorrectedCondition2 => "corrected eq:Condition2",
            ConditionKey::CorrectedSwitchedBound => "corrected eq:Switched-bound",
        }
    }

    /// Whether it is one of Theorem 3's conditions on the switching signal (n/a for a
    /// baseline, whose σ is constant).
    pub fn is_on_switching(self) -> bool {
        matches!(
            self,
            ConditionKey::DwellTimeCondition
                | ConditionKey::TimeCond
                | ConditionKey::DecayRates
                | ConditionKey::SwitchedBound
                | ConditionKey::TimeCondKappa
                | ConditionKey::Condition2
                | ConditionKey::CorrectedTimeCond
                | ConditionKey::CorrectedTimeCondKappa
                | ConditionKey::CorrectedDecayRates
                | ConditionKey::CorrectedCondition2
                | ConditionKey::CorrectedSwitchedBound
        )
    }
}

/// One condition of the paper on one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Condition {
    /// Which condition.
    pub key: ConditionKey,
    /// Whether it held.
    pub verdict: Verdict,
    /// The number it turns on (a ratio to its bound, λ_v, μ, …), if any.
    pub value: Option<f64>,
    /// What was compared, with the numbers.
    pub detail: String,
}

impl Condition {
    /// Its verdict and number, as a table cell holds them.
    pub fn cell(&self) -> Cell {
        Cell {
            verdict: self.verdict,
            value: self.value,
        }
    }
}

/// A condition's verdict and number, written `holds:<number>`, `fails:<number>`, `n/a`, or the
/// verdict alone when it has no number (a column of a sweep's `runs.csv`, the report's
/// `table.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// The verdict.
    pub verdict: Verdict,
    /// Its number (none for n/a).
    pub value: Option<f64>,
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.value {
            Some(v) if self.verdict != Verdict::NotApplicable => write!(f, "{}:{v}", self.verdict),
            _ => write!(f, "{}", self.verdict),
        }
    }
}

/// A cell that is not `holds[:n]`, `fails[:n]` or `n/a`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{0}` is not a theory verdict (holds:<number>, fails:<number> or n/a)")]
pub struct BadCell(pub String);

impl std::str::FromStr for Cell {
    type Err = BadCell;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || BadCell(text.to_owned());
        let (verdict, value) = text.split_once(':').unwrap_or((text, ""));
        let verdict: Verdict = verdict.parse().map_err(|_| bad())?;
        let value = match value {
            "" => None,
            v => Some(v.parse().map_err(|_| bad())?),
        };
        Ok(Cell { verdict, value })
    }
}

impl serde::Serialize for Cell {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Cell {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cell reads back as written, and the keys' names are the tables' column names.
    #[test]
    fn cells_and_keys_round_trip_through_their_text() {
        for cell in [
            Cell {
                verdict: Verdict::Holds,
                value: Some(3.5e-10),
            },
            Cell {
                verdict: Verdict::Fails,
                value: Some(-2052.25),
            },
            Cell {
                verdict: Verdict::NotApplicable,
                value: None,
            },
        ] {
            assert_eq!(cell.to_string().parse::<Cell>(), Ok(cell));
        }
        assert_eq!(
            "fails".parse::<Cell>(),
            Ok(Cell {
                verdict: Verdict::Fails,
                value: None
            })
        );
        assert!("maybe:1".parse::<Cell>().is_err());
        assert!("holds:x".parse::<Cell>().is_err());
        let names: Vec<String> = ConditionKey::all().map(|k| k.to_string()).collect();
        assert_eq!(names[1], "assumption_4");
        assert_eq!(names[11], "switched_bound");
        for key in ConditionKey::all() {
            assert_eq!(key.to_string().parse::<ConditionKey>(), Ok(key));
        }
    }
}
