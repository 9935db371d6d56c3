use super::*;

fn supervisor(tau_a: f64, n_bar: u32, n_0: u32) -> Supervisor {
    Supervisor::new(&SupervisorSpec {
        tau_a: Some(tau_a),
        n_bar,
        n_0,
        ..SupervisorSpec::default()
    })
}

/// Drive the supervisor with a visibility script sampled every `dt`; returns the decisions.
fn drive(s: &mut Supervisor, dt: f64, script: &[(f64, bool)]) -> Vec<(f64, Decision)> {
    let mut out = Vec::new();
    let end = script.last().map_or(0.0, |(t, _)| *t);
    let mut k = 0;
    loop {
        let t = k as f64 * dt;
        if t > end + 1e-9 {
            break;
        }
        let usable = script
            .iter()
            .rev()
            .find(|(start, _)| *start <= t + 1e-9)
            .is_some_and(|(_, u)| *u);
        out.push((t, s.decide(t, usable)));
        k += 1;
    }
    out
}

#[test]
fn tau_a_by_formula_is_ln_mu_over_beta_minus_epsilon() {
    let s = Supervisor::new(&SupervisorSpec::default());
    let expected = 10.67f64.ln() / (0.77 - 0.0077);
    assert!((s.tau_a - expected).abs() < 1e-12);
    assert!((s.tau_a - 3.105).abs() < 1e-3, "τ_a = {}", s.tau_a);
}

#[test]
fn starts_in_dmp_and_never_runs_ibvs_without_usable_features() {
    let mut s = supervisor(13.82, 5, 2);
    let decisions = drive(&mut s, 0.1, &[(0.0, false), (5.0, false)]);
    assert!(
        decisions
            .iter()
            .all(|(_, d)| d.mode == Mode::Dmp && !d.switched)
    );
    assert_eq!(s.n_sigma, 0);
    assert!((s.t_d - 5.0).abs() < 1e-9);
}

#[test]
fn usable_at_time_zero_still_starts_in_dmp_because_t_must_exceed_t_v() {
    let mut s = supervisor(13.82, 5, 2);
    assert_eq!(s.decide(0.0, true).mode, Mode::Dmp);
    assert_eq!(s.decide(0.01, true).mode, Mode::Ibvs);
}

#[test]
fn dmp_to_ibvs_counts_a_switch_and_accumulates_the_dmp_interval() {
    let mut s = supervisor(13.82, 5, 2);
    s.decide(0.0, false);
    s.decide(1.0, false);
    let d = s.decide(2.0, true);
    assert_eq!(d.mode, Mode::Ibvs);
    assert!(d.switched);
    assert_eq!(s.n_sigma, 1);
    assert!((s.t_e - 1.0).abs() < 1e-12, "t_e += t_d − t_v = 1 − 0");
    assert_eq!(s.t_c, 0.0);
    assert_eq!(s.t_v, 2.0);
}

#[test]
fn ibvs_to_dmp_below_n_bar_counts_without_compensation() {
    let mut s = supervisor(13.82, 5, 2);
    drive(&mut s, 1.0, &[(0.0, false), (2.0, true), (4.0, false)]);
    // DMP 0..1, IBVS 2..3, DMP from 4: two switches, t_e = (1 − 0) + (3 − 1).
    assert_eq!(s.n_sigma, 2);
    assert!((s.t_e - 3.0).abs() < 1e-12);
    assert_eq!(s.t_c, 0.0);
}

#[test]
fn reaching_n_bar_sets_compensation_and_resets_the_count() {
    let mut s = supervisor(10.0, 3, 2);
    // Fast switches every second: D I D I ... each interval 1 s long.
    let script: Vec<(f64, bool)> = (0..6).map(|k| (f64::from(k), k % 2 == 1)).collect();
    let decisions = drive(&mut s, 1.0, &script);
    let set: Vec<_> = decisions
        .iter()
        .filter(|(_, d)| d.compensation_set)
        .collect();
    assert_eq!(set.len(), 1, "compensation set exactly once");
    let (t_set, _) = set[0];
    assert_eq!(*t_set, 4.0, "the IBVS → DMP switch at t = 4");
    // As printed, the first DMP → IBVS switch at t = 1 is not counted (t_d = t_v = 0 then);
    // t = 2 (N=1, t_e=1), t = 3 (N=2, t_e=2), t = 4 (N=3, t_e=3) → t_c = (3 − 2)·10 − 3 = 7.
    assert!((s.t_c - 7.0).abs() < 1e-12, "t_c = {}", s.t_c);
    assert_eq!(s.n_sigma, 0);
    assert_eq!(s.t_e, 0.0);
}

#[test]
fn compensation_holds_the_dmp_while_features_are_usable() {
    let mut s = supervisor(10.0, 3, 2);
    let script: Vec<(f64, bool)> = (0..6).map(|k| (f64::from(k), k % 2 == 1)).collect();
    drive(&mut s, 1.0, &script);
    let release = s.t_v + s.t_c;
    let held = s.decide(release - 0.5, true);
    assert_eq!(held.mode, Mode::Dmp);
    assert!(held.held);
    assert!((s.compensation_left(release - 0.5) - 0.5).abs() < 1e-9);
    let resumed = s.decide(release + 0.5, true);
    assert_eq!(resumed.mode, Mode::Ibvs);
    assert!(resumed.switched && !resumed.held);
    assert_eq!(s.t_c, 0.0, "t_c cleared on the DMP → IBVS switch");
}

#[test]
fn compensation_formula_is_n_sigma_minus_n0_times_tau_a_minus_t_e() {
    let mut s = supervisor(10.0, 2, 1);
    s.decide(0.0, false);
    s.decide(1.0, false); // t_d = 1
    s.decide(2.0, true); // D→I: t_e = 1, N = 1, t_v = 2
    s.decide(2.5, true); // t_v = 2.5
    let d = s.decide(3.0, false); // I→D: N = 2, t_e = 1 + (2.5 − 1) = 2.5 → t_c = (2 − 1)·10 − 2.5
    assert!(d.compensation_set && d.switched);
    assert!((s.t_c - 7.5).abs() < 1e-12);
}

#[test]
fn staying_in_ibvs_counts_nothing() {
    let mut s = supervisor(13.82, 5, 2);
    drive(&mut s, 0.5, &[(0.0, false), (1.0, true), (10.0, true)]);
    assert_eq!(s.n_sigma, 1);
    assert_eq!(s.t_v, 10.0);
}

/// The paper's Experiment 2 switch instants, replayed with a 1 ms supervisor period: features
/// usable on [15.56, 16.44) and [19.12, 21.48), and again from 22 s on (the paper says they were
/// visible while the DMP was held). Returns when IBVS resumes after 21.48 s, and the t_c set.
fn replay_experiment_2(reading: SupervisorReading) -> (f64, f64) {
    let mut s = Supervisor::new(&SupervisorSpec {
        tau_a: Some(13.82),
        n_bar: 5,
        n_0: 2,
        reading,
        ..SupervisorSpec::default()
    });
    let usable = |t: f64| (15.56..16.44).contains(&t) || (19.12..21.48).contains(&t) || t >= 22.0;
    let mut compensation = 0.0;
    for k in 0..80_000 {
        let t = f64::from(k) * 1e-3;
        let d = s.decide(t, usable(t));
        if d.compensation_set {
            compensation = s.t_c;
        }
        if t > 21.48 && d.mode == Mode::Ibvs {
            return (t, compensation);
        }
    }
    (f64::INFINITY, compensation)
}

#[test]
fn as_printed_the_papers_switches_trigger_no_compensation() {
    let (resume, compensation) = replay_experiment_2(SupervisorReading::AsPrinted);
    assert_eq!(compensation, 0.0, "N_σ reaches only 4 by 21.48 s");
    assert!(
        (resume - 22.0).abs() < 2e-3,
        "IBVS resumes as soon as the features are back: {resume}"
    );
}

#[test]
fn counting_the_initial_activation_reproduces_the_papers_57_s() {
    let (resume, compensation) = replay_experiment_2(SupervisorReading::InitialSwitch);
    // t_c = (5 − 2)·13.82 − (21.48 − 15.56) = 35.54 s, from t_v ≈ 21.48 s.
    assert!((compensation - 35.54).abs() < 5e-3, "t_c = {compensation}");
    assert!(
        (resume - 57.02).abs() < 5e-3,
        "IBVS resumes at {resume} (paper: 57.08 s)"
    );
}

/// The case: N̄ = 2, N_0 = 3 built directly (a scene refuses it). Two fast switches give
/// t_c = (2 − 3)·τ_a − t_e < 0, not (2³² − 1)·τ_a: no hold, IBVS resumes at once.
#[test]
fn compensation_with_n_0_above_n_bar_does_not_wrap() {
    let mut s = supervisor(10.0, 2, 3);
    s.decide(0.0, false);
    s.decide(1.0, false);
    s.decide(2.0, true);
    s.decide(2.5, true);
    let d = s.decide(3.0, false);
    assert!(d.compensation_set);
    assert!((s.t_c - (-10.0 - 2.5)).abs() < 1e-12, "t_c = {}", s.t_c);
    assert_eq!(s.decide(3.1, true).mode, Mode::Ibvs);
}
