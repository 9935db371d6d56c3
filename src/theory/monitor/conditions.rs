//! The verdict on every condition of the paper, as the run so far says.

use super::{Monitor, Worst};
use crate::theory::{Condition, ConditionKey, Verdict};
use dmp_ibvs_control::theory::switched;

impl Monitor {
    /// Every condition, in [`ConditionKey`]'s order, as the run so far says.
    pub fn conditions(&self) -> Vec<Condition> {
        let d = &self.dmp;
        let k = &self.ibvs_theory.constants;
        let (beta, epsilon) = self.decay_rates();
        let lambda_v = k.lambda_v;
        let verdict = Verdict::of;
        let worst = |w: &Worst, what: &str| {
            format!(
                "max {what} = {:.3e} at t = {:.3} s over {} samples",
                w.ratio, w.t, w.samples
            )
        };
        let mut out = Vec::with_capacity(ConditionKey::COUNT);
        out.push(Condition {
            key: ConditionKey::DmpGainCond,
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
            key: ConditionKey::Assumption4,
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
            key: ConditionKey::VdSoln,
            verdict: verdict_d,
            value: (self.v_d.samples > 0).then_some(self.v_d.ratio),
            detail: detail_d,
        });
        out.push(Condition {
            key: ConditionKey::IbvsGainCond,
            verdict: verdict(lambda_v > 0.0),
            value: Some(lambda_v),
            detail: format!(
                "λ_v = {lambda_v:.4} with k̲ = {:.4}, k̄ = {:.4}, l̄ = {:.4} over s* and {} IBVS samples (at s* alone: {:.4})",
                k.k_lower, k.k_upper, k.l_bar, k.samples, k.at_goal.lambda_v
            ),
        });
        out.push(match k.chi_bar {
            Some(chi_bar) => Condition {
                key: ConditionKey::Assumption1,
                verdict: verdict(chi_bar.is_finite()),
                value: Some(chi_bar),
                detail: format!("χ̄ = sup ‖ė_i − ė̂_i‖ = {chi_bar:.4e} /s over the IBVS samples"),
            },
            None => not_applicable(ConditionKey::Assumption1, "no IBVS sample"),
        });
        out.push(match k.lhat_plus_l_min {
            Some(min) => Condition {
                key: ConditionKey::Assumption3,
                verdict: verdict(min > 0.0),
                value: Some(min),
                detail: format!("smallest eigenvalue of sym{{L̂⁺L_i}} = {min:.4}"),
            },
            None => not_applicable(ConditionKey::Assumption3, "no IBVS sample"),
        });
        out.push(if lambda_v <= 0.0 {
            not_applicable(
                ConditionKey::IbvsErrorBound,
                &format!("premise false: λ_v = {lambda_v:.4} ≤ 0, so β₁ ≤ 0"),
            )
        } else if self.v_v.samples == 0 {
            not_applicable(ConditionKey::IbvsErrorBound, "no IBVS sample")
        } else {
            Condition {
                key: ConditionKey::IbvsErrorBound,
                verdict: verdict(self.v_v.held()),
                value: Some(self.v_v.ratio),
                detail: worst(&self.v_v, "V_v/envelope"),
            }
        });
        out.push(match self.mu.mu {
            Some(mu) => Condition {
                key: ConditionKey::MultipleLyapunov,
                verdict: verdict(mu <= self.supervisor.mu),
                value: Some(mu),
                detail: format!(
                    "μ measured = {mu:.4} over {} samples with usable features; Algorithm 1's μ = {}",
                    self.mu.samples, self.supervisor.mu
                ),
            },
            None => not_applicable(ConditionKey::MultipleLyapunov,
                "no sample with usable features",
            ),
        });
        let dwell = self.dwell.worst;
        let tau_a = self.dwell.tau_a();
        let dwell_holds = dwell.excess <= f64::from(self.n_0);
        out.push(Condition {
            key: ConditionKey::DwellTimeCondition,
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
                    key: ConditionKey::TimeCond,
                    verdict: verdict(time_holds),
                    value: Some(needed),
                    detail: format!(
                        "τ_a = {tau_a:.3} s against ln μ/(β̲ − ε) = {needed:.3} s with the measured μ = {mu:.4} (κ̄/κ̲ from the estimated constants: {kappa_mu})"
                    ),
                }
            }
            None => not_applicable(ConditionKey::TimeCond, "μ not measured"),
        });
        let beta_1_rate = k.gamma_v_upper.map(|gamma| k.beta_1 / gamma);
        let decay = self.decay_rates_condition(ConditionKey::DecayRates, beta_1_rate, "β₁/γ̄_v");
        let decay_holds = decay.verdict == Verdict::Holds;
        out.push(decay);
        let time_kappa = self.time_condition(
            ConditionKey::TimeCondKappa,
            kappa.map(|(high, low)| {
                (
                    high / low,
                    format!(" (κ̄ = {high:.4e}, κ̲ = {low:.4e}, estimated)"),
                )
            }),
            "the paper's μ = κ̄/κ̲",
            "γ̲_v, γ̄_v unknown: no IBVS sample",
        );
        let kappa_holds = time_kappa.verdict == Verdict::Holds;
        // Theorem 3 promises the bound only under its premises.
        let premises = lambda_v > 0.0 && decay_holds && kappa_holds && dwell_holds;
        let bound = kappa
            .filter(|_| premises)
            .and_then(|(high, low)| switched::switched_bound(high, low, self.n_0, k.eta, epsilon));
        let condition_2 = self.condition_2(ConditionKey::Condition2, kappa, bound, None);
        let premises = premises && condition_2.verdict == Verdict::Holds;
        out.push(match bound.filter(|_| premises) {
            Some(bound) => self.final_within(ConditionKey::SwitchedBound, bound),
            None => not_applicable(ConditionKey::SwitchedBound,
                &if !premises {
                    format!(
                        "premise false: needs λ_v > 0 (λ_v = {lambda_v:.4}), the decay rates, (eq:time_cond) with μ = κ̄/κ̲, (eq:Dwell_time_condition) and (eq:Condition2) to hold"
                    )
                } else if kappa.is_none() {
                    "γ̲_v, γ̄_v unknown: no IBVS sample".to_owned()
                } else {
                    "κ̲ = min{γ̲_v, γ̲_d} ≤ 0".to_owned()
                },
            ),
        });
        out.push(time_kappa);
        out.push(condition_2);
        out.push(if lambda_v <= 0.0 {
            not_applicable(
                ConditionKey::Theorem1UltimateBound,
                &format!("premise false: λ_v = {lambda_v:.4} ≤ 0, so β₁ ≤ 0 and √(γ̄_v η/(γ̲_v β₁)) is not a bound"),
            )
        } else {
            self.ultimate(
                ConditionKey::Theorem1UltimateBound,
                k.gamma_v_upper
                    .zip(k.gamma_v_lower)
                    .map(|(high, low)| (high / low * k.eta / k.beta_1).sqrt()),
            )
        });
        out.push(not_applicable(
            ConditionKey::VpDotUb2Region,
            &format!(
                "not computed: ϑ and ι (bounds on ‖(L̂⁺)ᵀL̂⁺L̇_i‖ and ‖(L̂⁺)ᵀL̂̇⁺‖ per unit ė_i) are not estimated; and with λ_v = {lambda_v:.4} ≤ 0 the radius λ_v/(2√2 max{{ε₁(ϑ + 2ι)/2, ι + ϑ}}) would be negative, the region empty"
            ),
        ));
        out.extend(self.corrected_conditions());
        debug_assert!(out.iter().map(|c| c.key).eq(ConditionKey::all()));
        if !self.switched {
            for c in out.iter_mut().filter(|c| c.key.is_on_switching()) {
                *c = not_applicable(
                    c.key,
                    "σ is constant: a baseline runs one subsystem, and Theorem 3 is about switching",
                );
            }
        }
        out
    }
}

pub(super) fn not_applicable(key: ConditionKey, why: &str) -> Condition {
    Condition {
        key,
        verdict: Verdict::NotApplicable,
        value: None,
        detail: why.to_owned(),
    }
}
