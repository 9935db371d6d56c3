//! The corrected Theorem 1 (`docs/theorem1.md`) on Experiments 1–3 with projected features:
//! the measured V̇_c never exceeds (eq:Vc_dot_ub) at an IBVS sample, and each run's tail is
//! consistent with the theorem.

use crate::common;

use dmp_ibvs::closed_loop::{Simulation, StepRecord};
use dmp_ibvs::run::{Step, Tap};
use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs::summary::Summary;
use dmp_ibvs::telemetry::TelemetryError;
use dmp_ibvs::theory::CorrectedValues;
use dmp_ibvs::theory::{Condition, ConditionKey, Verdict};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::features::FeatureVector;
use dmp_ibvs_control::supervisor::Mode;
use nalgebra::{DMatrix, DVector, Vector6};

fn condition(summary: &Summary, key: ConditionKey) -> &Condition {
    summary
        .theory
        .iter()
        .find(|c| c.key == key)
        .unwrap_or_else(|| panic!("no condition {key}"))
}

/// The worst (V̇_c − bound)/scale measured on 2026-12-18 (`cargo test --release --test
/// integration corrected -- --nocapture`): the bound held with this margin in each.
const MEASURED_WORST: [(&str, f64); 3] = [("exp1", -0.51), ("exp2", -0.056), ("exp3", -0.36)];

/// V_c of (eq:Vc) computed here, apart from the crate: L_i(s, Z*) from the pinhole's rows, its
/// pseudo-inverse by SVD, ξ_c rotated out of the goal frame.
struct Replay {
    s_star: FeatureVector,
    z_star: [f64; 4],
    k_p: f64,
    epsilon_c: f64,
}

impl Replay {
    fn v_c(&self, r: &StepRecord) -> f64 {
        let mut l = DMatrix::<f64>::zeros(8, 6);
        for j in 0..4 {
            let (x, y, z) = (r.truth.s[2 * j], r.truth.s[2 * j + 1], self.z_star[j]);
            let rows = [
                [-1.0 / z, 0.0, x / z, x * y, -(1.0 + x * x), y],
                [0.0, -1.0 / z, y / z, 1.0 + y * y, -x * y, -x],
            ];
            for (k, row) in rows.iter().enumerate() {
                for (c, v) in row.iter().enumerate() {
                    l[(2 * j + k, c)] = *v;
                }
            }
        }
        let pinv = l.pseudo_inverse(1e-12).expect("full rank");
        let e = DVector::from_column_slice((r.truth.s - self.s_star).as_slice());
        let w = pinv * e;
        let rotation = r.goal_from_camera.rotation.inverse();
        let xi_goal = Vector6::from_column_slice(&r.control.x.as_slice()[6..]);
        let v = rotation * xi_goal.fixed_rows::<3>(0).into_owned();
        let omega = rotation * xi_goal.fixed_rows::<3>(3).into_owned();
        let xi = DVector::from_iterator(6, v.iter().chain(omega.iter()).copied());
        0.5 * self.k_p * w.norm_squared() + 0.5 * xi.norm_squared() + self.epsilon_c * w.dot(&xi)
    }
}

/// Every step's record and the corrected theorem's values.
#[derive(Default)]
struct Collect(Vec<(StepRecord, CorrectedValues)>);

impl Tap for Collect {
    fn step(&mut self, step: &Step<'_>) -> Result<(), TelemetryError> {
        let theory = step.theory.expect("the theory is on by default");
        self.0.push((step.record.clone(), theory.corrected));
        Ok(())
    }
}

#[test]
fn the_measured_derivative_of_v_c_stays_under_its_bound_in_experiments_1_to_3() {
    for (name, measured) in MEASURED_WORST {
        let mut scene = common::load(name);
        scene.features = FeatureSource::Projected;
        let replay = {
            let sim = Simulation::new(scene.clone(), Controller::Switched).expect("simulation");
            let ibvs = sim.controller().ibvs();
            Replay {
                s_star: ibvs.s_star,
                z_star: ibvs.z_star,
                k_p: ibvs.k_p,
                epsilon_c: ibvs.k_p / ibvs.k_v,
            }
        };
        let mut collect = Collect::default();
        let summary = common::run_tapped(scene, Controller::Switched, &mut [&mut collect]);
        let steps = collect.0;
        // Every IBVS sample followed by a step with the marker in front is compared once, at
        // that next step.
        let in_front = |r: &StepRecord| r.truth.depths.iter().all(|z| *z > 0.0);
        let pairs: Vec<_> = steps
            .windows(2)
            .filter(|w| {
                let (a, b) = (&w[0].0, &w[1].0);
                a.control.mode == Mode::Ibvs
                    && a.control.e_i.is_some()
                    && b.step == a.step + 1
                    && in_front(a)
                    && in_front(b)
            })
            .collect();
        let compared: Vec<_> = steps.iter().filter(|(_, c)| c.v_c_dot.is_some()).collect();
        assert!(pairs.len() > 1000, "{name}: {} IBVS samples", pairs.len());
        assert_eq!(
            compared.len(),
            pairs.len(),
            "{name}: every IBVS sample compared once"
        );
        let mut worst = f64::NEG_INFINITY;
        for w in &pairs {
            let ((a, _), (b, c)) = (&w[0], &w[1]);
            let (v_a, v_b) = (replay.v_c(a), replay.v_c(b));
            let replayed = (v_b - v_a) / (b.t - a.t);
            let (reported, bound) = (
                c.v_c_dot.expect("compared"),
                c.v_c_dot_bound.expect("a bound"),
            );
            // V_c itself agrees to 8e-7 at worst over the three runs (the crate's QR
            // pseudo-inverse against nalgebra's SVD), and the difference over a step divides
            // that by dt.
            assert!(
                (replayed - reported).abs() <= 1e-5 * (v_a + v_b) / (b.t - a.t),
                "{name}, t = {:.3} s: V̇_c {replayed} replayed, {reported} reported",
                b.t
            );
            worst = worst.max(reported - bound);
            assert!(
                reported <= bound,
                "{name}, t = {:.3} s: V̇_c = {reported} above its bound {bound}",
                b.t
            );
        }
        let derivative = condition(&summary, ConditionKey::CorrectedDerivative);
        println!(
            "{name}: max V̇_c − bound = {worst:.3e}; {}",
            derivative.detail
        );
        assert_eq!(derivative.verdict, Verdict::Holds, "{name}: {derivative:?}");
        let excess = derivative.value.expect("the worst excess");
        assert!(
            excess <= measured / 3.0,
            "{name}: worst (V̇_c − bound)/scale {excess}, measured {measured}"
        );
        // The run is consistent with the corrected theorem from some time in its IBVS interval on.
        let tail = condition(&summary, ConditionKey::CorrectedTail);
        println!("{name}: {}", tail.detail);
        assert_eq!(tail.verdict, Verdict::Holds, "{name}: {tail:?}");
        let from = tail.value.expect("the tail's start");
        let ibvs_start = pairs.first().map(|w| w[0].0.t).expect("IBVS ran");
        assert!(
            from >= ibvs_start && from < summary.duration,
            "{name}: from {from} s"
        );
    }
}

/// `scenes/exp1_nearly_certified.toml`, the closest setting to a certified run found: a blind
/// start, one switch, convergence, and every premise of the corrected switched theorem holding
/// on the run but (eq:Condition2). That one fails: (κ̲/κ̄)^((N₀+2)/2)δ₁ stays under δ₂, so the
/// switched bound promises nothing (`docs/theorem1.md`, "A certified run").
#[test]
fn the_nearly_certified_scene_meets_every_corrected_premise_but_condition_2() {
    let summary = common::run(common::load("exp1_nearly_certified"));
    common::assert_blind_start_and_one_switch(&summary);
    assert!(summary.converged, "{}", summary.outcome);
    for key in [
        ConditionKey::CorrectedGainCond,
        ConditionKey::CorrectedDerivative,
        ConditionKey::CorrectedErrorBound,
        ConditionKey::CorrectedUltimateBound,
        ConditionKey::CorrectedTail,
        ConditionKey::CorrectedMultipleLyapunov,
        ConditionKey::CorrectedTimeCond,
        ConditionKey::CorrectedTimeCondKappa,
        ConditionKey::CorrectedDecayRates,
        ConditionKey::DwellTimeCondition,
        ConditionKey::Assumption3,
    ] {
        let c = condition(&summary, key);
        assert_eq!(c.verdict, Verdict::Holds, "{key}: {}", c.detail);
    }
    let condition_2 = condition(&summary, ConditionKey::CorrectedCondition2);
    println!("{}", condition_2.detail);
    assert_eq!(condition_2.verdict, Verdict::Fails, "{condition_2:?}");
    // Measured 0.013: (κ̲/κ̄)²δ₁ = 3.2e-5 against δ₂ = 2.4e-3.
    let ratio = condition_2.value.expect("the ratio");
    assert!(ratio < 0.05, "(κ̲/κ̄)^((N₀+2)/2)δ₁/δ₂ = {ratio}");
    let bound = condition(&summary, ConditionKey::CorrectedSwitchedBound);
    assert_eq!(bound.verdict, Verdict::NotApplicable, "{bound:?}");
}
