//! The constants and bounds of the paper's theorems, from a run's own quantities: the DMP's
//! (eq:Vd_soln) with Assumption 4 ([`dmp_bound`]), the IBVS subsystem's χ, λ_v of
//! (eq:IBVS_gain_cond) and (eq:IBVS_error_bound) ([`ibvs_bound`]), and the switched system's μ,
//! the average dwell time over every window and (eq:Switched-bound) ([`switched`]).

pub mod corrected;
pub mod dmp_bound;
pub mod ibvs_bound;
pub mod switched;

/// The larger of two values, NaN if either is: a NaN stays visible in a supremum.
pub(crate) fn max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The smaller of two values, NaN if either is.
pub(crate) fn min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}
