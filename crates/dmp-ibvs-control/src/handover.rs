//! The hand-over between the subsystems, beyond the paper (for corners that come and go, as
//! behind walls). Algorithm 1 as printed switches on every change of usability and hands the DMP
//! whatever velocity IBVS left behind; with the paper's gains the DMP's orientation part damps
//! that at only α_ω/τ = 0.16 s⁻¹. Two options (a scene's `[handover]`, both off by default, so
//! Algorithm 1 runs as printed) act around Algorithm 1 without changing it:
//!
//! - `usable_dwell`: hysteresis on usability. The supervisor sees the features usable only once
//!   they have stayed usable for this long, so corners flickering behind a wall do not start a
//!   burst of IBVS;
//! - `max_twist`: at a DMP activation after IBVS, the inherited twist ξ_{c*} is scaled down to
//!   at most `[linear m/s, angular rad/s]` (each part separately), so a short IBVS burst cannot
//!   leave the slow DMP spinning.

use crate::check::{Invalid, check, positive};
use nalgebra::Vector6;
use serde::Deserialize;

/// Hand-over options beyond the paper (see the module's documentation); the defaults are
/// Algorithm 1 as printed.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandoverSpec {
    /// Features must stay usable this long before the supervisor sees them usable, seconds.
    pub usable_dwell: f64,
    /// Bound on the twist the DMP inherits from IBVS, [linear m/s, angular rad/s].
    pub max_twist: Option<[f64; 2]>,
}

impl HandoverSpec {
    /// The first option out of its range, named by its key (`handover.usable_dwell`, …).
    pub fn check(&self) -> Result<(), Invalid> {
        check(
            self.usable_dwell.is_finite() && self.usable_dwell >= 0.0,
            "handover.usable_dwell",
            "must be ≥ 0 seconds",
        )?;
        match self.max_twist {
            Some([v, w]) => {
                positive(v, "handover.max_twist")?;
                positive(w, "handover.max_twist")
            }
            None => Ok(()),
        }
    }
}

/// Hand-over state of one run.
#[derive(Debug, Clone)]
pub struct Handover {
    spec: HandoverSpec,
    usable_since: Option<f64>,
}

impl Handover {
    /// The hand-over of a scene's `[handover]`.
    pub fn new(spec: &HandoverSpec) -> Self {
        Self {
            spec: spec.clone(),
            usable_since: None,
        }
    }

    /// Usability as the supervisor sees it at `t`: usable only once it has been so for
    /// `usable_dwell` seconds without a break.
    pub fn debounce(&mut self, t: f64, usable: bool) -> bool {
        if !usable {
            self.usable_since = None;
            return false;
        }
        let since = *self.usable_since.get_or_insert(t);
        t - since + 1e-9 >= self.spec.usable_dwell
    }

    /// The twist the DMP starts from when it takes over from IBVS: ξ_{c*} with its linear and
    /// angular parts scaled down to `max_twist` when set.
    pub fn inherited_twist(&self, xi: &Vector6<f64>) -> Vector6<f64> {
        let Some([v_max, w_max]) = self.spec.max_twist else {
            return *xi;
        };
        let mut out = *xi;
        for (start, limit) in [(0, v_max), (3, w_max)] {
            let norm = xi.fixed_rows::<3>(start).norm();
            if norm > limit {
                out.fixed_rows_mut::<3>(start).scale_mut(limit / norm);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn usability_must_last_the_dwell_and_a_break_restarts_it() {
        let mut handover = Handover::new(&HandoverSpec {
            usable_dwell: 0.3,
            max_twist: None,
        });
        assert!(!handover.debounce(1.0, true));
        assert!(!handover.debounce(1.2, true));
        assert!(handover.debounce(1.3, true));
        assert!(!handover.debounce(1.4, false));
        assert!(!handover.debounce(1.5, true));
        assert!(handover.debounce(1.8, true));
    }

    #[test]
    fn the_inherited_twist_is_bounded_part_by_part_and_keeps_its_direction() {
        let handover = Handover::new(&HandoverSpec {
            usable_dwell: 0.0,
            max_twist: Some([0.1, 0.2]),
        });
        let xi = Vector6::new(0.0, 0.3, 0.4, 0.05, 0.0, 0.0);
        let out = handover.inherited_twist(&xi);
        assert!((out.fixed_rows::<3>(0).norm() - 0.1).abs() < 1e-12);
        assert!((out[2] / out[1] - 4.0 / 3.0).abs() < 1e-12);
        assert_eq!(out.fixed_rows::<3>(3), xi.fixed_rows::<3>(3));
        let as_printed = Handover::new(&HandoverSpec::default());
        assert_eq!(as_printed.inherited_twist(&xi), xi);
        let mut immediate = Handover::new(&HandoverSpec::default());
        assert!(immediate.debounce(0.0, true));
    }
}
