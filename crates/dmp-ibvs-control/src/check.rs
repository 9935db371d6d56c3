//! Parameter checks that the types alone cannot express, shared by every parameter set of the
//! crate and by the workbench's scene files (which name the same keys): a value that breaks one
//! is refused with its key and what is wrong.

/// A parameter out of its range: the key (dotted, as a scene file names it: `ibvs.k_p`) and
/// what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}`: {message}")]
pub struct Invalid {
    /// Dotted key path.
    pub key: String,
    /// Explanation.
    pub message: String,
}

/// `Ok` when `ok`, else the key and the message.
pub fn check(ok: bool, key: impl Into<String>, message: impl Into<String>) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(Invalid {
            key: key.into(),
            message: message.into(),
        })
    }
}

/// `value` must be finite and above zero (every gain, time constant and threshold of the
/// controllers).
pub fn positive(value: f64, key: &str) -> Result<(), Invalid> {
    check(
        value.is_finite() && value > 0.0,
        key,
        format!("must be a positive number, got {value}"),
    )
}

/// Algorithm 1's counts as the paper sets them: N_0 ≥ 1 (line 1) and N̄ > N_0. With N_0 ≥ N̄ the
/// compensation `(N_σ − N_0)·τ_a − t_e` set at `N_σ ≥ N̄` (line 20) is never positive, so the
/// supervisor would never hold the DMP and the dwell-time condition would not be enforced; the
/// paper's N̄ = 5, N_0 = 2 allow 3·τ_a over N̄ switches. The error names `supervisor.n_0`.
pub fn check_switch_counts(n_bar: u32, n_0: u32) -> Result<(), Invalid> {
    check(
        n_0 >= 1 && n_0 < n_bar,
        "supervisor.n_0",
        format!(
            "N_0 must be at least 1 and below N̄ (the paper: N̄ = 5, N_0 = 2), got N̄ = {n_bar}, \
             N_0 = {n_0}: with N_0 ≥ N̄ the compensation (N_σ − N_0)·τ_a − t_e is never positive"
        ),
    )
}

/// ι̲ must lie below ῑ element-wise (Algorithm 1's band of usable image errors).
pub fn iota_lower_below_upper(lower: [f64; 2], upper: [f64; 2]) -> Result<(), Invalid> {
    check(
        lower[0] < upper[0] && lower[1] < upper[1],
        "supervisor.iota_lower",
        "must be below supervisor.iota_upper element-wise",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switch_counts_need_n_0_at_least_1_and_below_n_bar() {
        assert!(check_switch_counts(5, 2).is_ok());
        for (n_bar, n_0) in [(2, 3), (3, 3), (5, 0)] {
            let error = check_switch_counts(n_bar, n_0).expect_err("refused");
            assert_eq!(error.key, "supervisor.n_0");
        }
    }
}
