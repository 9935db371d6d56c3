//! Theorem 3's conditions on a run: μ of (eq:Multiple_Lyapunov_Functions) as the run measured
//! it, the average dwell time (eq:Dwell_time_condition) over every window of the switching
//! signal ([`DwellTime`]), (eq:time_cond) with that μ, and the bound (eq:Switched-bound).

/// The smallest μ for which `V_v ≤ μ V_d` and `V_d ≤ μ V_v` held at every sample where both
/// were evaluated (the supervisor's switching set, a subset of B_δ₁).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct MeasuredMu {
    /// μ so far (`None` before the first sample with both values positive).
    pub mu: Option<f64>,
    /// Samples it was measured on.
    pub samples: u64,
}

impl MeasuredMu {
    /// Take one sample of V_d and V_v of the same state.
    pub fn observe(&mut self, v_d: f64, v_v: f64) {
        if v_d > 0.0 && v_v > 0.0 && v_d.is_finite() && v_v.is_finite() {
            let ratio = (v_v / v_d).max(v_d / v_v);
            self.mu = Some(self.mu.map_or(ratio, |mu| mu.max(ratio)));
            self.samples += 1;
        }
    }
}

/// The worst window of (eq:Dwell_time_condition): `N_σ(t, t̲) − (t − t̲)/τ_a`, largest over
/// every `[t̲, t)` of the run, which must not exceed N_0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DwellTimeWindow {
    /// `N_σ(t, t̲) − (t − t̲)/τ_a` in the worst window (0 without a switch).
    pub excess: f64,
    /// Its start t̲ and end t, seconds.
    pub window: [f64; 2],
    /// Switches in it.
    pub switches: usize,
}

/// The switch instants of σ and the worst window over them, kept as switches arrive.
///
/// A window that counts switches i..=j is shortest from `t_i` to just after `t_j`, so the
/// supremum is the largest `(j − i + 1) − (t_j − t_i)/τ_a`
/// `= (j − t_j/τ_a) + (t_i/τ_a − i) + 1`: the best start for each new switch is the running
/// maximum of `t_i/τ_a − i`, and a switch costs O(1).
#[derive(Debug, Clone, PartialEq)]
pub struct DwellTime {
    tau_a: f64,
    times: Vec<f64>,
    /// The largest `t_i/τ_a − i` so far, and its i.
    best_start: Option<(f64, usize)>,
    /// The worst window so far.
    pub worst: DwellTimeWindow,
}

impl DwellTime {
    /// No switch yet, average dwell time `tau_a`.
    pub fn new(tau_a: f64) -> Self {
        Self {
            tau_a,
            times: Vec::new(),
            best_start: None,
            worst: DwellTimeWindow {
                excess: 0.0,
                window: [0.0, 0.0],
                switches: 0,
            },
        }
    }

    /// The switches so far.
    pub fn count(&self) -> usize {
        self.times.len()
    }

    /// τ_a as the window is checked with.
    pub fn tau_a(&self) -> f64 {
        self.tau_a
    }

    /// A switch at `t` (after every earlier one).
    pub fn push(&mut self, t: f64) {
        let j = self.times.len();
        self.times.push(t);
        let start = t / self.tau_a - j as f64;
        let (best, i) = match self.best_start {
            Some((best, i)) if best >= start => (best, i),
            _ => (start, j),
        };
        self.best_start = Some((best, i));
        let excess = (j as f64 - t / self.tau_a) + best + 1.0;
        if excess > self.worst.excess {
            self.worst = DwellTimeWindow {
                excess,
                window: [self.times[i], t],
                switches: j - i + 1,
            };
        }
    }

    /// Check the same switches against another τ_a (a gain changed).
    pub fn set_tau_a(&mut self, tau_a: f64) {
        if tau_a == self.tau_a {
            return;
        }
        let times = std::mem::take(&mut self.times);
        *self = Self::new(tau_a);
        for t in times {
            self.push(t);
        }
    }
}

/// τ_a's lower bound of (eq:time_cond), `ln μ/(β̲ − ε)`.
pub fn dwell_time_needed(mu: f64, beta: f64, epsilon: f64) -> f64 {
    mu.ln() / (beta - epsilon)
}

/// (eq:Switched-bound): `√(κ̄^{N₀+1} η / (κ̲^{N₀+2} ε))`, when η ≥ 0 and κ̲, ε > 0.
pub fn switched_bound(
    kappa_upper: f64,
    kappa_lower: f64,
    n_0: u32,
    eta: f64,
    epsilon: f64,
) -> Option<f64> {
    if !(eta >= 0.0 && kappa_lower > 0.0 && epsilon > 0.0) {
        return None;
    }
    let n = f64::from(n_0);
    Some((kappa_upper.powf(n + 1.0) * eta / (kappa_lower.powf(n + 2.0) * epsilon)).sqrt())
}

/// (eq:Condition2)'s two parts on a run: `(κ̲/κ̄)^{(N₀+2)/2} δ₁ > δ₂`, and δ₁ above the
/// switched bound (eq:Switched-bound).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition2 {
    /// `(κ̲/κ̄)^{(N₀+2)/2} δ₁`, which must exceed δ₂.
    pub shrunk: f64,
    /// Whether it does.
    pub first: bool,
    /// Whether δ₁ exceeds the switched bound; none when the bound is unknown.
    pub second: Option<bool>,
}

impl Condition2 {
    /// Of κ̄, κ̲, N₀, the radii δ₁ and δ₂, and the switched bound `bound` when known.
    pub fn of(
        kappa_upper: f64,
        kappa_lower: f64,
        n_0: u32,
        delta_1: f64,
        delta_2: f64,
        bound: Option<f64>,
    ) -> Self {
        let shrunk = (kappa_lower / kappa_upper).powf((f64::from(n_0) + 2.0) / 2.0) * delta_1;
        Self {
            shrunk,
            first: shrunk > delta_2,
            second: bound.map(|b| delta_1 > b),
        }
    }

    /// Both parts hold.
    pub fn holds(&self) -> bool {
        self.first && self.second == Some(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mu_is_the_largest_ratio_either_way() {
        let mut mu = MeasuredMu::default();
        for (v_d, v_v) in [(1.0, 2.0), (4.0, 1.0), (0.0, 3.0), (1.0, 1.5)] {
            mu.observe(v_d, v_v);
        }
        assert_eq!(mu.mu, Some(4.0));
        assert_eq!(mu.samples, 3);
    }

    fn dwell(times: &[f64], tau_a: f64) -> DwellTimeWindow {
        let mut dwell = DwellTime::new(tau_a);
        for t in times {
            dwell.push(*t);
        }
        dwell.worst
    }

    /// Three switches 1 s apart with τ_a = 2 s: the window [1, 3] holds 3 switches in 2 s,
    /// excess 3 − 1 = 2; a lone switch has excess 1.
    #[test]
    fn the_worst_window_is_the_densest_run_of_switches() {
        let w = dwell(&[1.0, 2.0, 3.0, 20.0], 2.0);
        assert_eq!(w.switches, 3);
        assert_eq!(w.window, [1.0, 3.0]);
        assert!((w.excess - 2.0).abs() < 1e-12);
        assert_eq!(dwell(&[], 2.0).excess, 0.0);
        assert_eq!(dwell(&[5.0], 2.0).excess, 1.0);
    }

    /// The incremental search against every pair of switches, on pseudo-random instants, and
    /// after τ_a changes.
    #[test]
    fn the_incremental_worst_window_is_the_brute_force_one() {
        let mut rng = crate::rng::Rng::new(7);
        for _ in 0..200 {
            let mut t = 0.0;
            let times: Vec<f64> = (0..(12.0 * rng.uniform()) as usize)
                .map(|_| {
                    t += 5.0 * rng.uniform();
                    t
                })
                .collect();
            let tau_a = 0.5 + 3.0 * rng.uniform();
            let brute = times
                .iter()
                .enumerate()
                .flat_map(|(i, a)| {
                    times[i..]
                        .iter()
                        .enumerate()
                        .map(move |(k, b)| (k + 1) as f64 - (b - a) / tau_a)
                })
                .fold(0.0, f64::max);
            assert!(
                (dwell(&times, tau_a).excess - brute).abs() < 1e-9,
                "{times:?}"
            );
            let mut changed = DwellTime::new(1.0);
            for t in &times {
                changed.push(*t);
            }
            changed.set_tau_a(tau_a);
            assert!((changed.worst.excess - brute).abs() < 1e-9);
        }
    }

    #[test]
    fn the_switched_bound_is_the_papers_formula() {
        let b = switched_bound(4.0, 1.0, 1, 2.0, 0.5).unwrap_or(f64::NAN);
        assert!((b - (16.0_f64 * 2.0 / 0.5).sqrt()).abs() < 1e-12);
        assert_eq!(switched_bound(4.0, 1.0, 1, -2.0, 0.5), None);
        assert!((dwell_time_needed(std::f64::consts::E, 1.5, 0.5) - 1.0).abs() < 1e-12);
    }
}
