//! The paper's theorems checked on runs: V_d under the envelope of (eq:Vd_soln) in
//! Experiments 1–3, a broken gain condition reported, and μ and the dwell-time check replayed
//! from a recording.

use crate::common;

use common::load;
use dmp_ibvs::closed_loop::{Simulation, StepRecord};
use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs::summary::Summary;
use dmp_ibvs::theory::{Condition, ConditionKey, Verdict};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::dmp::Weights;
use dmp_ibvs_control::supervisor::Mode;
use dmp_ibvs_control::theory::dmp_bound::DmpConstants;
use nalgebra::DMatrix;
use std::collections::BTreeMap;
use std::path::Path;

fn condition(summary: &Summary, key: ConditionKey) -> &Condition {
    summary
        .theory
        .iter()
        .find(|c| c.key == key)
        .unwrap_or_else(|| panic!("no condition {key} in {:#?}", summary.theory))
}

/// The largest V_d over (eq:Vd_soln)'s envelope measured per experiment on 2026-12-18
/// (`cargo test --release --test integration theory::v_d -- --nocapture`); the test allows 3×.
/// The worst is the first DMP sample, V_d(t₀)/(V_d(t₀) + ϱ̄), the same start in all three.
const MEASURED_WORST: [(&str, f64); 3] = [("exp1", 3.5e-10), ("exp2", 3.5e-10), ("exp3", 3.5e-10)];

/// (eq:Vd_soln)'s envelope computed here from the gains, ε₂, the fitted weights scaled as the
/// controller scaled its forcing term, and Ψ̄ (whose search the crate's unit tests check):
/// λ_d, γ̄_d (P_d's 2×2 blocks in closed form), Θ̄ (the largest singular value of each weight
/// matrix), C, β₂, ϖ, ϱ̄ and c̲₃ as Theorem 2's proof writes them.
struct Envelope {
    beta_2: f64,
    c_3: f64,
    varrho_bar: f64,
}

impl Envelope {
    fn new(weights: &Weights, epsilon_2: f64, psi_bar: f64, scale: &[f64]) -> Self {
        let g = &weights.gains;
        let (tau, e) = (g.tau, epsilon_2);
        let lambda_d = [
            e * g.beta_v.powi(2) / tau.powi(2),
            4.0 * tau * g.beta_v - 1.5 * e,
            e * g.beta_w.powi(2) / tau.powi(2),
            4.0 * tau * g.beta_w - 1.5 * e,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        let block_max = |a: f64| {
            let d = tau * tau / 2.0;
            (a + d) / 2.0 + (((a - d) / 2.0).powi(2) + (e / 4.0).powi(2)).sqrt()
        };
        let gamma_d_upper =
            block_max(g.alpha_v * g.beta_v / 2.0).max(block_max(g.alpha_w * g.beta_w / 2.0));
        let largest_singular = |rows: &[[f64; 3]], offset: usize| {
            let m = DMatrix::from_fn(rows.len(), 3, |i, j| rows[i][j] * scale[offset + j]);
            m.singular_values().max()
        };
        let theta_bar =
            largest_singular(&weights.theta_p, 0).max(largest_singular(&weights.theta_o, 3));
        let alpha_lower = g.alpha_zp.min(g.alpha_zo) / tau;
        let c = (e * theta_bar * psi_bar / (2.0 * tau * tau)).max(theta_bar * psi_bar);
        let beta_2 = lambda_d / (2.0 * gamma_d_upper);
        let varpi = c * c / lambda_d;
        Self {
            beta_2,
            c_3: beta_2.min(2.0 * alpha_lower),
            varrho_bar: varpi / (beta_2 - 2.0 * alpha_lower).abs(),
        }
    }

    fn at(&self, v_d_start: f64, elapsed: f64) -> f64 {
        v_d_start * (-self.beta_2 * elapsed).exp() + self.varrho_bar * (-self.c_3 * elapsed).exp()
    }
}

/// Replays (eq:Vd_soln) from the records alone: each DMP interval's envelope from its first
/// sample (and the forcing scale the controller took then), checked at every DMP sample.
/// Returns the samples checked and the largest ratio.
fn replay_vd_envelope(
    weights: &Weights,
    epsilon_2: f64,
    psi_bar: f64,
    records: &[StepRecord],
) -> (usize, f64) {
    let (mut start, mut checked, mut worst) = (None, 0, 0.0_f64);
    for r in records {
        let (Mode::Dmp, Some(v_d)) = (r.control.mode, r.control.v_d) else {
            start = None;
            continue;
        };
        let (t_0, v_0, envelope) = start.get_or_insert_with(|| {
            let scale = r.control.forcing_scale;
            (
                r.t,
                v_d,
                Envelope::new(weights, epsilon_2, psi_bar, scale.as_slice()),
            )
        });
        worst = worst.max(v_d / envelope.at(*v_0, r.t - *t_0));
        checked += 1;
    }
    (checked, worst)
}

#[test]
fn v_d_stays_under_its_envelope_in_experiments_1_to_3_with_projected_features() {
    for (name, measured) in MEASURED_WORST {
        let mut scene = load(name);
        scene.features = FeatureSource::Projected;
        let (weights, epsilon_2, psi_bar) = {
            let sim = Simulation::new(scene.clone(), Controller::Switched).expect("simulation");
            let controller = sim.controller();
            let epsilon_2 = controller.params().epsilon_2;
            let constants = DmpConstants::new(controller.weights(), epsilon_2);
            assert!(constants.premises_hold(), "{name}: {constants:?}");
            (controller.weights().clone(), epsilon_2, constants.psi_bar)
        };
        let mut records = Vec::new();
        let summary = common::run_observed(scene, Controller::Switched, &mut |r| {
            records.push(r.clone())
        });
        let (checked, worst) = replay_vd_envelope(&weights, epsilon_2, psi_bar, &records);
        println!("{name}: V_d at most {worst:.3e} of its envelope over {checked} DMP samples");
        assert!(checked > 100, "{name}: {checked} DMP samples");
        assert!(
            worst <= 3.0 * measured,
            "{name}: V_d reached {worst} of its envelope, measured {measured}"
        );
        let vd = condition(&summary, ConditionKey::VdSoln);
        assert_eq!(vd.verdict, Verdict::Holds, "{name}: {vd:?}");
        let reported = vd.value.expect("the ratio");
        assert!(
            (reported - worst).abs() <= 1e-6 * worst,
            "{name}: the summary says {reported}, the independent replay {worst}"
        );
        // Assumption 4 holds with Θ̄ and Ψ̄ computed from the fitted weights.
        let forcing = condition(&summary, ConditionKey::Assumption4);
        assert_eq!(forcing.verdict, Verdict::Holds, "{name}: {forcing:?}");
    }
}

/// α_v ≠ 4β_v breaks (eq:DMP_gain_cond): the summary says so, with λ_d.
#[test]
fn a_scene_with_alpha_v_not_four_beta_v_reports_the_dmp_gain_condition_failing() {
    let mut scene = projected("exp1", 2.0);
    scene.dmp.alpha_v = 3.0 * scene.dmp.beta_v;
    let summary = common::run(scene);
    let gain = condition(&summary, ConditionKey::DmpGainCond);
    assert_eq!(gain.verdict, Verdict::Fails, "{gain:?}");
    let shipped = common::run(projected("exp1", 2.0));
    assert_eq!(
        condition(&shipped, ConditionKey::DmpGainCond).verdict,
        Verdict::Holds,
        "the shipped gains satisfy it"
    );
    assert!(summary.to_string().contains("fails eq:DMP_gain_cond"));
    // Every table indexes the conditions by position: the summary keeps the keys' order.
    let keys: Vec<ConditionKey> = summary.theory.iter().map(|c| c.key).collect();
    assert_eq!(keys, ConditionKey::all().collect::<Vec<_>>());
}

/// A baseline runs one subsystem: Theorem 3's conditions on the switching signal are n/a for
/// it, with the reason, while the switched system has them checked.
#[test]
fn a_baseline_has_no_switching_conditions() {
    let theorem_3 = [
        ConditionKey::DwellTimeCondition,
        ConditionKey::TimeCond,
        ConditionKey::DecayRates,
        ConditionKey::SwitchedBound,
    ];
    let dmp = common::run_observed(projected("exp1", 2.0), Controller::Dmp, &mut |_| {});
    for key in theorem_3 {
        let c = condition(&dmp, key);
        assert_eq!(c.verdict, Verdict::NotApplicable, "{c:?}");
        assert!(c.detail.contains("σ is constant"), "{c:?}");
    }
    let switched = common::run(projected("exp1", 2.0));
    assert_eq!(
        condition(&switched, ConditionKey::DwellTimeCondition).verdict,
        Verdict::Holds
    );
    assert_eq!(
        condition(&switched, ConditionKey::DecayRates).verdict,
        Verdict::Fails
    );
}

/// `scenes/NAME.toml` with projected features, run for `duration` seconds.
fn projected(name: &str, duration: f64) -> dmp_ibvs::scene::Scene {
    let mut scene = load(name);
    scene.features = FeatureSource::Projected;
    scene.duration = duration;
    scene
}

/// Run the switched system on `scene` for its duration, saving its recording to a temporary
/// file named after `name`: the summary, the file (removed with the returned guard) and the
/// control rate.
fn run_saved(scene: dmp_ibvs::scene::Scene, name: &str) -> (Summary, tempfile::TempPath, f64) {
    let file = tempfile::Builder::new()
        .prefix(name)
        .suffix(".rrd")
        .tempfile()
        .expect("temporary file")
        .into_temp_path();
    let control_hz = scene.rates.control_hz;
    let summary = common::record(scene, &file);
    (summary, file, control_hz)
}

/// Experiment 1 from run 7 of `sweeps/exp1_starts.toml`: IBVS takes over where sym{L̂⁺L_i}
/// is not positive definite. The summary says Assumption 3 fails, with the eigenvalue, the
/// recording's `events/theory` says when, and the run converges all the same.
#[test]
fn a_start_where_assumption_3_fails_is_reported_and_logged() {
    let mut scene = load("exp1");
    let dq = [0.0715, 0.1448, 0.2341, -0.3211, 0.2276, -0.3198, -0.0824];
    for (q, d) in scene.robot.initial_q.iter_mut().zip(dq) {
        *q += d;
    }
    let (summary, file, _) = run_saved(scene, "assumption3");
    let assumption = condition(&summary, ConditionKey::Assumption3);
    assert_eq!(assumption.verdict, Verdict::Fails, "{assumption:?}");
    assert!(assumption.value.is_some_and(|v| v < 0.0), "{assumption:?}");
    assert!(summary.converged, "{}", summary.outcome);
    let events = texts(&file, "events/theory");
    assert!(
        events.iter().any(|t| t.contains("Assumption 3 fails")),
        "{events:#?}"
    );
}

/// Every scalar of `entity` in a recording, by control step.
fn scalars_by_step(file: &Path, entity: &str) -> BTreeMap<i64, Vec<f64>> {
    let component = rerun::Scalars::descriptor_scalars().component;
    let timeline = rerun::TimelineName::from(dmp_ibvs::telemetry::STEP);
    let mut out = BTreeMap::new();
    for chunk in crate::common::chunks_of(file, entity) {
        let indices = chunk.iter_component_indices(timeline, component);
        for ((step, _), values) in indices.zip(chunk.iter_slices::<f64>(component)) {
            out.insert(step.as_i64(), values.to_vec());
        }
    }
    out
}

/// Every text logged under `entity` in a recording.
fn texts(file: &Path, entity: &str) -> Vec<String> {
    let component = rerun::TextLog::descriptor_text().component;
    let mut out = Vec::new();
    for chunk in crate::common::chunks_of(file, entity) {
        for row in chunk.iter_slices::<String>(component) {
            out.extend(row.iter().map(|text| text.as_str().to_owned()));
        }
    }
    out
}

/// μ and the average dwell time, replayed from the recorded V_d(x), V_v(x), usability and σ of
/// Experiment 2 (five switches), agree with what the run reported.
#[test]
fn mu_and_the_dwell_time_check_agree_with_a_replay_of_the_recording() {
    let mut scene = load("exp2");
    scene.features = FeatureSource::Projected;
    let (tau_a, n_0, beta, epsilon, mu_scene) = {
        let s = &scene.supervisor;
        let tau_a = s.tau_a.expect("exp2 sets τ_a");
        (tau_a, s.n_0, s.beta, s.epsilon_fraction * s.beta, s.mu)
    };
    let (summary, file, control_hz) = run_saved(scene, "replay");

    let v_d = scalars_by_step(&file, "signals/theory/V_d");
    let v_v = scalars_by_step(&file, "signals/theory/V_v");
    let usable = scalars_by_step(&file, "signals/usable");
    let mode = scalars_by_step(&file, "signals/mode");
    let sim_time = |step: i64| step as f64 / control_hz;
    assert!(v_d.len() as u64 == summary.steps, "V_d at every step");
    let mut mu = 0.0_f64;
    for (step, v_v) in &v_v {
        let (Some(v_d), Some(usable)) = (v_d.get(step), usable.get(step)) else {
            continue;
        };
        if usable[0] == 1.0 && v_d[0] > 0.0 && v_v[0] > 0.0 {
            mu = mu.max((v_v[0] / v_d[0]).max(v_d[0] / v_v[0]));
        }
    }
    let measured = condition(&summary, ConditionKey::MultipleLyapunov);
    let reported = measured.value.expect("μ measured");
    assert!(
        (reported - mu).abs() <= 1e-9 * mu,
        "μ: the run says {reported}, the replay {mu}"
    );
    assert_eq!(
        measured.verdict == Verdict::Holds,
        mu <= mu_scene,
        "{measured:?}"
    );

    // σ's switch instants from the mode lane, and the worst window [t̲, t) by brute force over
    // every pair of control steps.
    let modes: Vec<(i64, f64)> = mode.iter().map(|(s, v)| (*s, v[0])).collect();
    let switches: Vec<f64> = modes
        .windows(2)
        .filter(|pair| pair[0].1 != pair[1].1)
        .map(|pair| sim_time(pair[1].0))
        .collect();
    assert_eq!(switches.len(), summary.switches.len(), "{switches:?}");
    assert!(
        switches.len() >= 4,
        "Experiment 2 switches often: {switches:?}"
    );
    let steps = summary.steps as i64;
    let mut worst = 0.0_f64;
    for start in 0..steps {
        let t_start = sim_time(start);
        let in_window = |end: f64| {
            switches
                .iter()
                .filter(|t| **t >= t_start && **t < end)
                .count()
        };
        for t_end in switches.iter().map(|t| t + 1e-9) {
            if t_end > t_start {
                let excess = in_window(t_end) as f64 - (t_end - t_start) / tau_a;
                worst = worst.max(excess);
            }
        }
    }
    let dwell = condition(&summary, ConditionKey::DwellTimeCondition);
    let reported = dwell.value.expect("the worst window");
    assert!(
        (reported - worst).abs() < 1e-6,
        "worst N_σ − (t − t̲)/τ_a: the run says {reported}, the replay {worst}"
    );
    assert_eq!(
        dwell.verdict == Verdict::Holds,
        worst <= f64::from(n_0),
        "{dwell:?}"
    );
    let time_cond = condition(&summary, ConditionKey::TimeCond);
    let needed = mu.ln() / (beta - epsilon);
    assert!(
        (time_cond.value.expect("ln μ/(β̲ − ε)") - needed).abs() <= 1e-9 * needed.abs(),
        "{time_cond:?} against {needed}"
    );
    assert_eq!(time_cond.verdict == Verdict::Holds, tau_a > needed);
    // The violation was logged as it began, naming the equation and its numbers.
    let events = texts(&file, "events/theory");
    let named = events
        .iter()
        .find(|t| t.contains("(eq:Dwell_time_condition) fails"));
    assert!(
        named.is_some_and(|t| t.contains("> N_0 = 2")),
        "events/theory: {events:#?}"
    );
    let last_mu = scalars_by_step(&file, "signals/theory/mu");
    let logged = last_mu.values().last().expect("μ logged")[0];
    assert!(
        (logged - mu).abs() <= 1e-9 * mu,
        "the last logged μ {logged}"
    );
}

/// What a run hands its taps of the theory, step by step, and the camera's path.
#[derive(Default)]
struct TheoryOff {
    samples: usize,
    poses: Vec<nalgebra::Isometry3<f64>>,
}

impl dmp_ibvs::run::Tap for TheoryOff {
    fn step(
        &mut self,
        step: &dmp_ibvs::run::Step<'_>,
    ) -> Result<(), dmp_ibvs::telemetry::TelemetryError> {
        self.samples += usize::from(step.theory.is_some());
        self.poses.push(step.record.arm.world_from_camera);
        Ok(())
    }
}

/// A run without the theory has no theory views in its layout (they would be empty), and keeps
/// every other view.
#[test]
fn a_run_without_the_theory_lays_out_no_theory_views() {
    let dir = tempfile::tempdir().expect("temp dir");
    let files = [true, false].map(|enabled| {
        let mut scene = load("exp1");
        scene.duration = 0.05;
        scene.theory.enabled = enabled;
        let file = dir.path().join(format!("theory_{enabled}.rrd"));
        common::record(scene, &file);
        common::view_names(&file)
    });
    let [on, off] = &files;
    let theory: Vec<&String> = on.difference(off).collect();
    let named = ["theory:", "χ = ", "corrected Theorem 1"];
    assert!(!theory.is_empty() && off.is_subset(on), "{off:#?}");
    for view in &theory {
        assert!(
            named.iter().any(|n| view.starts_with(n)),
            "{view} is not a theory view"
        );
    }
    let left: Vec<&String> = off
        .iter()
        .filter(|v| named.iter().any(|n| v.starts_with(n)))
        .collect();
    assert!(left.is_empty(), "theory views without the theory: {left:?}");
}

/// `theory.enabled = false` (`run --theory off`): the taps get no theory sample and the summary
/// no condition, and the loop is the same run bit for bit (the tap never steers it): the same
/// camera path and the same switch instants as with the theory on.
#[test]
fn the_theory_off_checks_nothing_and_changes_nothing_in_the_loop() {
    let mut scene = load("exp1_free_camera");
    scene.features = FeatureSource::Projected;
    let mut runs = [true, false].map(|enabled| {
        let mut scene = scene.clone();
        scene.theory.enabled = enabled;
        let mut tap = TheoryOff::default();
        let summary = common::run_tapped(scene, Controller::Switched, &mut [&mut tap]);
        (summary, tap)
    });
    let [(on, on_tap), (off, off_tap)] = &mut runs;
    assert_eq!(on_tap.samples, on_tap.poses.len());
    assert!(!on.theory.is_empty());
    assert_eq!(off_tap.samples, 0);
    assert!(off.theory.is_empty(), "{:#?}", off.theory);
    assert_eq!(on_tap.poses, off_tap.poses);
    let instants = |s: &Summary| s.switches.iter().map(|w| w.t).collect::<Vec<_>>();
    assert_eq!(instants(on), instants(off));
    assert_eq!(on.switches.len(), 1);
}
