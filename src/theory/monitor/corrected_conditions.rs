//! The verdicts of the corrected Theorem 1 carried through Theorem 3 (`docs/theorem1.md`), and
//! the two conditions both theorems share the arithmetic of: (eq:Condition2) and an ultimate
//! bound.

use super::Monitor;
use super::conditions::not_applicable;
use super::corrected::DERIVATIVE_TOLERANCE;
use crate::theory::{Condition, ConditionKey, Verdict};
use dmp_ibvs_control::supervisor::Mode;
use dmp_ibvs_control::theory::switched;

impl Monitor {
    /// (eq:Condition2) with κ = (κ̄, κ̲) and the switched bound, δ₁ and δ₂ as the run defines
    /// them: δ₁ the largest ‖x‖ under IBVS (Condition I holds for it), δ₂ the smallest ‖x‖ the
    /// DMP kept (Condition II holds for it).
    pub(super) fn condition_2(
        &self,
        key: ConditionKey,
        kappa: Option<(f64, f64)>,
        bound: Option<f64>,
        reach: Option<f64>,
    ) -> Condition {
        let (delta_1, delta_2) = (self.delta_1, self.delta_2);
        let Some((high, low)) = kappa.filter(|_| delta_1 > 0.0 && delta_2.is_finite()) else {
            return not_applicable(key, "needs an IBVS and a DMP sample (δ₁, δ₂) and κ̄, κ̲");
        };
        let parts = switched::Condition2::of(high, low, self.n_0, delta_1, delta_2, bound);
        let reach = reach.map_or_else(String::new, |r| {
            let at = switched::Condition2::of(high, low, self.n_0, r, delta_2, bound);
            let part = |holds: bool| if holds { "holds" } else { "fails" };
            format!(
                "; with δ₁ as large as ‖x‖ under IBVS can reach, √(max{{V_c(t_k), η_c/β_c}}/γ̲_c) = {r:.4e}: the first part {}, the second {} (docs/theorem1.md, \"No run can certify Condition III\")",
                part(at.first),
                at.second.map_or("unknown", part)
            )
        });
        let detail = format!(
            "δ₁ = sup ‖x‖ under IBVS = {delta_1:.4e}, δ₂ = inf ‖x‖ the DMP kept = {delta_2:.4e} (Conditions I and II hold with these); (κ̲/κ̄)^((N₀+2)/2) δ₁ = {:.4e} {} δ₂; δ₁ against the switched bound: {}{reach}",
            parts.shrunk,
            if parts.first { ">" } else { "≤" },
            bound.map_or_else(
                || "— (its premises are false)".to_owned(),
                |b| format!("{b:.4e}")
            ),
        );
        let verdict = match (parts.first, parts.second) {
            (false, _) => Verdict::Fails,
            (true, Some(second)) => Verdict::of(second),
            (true, None) => Verdict::NotApplicable,
        };
        Condition {
            key,
            verdict,
            value: Some(parts.shrunk / delta_2),
            detail,
        }
    }

    /// Theorem 3's decay rates, 0 < ε < β̲ ≤ min{`rate`, c̲₃}, with IBVS's decay rate `rate`
    /// (β₁/γ̄_v or β_c, written `name`).
    pub(super) fn decay_rates_condition(
        &self,
        key: ConditionKey,
        rate: Option<f64>,
        name: &str,
    ) -> Condition {
        let (beta, epsilon) = self.decay_rates();
        let c_3 = self.dmp.c_3;
        let holds =
            epsilon > 0.0 && epsilon < beta && beta <= c_3 && rate.is_some_and(|rate| beta <= rate);
        Condition {
            key,
            verdict: Verdict::of(holds),
            value: Some(beta),
            detail: format!(
                "ε = {epsilon:.3e}, β̲ = {beta}, {name} = {}, c̲₃ = {c_3:.3e}/s",
                rate.map_or_else(|| "—".to_owned(), |r| format!("{r:.3e}/s")),
            ),
        }
    }

    /// An ultimate bound on ‖x‖ of IBVS alone against the final ‖x‖, when the run ended in IBVS.
    pub(super) fn ultimate(&self, key: ConditionKey, bound: Option<f64>) -> Condition {
        match (bound, self.last_mode) {
            (None, _) => not_applicable(key, "γ̲ unknown or not positive"),
            (Some(_), Some(Mode::Dmp) | None) => not_applicable(
                key,
                "the run ended under the DMP: the bound is of IBVS running on as t → ∞",
            ),
            (Some(bound), Some(Mode::Ibvs)) => self.final_within(key, bound),
        }
    }

    /// The run's final ‖x‖ against a bound on it.
    pub(super) fn final_within(&self, key: ConditionKey, bound: f64) -> Condition {
        Condition {
            key,
            verdict: Verdict::of(self.x_norm <= bound),
            value: Some(bound),
            detail: format!("final ‖x‖ = {:.4e} against {bound:.4e}", self.x_norm),
        }
    }

    /// (eq:time_cond): τ_a against ln μ/(β̲ − ε), with μ (and a note on it) as `reading` names
    /// it; n/a with `unknown` without a μ.
    pub(super) fn time_condition(
        &self,
        key: ConditionKey,
        mu: Option<(f64, String)>,
        reading: &str,
        unknown: &str,
    ) -> Condition {
        let Some((mu, note)) = mu else {
            return not_applicable(key, unknown);
        };
        let (beta, epsilon) = self.decay_rates();
        let tau_a = self.dwell.tau_a();
        let needed = switched::dwell_time_needed(mu, beta, epsilon);
        Condition {
            key,
            verdict: Verdict::of(tau_a > needed),
            value: Some(needed),
            detail: format!(
                "τ_a = {tau_a:.3} s against ln μ/(β̲ − ε) = {needed:.3} s with {reading} = {mu:.4e}{note}"
            ),
        }
    }

    /// The corrected rows, in [`ConditionKey`]'s order.
    pub(super) fn corrected_conditions(&self) -> Vec<Condition> {
        let check = &self.corrected;
        let k = &check.constants;
        let l = k.lyapunov;
        let d = &self.dmp;
        let (_, epsilon) = self.decay_rates();
        let sampled = k.samples > 0;
        let lambda_c = if sampled { k.lambda_c } else { check.at_goal };
        let gain_holds = l.is_valid() && lambda_c > 0.0;
        let mut out = vec![if sampled {
            Condition {
                key: ConditionKey::CorrectedGainCond,
                verdict: Verdict::of(gain_holds),
                value: Some(lambda_c),
                detail: format!(
                    "λ_c = {lambda_c:.4} with a̲ = {:.4}, d̄ = {:.4}, r_e = {:.4e}, ι r_e = {:.4e}, δ̄ = {:.4e}, ν̄ = {:.4e} over {} IBVS samples (k_p = {}, k_v = {}, ε_c = {:.4}; at s* alone {:.4})",
                    k.a_lower,
                    k.d_bar,
                    k.r_e,
                    k.iota * k.r_e,
                    k.delta_bar,
                    k.nu_bar,
                    k.samples,
                    l.k_p,
                    l.k_v,
                    l.epsilon_c,
                    check.at_goal
                ),
            }
        } else {
            not_applicable(
                ConditionKey::CorrectedGainCond,
                &format!(
                    "no IBVS sample; at s* alone λ_c = {lambda_c:.4} (ε_c = {:.4})",
                    l.epsilon_c
                ),
            )
        }];
        let e = &check.derivative;
        out.push(match e.worst {
            None => not_applicable(ConditionKey::CorrectedDerivative, "no IBVS sample"),
            Some(worst) => Condition {
                key: ConditionKey::CorrectedDerivative,
                verdict: Verdict::of(e.held()),
                value: Some(worst),
                detail: format!(
                    "max (V̇_c − bound)/scale = {worst:.3e} (tolerance {DERIVATIVE_TOLERANCE}) at t = {:.3} s: V̇_c = {:.4e} against {:.4e}, over {} samples",
                    e.t, e.measured, e.bound, e.samples
                ),
            },
        });
        let premise = |key| {
            not_applicable(
                key,
                &format!("premise false: λ_c = {lambda_c:.4} ≤ 0 or ε_c out of range"),
            )
        };
        out.push(if !gain_holds {
            premise(ConditionKey::CorrectedErrorBound)
        } else if check.envelope.samples == 0 {
            not_applicable(ConditionKey::CorrectedErrorBound, "no IBVS sample")
        } else {
            Condition {
                key: ConditionKey::CorrectedErrorBound,
                verdict: Verdict::of(check.envelope.held()),
                value: Some(check.envelope.ratio),
                detail: format!(
                    "max V_c/envelope = {:.3e} at t = {:.3} s over {} samples; β_c = {:.4e}/s, η_c = {:.4e}",
                    check.envelope.ratio,
                    check.envelope.t,
                    check.envelope.samples,
                    k.beta_c.unwrap_or(f64::NAN),
                    k.eta_c.unwrap_or(f64::NAN)
                ),
            }
        });
        out.push(if gain_holds {
            self.ultimate(ConditionKey::CorrectedUltimateBound, k.ultimate_bound())
        } else {
            premise(ConditionKey::CorrectedUltimateBound)
        });
        out.push(self.corrected_tail());
        out.push(match check.mu.mu {
            Some(mu) => Condition {
                key: ConditionKey::CorrectedMultipleLyapunov,
                verdict: Verdict::of(mu <= self.supervisor.mu),
                value: Some(mu),
                detail: format!(
                    "μ measured between V_c and V_d = {mu:.4} over {} samples with usable features; Algorithm 1's μ = {}",
                    check.mu.samples, self.supervisor.mu
                ),
            },
            None => not_applicable(
                ConditionKey::CorrectedMultipleLyapunov,
                "no sample with usable features",
            ),
        });
        let kappa = sampled.then(|| {
            (
                k.gamma_upper.max(d.gamma_d_upper),
                k.gamma_lower.min(d.gamma_d_lower),
            )
        });
        let time_measured = self.time_condition(
            ConditionKey::CorrectedTimeCond,
            check.mu.mu.map(|mu| (mu, String::new())),
            "the measured μ",
            "μ unknown: no sample",
        );
        out.push(time_measured);
        let kappa_mu = kappa.map(|(high, low)| high / low);
        let time_kappa = self.time_condition(
            ConditionKey::CorrectedTimeCondKappa,
            kappa_mu.map(|mu| (mu, String::new())),
            "the paper's κ̄/κ̲: μ",
            "μ unknown: no sample",
        );
        let kappa_holds = time_kappa.verdict == Verdict::Holds;
        out.push(time_kappa);
        let decay = self.decay_rates_condition(ConditionKey::CorrectedDecayRates, k.beta_c, "β_c");
        let decay_holds = decay.verdict == Verdict::Holds;
        out.push(decay);
        let dwell_holds = self.dwell.worst.excess <= f64::from(self.n_0);
        let premises = gain_holds && decay_holds && dwell_holds && kappa_holds;
        let bound = kappa.filter(|_| premises).and_then(|(high, low)| {
            switched::switched_bound(high, low, self.n_0, k.eta_c?, epsilon)
        });
        let reach = k.reach(check.start_v_max);
        let condition_2 = self.condition_2(ConditionKey::CorrectedCondition2, kappa, bound, reach);
        let premises = premises && condition_2.verdict == Verdict::Holds;
        out.push(condition_2);
        out.push(match bound.filter(|_| premises) {
            Some(bound) => self.final_within(ConditionKey::CorrectedSwitchedBound, bound),
            None => not_applicable(
                ConditionKey::CorrectedSwitchedBound,
                "premise false: needs λ_c > 0, the decay rates with β_c, (eq:time_cond) with μ = κ̄/κ̲, (eq:Dwell_time_condition) and (eq:Condition2) to hold",
            ),
        });
        out
    }

    /// The corrected Theorem 1 on the run's tail.
    fn corrected_tail(&self) -> Condition {
        let key = ConditionKey::CorrectedTail;
        let Some(tail) = self.corrected.tail() else {
            return not_applicable(
                key,
                &format!(
                    "no tail of the run's {} IBVS samples has λ_c > 0 (not even the last one)",
                    self.corrected.constants.samples
                ),
            );
        };
        let c = &tail.constants;
        let ultimate = c.ultimate_bound();
        Condition {
            key,
            verdict: Verdict::of(tail.envelope.held()),
            value: Some(tail.t),
            detail: format!(
                "consistent from t = {:.3} s ({} IBVS samples, the region they stay in): λ_c = {:.4} with a̲ = {:.4}, d̄ = {:.4}, r_e = {:.4e}, ι r_e = {:.4e}, δ̄ = {:.4e}, ν̄ = {:.4e}; β_c = {:.4e}/s, η_c = {:.4e}; max V_c/envelope after each interval's start = {:.3e} at t = {:.3} s; ultimate bound on ‖x‖ {} (final ‖x‖ = {:.4e})",
                tail.t,
                c.samples,
                c.lambda_c,
                c.a_lower,
                c.d_bar,
                c.r_e,
                c.iota * c.r_e,
                c.delta_bar,
                c.nu_bar,
                c.beta_c.unwrap_or(f64::NAN),
                c.eta_c.unwrap_or(f64::NAN),
                tail.envelope.ratio,
                tail.envelope.t,
                ultimate.map_or_else(|| "—".to_owned(), |b| format!("{b:.4e}")),
                self.x_norm
            ),
        }
    }
}
