//! The verdict on every condition of the paper, as the run so far says.

use super::{Monitor, Worst};
use crate::theory::switched;
use crate::theory::{CONDITION_KEYS, Condition, Verdict};

impl Monitor {
    /// Every condition, in [`CONDITION_KEYS`]'s order, as the run so far says.
    pub fn conditions(&self) -> Vec<Condition> {
        let d = &self.dmp;
        let k = &self.ibvs_theory.constants;
        let (beta, epsilon) = self.decay_rates();
        let lambda_v = k.lambda_v;
        let verdict = |holds: bool| {
            if holds {
                Verdict::Holds
            } else {
                Verdict::Fails
            }
        };
        let worst = |w: &Worst, what: &str| {
            format!(
                "max {what} = {:.3e} at t = {:.3} s over {} samples",
                w.ratio, w.t, w.samples
            )
        };
        let mut out = Vec::with_capacity(CONDITION_KEYS.len());
        out.push(Condition {
            key: "dmp_gain_cond",
            label: "eq:DMP_gain_cond",
            verdict: verdict(self.dmp_gain.holds()),
            value: Some(d.lambda_d),
            detail: format!("λ_d = {:.4}", d.lambda_d),
        });
        let (verdict_4, detail_4) = if self.forcing.samples == 0 {
            (Verdict::NotApplicable, "no DMP sample".to_owned())
        } else {
            (
                verdict(self.forcing.held()),
                worst(&self.forcing, "‖ΘᵀΨ‖/(Θ̄Ψ̄e^(−α̲(t−t₀)))"),
            )
        };
        out.push(Condition {
            key: "assumption_4",
            label: "Assumption 4",
            verdict: verdict_4,
            value: (self.forcing.samples > 0).then_some(self.forcing.ratio),
            detail: detail_4,
        });
        let (verdict_d, detail_d) = if !d.premises_hold() {
            (
                Verdict::NotApplicable,
                format!(
                    "premise false: λ_d = {:.4}, γ̲_d = {:.4}, ϱ̄ = {:.3e}",
                    d.lambda_d, d.gamma_d_lower, d.varrho_bar
                ),
            )
        } else if self.v_d.samples == 0 {
            (Verdict::NotApplicable, "no DMP sample".to_owned())
        } else {
            (
                verdict(self.v_d.held()),
                format!(
                    "{}; β₂ = {:.3e}/s, ϱ̄ = {:.3e}",
                    worst(&self.v_d, "V_d/envelope"),
                    d.beta_2,
                    d.varrho_bar
                ),
            )
        };
        out.push(Condition {
            key: "vd_soln",
            label: "eq:Vd_soln",
            verdict: verdict_d,
            value: (self.v_d.samples > 0).then_some(self.v_d.ratio),
            detail: detail_d,
        });
        out.push(Condition {
            key: "ibvs_gain_cond",
            label: "eq:IBVS_gain_cond",
            verdict: verdict(lambda_v > 0.0),
            value: Some(lambda_v),
            detail: format!(
                "λ_v = {lambda_v:.4} with k̲ = {:.4}, k̄ = {:.4}, l̄ = {:.4} over s* and {} IBVS samples (at s* alone: {:.4})",
                k.k_lower, k.k_upper, k.l_bar, k.samples, k.at_goal.lambda_v
            ),
        });
        out.push(match k.chi_bar {
            Some(chi_bar) => Condition {
                key: "assumption_1",
                label: "Assumption 1",
                verdict: verdict(chi_bar.is_finite()),
                value: Some(chi_bar),
                detail: format!("χ̄ = sup ‖ė_i − ė̂_i‖ = {chi_bar:.4e} /s over the IBVS samples"),
            },
            None => not_applicable("assumption_1", "Assumption 1", "no IBVS sample"),
        });
        out.push(match k.lhat_plus_l_min {
            Some(min) => Condition {
                key: "assumption_3",
                label: "Assumption 3",
                verdict: verdict(min > 0.0),
                value: Some(min),
                detail: format!("smallest eigenvalue of sym{{L̂⁺L_i}} = {min:.4}"),
            },
            None => not_applicable("assumption_3", "Assumption 3", "no IBVS sample"),
        });
        out.push(if lambda_v <= 0.0 {
            not_applicable(
                "ibvs_error_bound",
                "eq:IBVS_error_bound",
                &format!("premise false: λ_v = {lambda_v:.4} ≤ 0, so β₁ ≤ 0"),
            )
        } else if self.v_v.samples == 0 {
            not_applicable("ibvs_error_bound", "eq:IBVS_error_bound", "no IBVS sample")
        } else {
            Condition {
                key: "ibvs_error_bound",
                label: "eq:IBVS_error_bound",
                verdict: verdict(self.v_v.held()),
                value: Some(self.v_v.ratio),
                detail: worst(&self.v_v, "V_v/envelope"),
            }
        });
        out.push(match self.mu.mu {
            Some(mu) => Condition {
                key: "multiple_lyapunov",
                label: "eq:Multiple_Lyapunov_Functions",
                verdict: verdict(mu <= self.supervisor.mu),
                value: Some(mu),
                detail: format!(
                    "μ measured = {mu:.4} over {} samples with usable features; Algorithm 1's μ = {}",
                    self.mu.samples, self.supervisor.mu
                ),
            },
            None => not_applicable(
                "multiple_lyapunov",
                "eq:Multiple_Lyapunov_Functions",
                "no sample with usable features",
            ),
        });
        let dwell = self.dwell.worst;
        let tau_a = self.dwell.tau_a();
        let dwell_holds = dwell.excess <= f64::from(self.n_0);
        out.push(Condition {
            key: "dwell_time_condition",
            label: "eq:Dwell_time_condition",
            verdict: verdict(dwell_holds),
            value: Some(dwell.excess),
            detail: format!(
                "worst N_σ(t, t̲) − (t − t̲)/τ_a = {:.3} (N_0 = {}, τ_a = {tau_a:.3} s, {} switches)",
                dwell.excess,
                self.n_0,
                self.dwell.count()
            ),
        });
        // κ̄ = max{γ̄_v, γ̄_d}, κ̲ = min{γ̲_v, γ̲_d}: the paper's μ = κ̄/κ̲, from the estimated constants.
        let kappa = k
            .gamma_v_upper
            .zip(k.gamma_v_lower)
            .map(|(high, low)| (high.max(d.gamma_d_upper), low.min(d.gamma_d_lower)));
        let kappa_mu = kappa.map_or_else(
            || "—".to_owned(),
            |(high, low)| format!("{:.4e}", high / low),
        );
        let time_holds = self
            .mu
            .mu
            .is_some_and(|mu| tau_a > switched::dwell_time_needed(mu, beta, epsilon));
        out.push(match self.mu.mu {
            Some(mu) => {
                let needed = switched::dwell_time_needed(mu, beta, epsilon);
                Condition {
                    key: "time_cond",
                    label: "eq:time_cond",
                    verdict: verdict(time_holds),
                    value: Some(needed),
                    detail: format!(
                        "τ_a = {tau_a:.3} s against ln μ/(β̲ − ε) = {needed:.3} s with the measured μ = {mu:.4} (κ̄/κ̲ from the estimated constants: {kappa_mu})"
                    ),
                }
            }
            None => not_applicable("time_cond", "eq:time_cond", "μ not measured"),
        });
        let beta_1_rate = k.gamma_v_upper.map(|gamma| k.beta_1 / gamma);
        let decay_holds = epsilon > 0.0
            && epsilon < beta
            && beta <= d.c_3
            && beta_1_rate.is_some_and(|rate| beta <= rate);
        out.push(Condition {
            key: "decay_rates",
            label: "Theorem 3: 0 < ε < β̲ ≤ min{β₁/γ̄_v, c̲₃}",
            verdict: verdict(decay_holds),
            value: Some(beta),
            detail: format!(
                "ε = {epsilon:.4}, β̲ = {beta}, β₁/γ̄_v = {}, c̲₃ = {:.3e}/s",
                beta_1_rate.map_or_else(|| "—".to_owned(), |r| format!("{r:.3e}/s")),
                d.c_3
            ),
        });
        // Theorem 3 promises the bound only under its premises.
        let premises = lambda_v > 0.0 && decay_holds && time_holds && dwell_holds;
        let bound = kappa
            .filter(|_| premises)
            .and_then(|(high, low)| switched::switched_bound(high, low, self.n_0, k.eta, epsilon));
        out.push(match bound {
            Some(bound) => Condition {
                key: "switched_bound",
                label: "eq:Switched-bound",
                verdict: verdict(self.x_norm <= bound),
                value: Some(bound),
                detail: format!("final ‖x‖ = {:.4e} against {bound:.4e}", self.x_norm),
            },
            None => not_applicable(
                "switched_bound",
                "eq:Switched-bound",
                &if !premises {
                    format!(
                        "premise false: needs λ_v > 0 (λ_v = {lambda_v:.4}), the decay rates, (eq:time_cond) and (eq:Dwell_time_condition) to hold"
                    )
                } else if kappa.is_none() {
                    "γ̲_v, γ̄_v unknown: no IBVS sample".to_owned()
                } else {
                    "κ̲ = min{γ̲_v, γ̲_d} ≤ 0".to_owned()
                },
            ),
        });
        if !self.switched {
            for c in out.iter_mut().filter(|c| THEOREM_3.contains(&c.key)) {
                *c = not_applicable(
                    c.key,
                    c.label,
                    "σ is constant: a baseline runs one subsystem, and Theorem 3 is about switching",
                );
            }
        }
        out
    }
}

/// The conditions of Theorem 3, on the switching signal.
const THEOREM_3: [&str; 4] = [
    "dwell_time_condition",
    "time_cond",
    "decay_rates",
    "switched_bound",
];

fn not_applicable(key: &'static str, label: &'static str, why: &str) -> Condition {
    Condition {
        key,
        label,
        verdict: Verdict::NotApplicable,
        value: None,
        detail: why.to_owned(),
    }
}
