//! Experiments 2 and 3 and the baselines, headless, with the claims the paper makes of them.

use crate::common;

use common::{load, run_trusting as run};
use dmp_ibvs::summary::{Stop, Switch};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::supervisor::{Mode, SupervisorReading, SupervisorSpec};

/// Algorithm 1's holds replayed from the recorded switch instants alone, not through
/// `supervisor.rs`: switches are counted from a block's start (t = 0 as printed; under
/// `initial_switch` the initial activation counts as one and t_e starts at the first switch);
/// at an IBVS → DMP switch with N_σ ≥ N̄, t_c = (N_σ − N_0)·τ_a − t_e with t_e the time since the
/// block's start, so IBVS may resume at `start + (N_σ − N_0)·τ_a`, and the next block starts at
/// that switch. Returns (index of the switch that set the hold, the release time).
fn replayed_holds(switches: &[Switch], spec: &SupervisorSpec) -> Vec<(usize, f64)> {
    let tau_a = spec.tau_a.expect("the scene sets τ_a");
    let (mut count, mut start) = match spec.reading {
        SupervisorReading::AsPrinted => (0, Some(0.0)),
        SupervisorReading::InitialSwitch => (1, None),
    };
    let mut holds = Vec::new();
    for (k, switch) in switches.iter().enumerate() {
        count += 1;
        let block_start = *start.get_or_insert(switch.t);
        if switch.to == Mode::Dmp && count >= spec.n_bar {
            let excess = f64::from(count) - f64::from(spec.n_0);
            holds.push((k, block_start + excess * tau_a));
            count = 0;
            start = Some(switch.t);
        }
    }
    holds
}

#[test]
fn experiment_2_switches_often_holds_the_dmp_and_converges() {
    let scene = load("exp2");
    let spec = scene.supervisor.clone();
    let windows = scene
        .occluders
        .iter()
        .map(|o| o.windows.len())
        .sum::<usize>();
    let dt = 1.0 / scene.rates.control_hz;
    let summary = run(scene, Controller::Switched);
    assert!(!summary.nan && summary.stop.is_none(), "{:?}", summary.stop);
    // Measured 1.6e-3 m (docs/report, 2026-12-18); the bound is 3× it.
    assert!(
        summary.final_norms.e_p <= 4.8e-3,
        "final ‖e_p‖ = {}",
        summary.final_norms.e_p
    );
    // Every window falls while IBVS runs: one switch in, two per window (out and back in).
    assert_eq!(
        summary.switches.len(),
        1 + 2 * windows,
        "{:#?}",
        summary.switches
    );
    // The holds, as the replay predicts them: where each is set, and IBVS resuming as soon as
    // t > t_v + t_c with the features usable (they are back long before).
    let holds = replayed_holds(&summary.switches, &spec);
    assert!(!holds.is_empty(), "a hold was due: {:#?}", summary.switches);
    let set: Vec<usize> = summary
        .switches
        .iter()
        .enumerate()
        .filter(|(_, s)| s.compensation.is_some())
        .map(|(k, _)| k)
        .collect();
    assert_eq!(
        set,
        holds.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
        "{:#?}",
        summary.switches
    );
    for (k, release) in holds {
        let resume = summary.switches.get(k + 1).expect("IBVS resumes");
        assert_eq!(resume.to, Mode::Ibvs);
        assert!(
            resume.t > release - dt && resume.t <= release + 2.0 * dt,
            "IBVS resumed at {} s, the replay releases it at {release} s",
            resume.t
        );
    }
    assert_lyapunov_per_interval(&summary);
    // The DMP resumed from the current state takes the camera to the goal during the hold, so the
    // last IBVS interval starts within the detected features' floor and stays there.
    let last = summary.intervals.last().expect("intervals");
    assert_eq!(last.mode, Mode::Ibvs);
    assert!(
        last.e_p_start <= DETECTED_FLOOR && last.e_p_end <= DETECTED_FLOOR,
        "{last:?}"
    );
}

/// Below this ‖e_p‖ the detector's corner bias decides where IBVS settles (it ends Experiment 1
/// at 9e-4 and Experiment 2 at 1.6e-3 with detected features, 2026-12-18).
const DETECTED_FLOOR: f64 = 5e-3;

/// Lyapunov functions, per active interval: every DMP interval long enough for its forcing
/// term to fade (≥ τ/5) decreases V_d; every IBVS interval that starts above the detected
/// features' floor decreases the pose error, and one that starts within it ends within it.
/// (Short IBVS intervals need not decrease V_v itself: with detected corners its ė̂_i term
/// carries the detector's noise, about 1e-2 here, above the V_v of a nearly converged start.)
fn assert_lyapunov_per_interval(summary: &dmp_ibvs::summary::Summary) {
    for interval in &summary.intervals {
        let long = interval.end - interval.start >= 5.0;
        let context = format!("{:?} [{}, {}]", interval.mode, interval.start, interval.end);
        match interval.mode {
            Mode::Dmp if long => assert!(
                interval.v_end < interval.v_start,
                "{context}: V_d {} → {}",
                interval.v_start,
                interval.v_end
            ),
            Mode::Dmp => {}
            Mode::Ibvs if interval.e_p_start > DETECTED_FLOOR => assert!(
                interval.e_p_end < interval.e_p_start,
                "{context}: ‖e_p‖ {} → {}",
                interval.e_p_start,
                interval.e_p_end
            ),
            Mode::Ibvs => assert!(
                interval.e_p_end <= DETECTED_FLOOR,
                "{context}: ‖e_p‖ {} → {}",
                interval.e_p_start,
                interval.e_p_end
            ),
        }
    }
}

/// Experiment 2 with the DMP resumed as printed: the hold takes the camera away from the goal
/// (to ‖e_p‖ ≈ 0.03) and the last IBVS interval brings it back, V_v down by two orders of
/// magnitude.
#[test]
fn experiment_2_as_printed_drifts_in_the_hold_and_ibvs_brings_it_back() {
    let mut scene = load("exp2");
    scene.dmp.resume = dmp_ibvs_control::dmp::DmpResume::AsPrinted;
    let summary = run(scene, Controller::Switched);
    assert!(summary.converged, "{}", summary.outcome);
    assert_lyapunov_per_interval(&summary);
    let last = summary.intervals.last().expect("intervals");
    assert_eq!(last.mode, Mode::Ibvs);
    assert!(
        last.e_p_start > 0.02,
        "the hold drifted only to {}",
        last.e_p_start
    );
    common::assert_v_v_falls_100_fold(last, "the last IBVS interval");
}

/// Final ‖e_p‖ of Experiment 3's switched run, measured 2026-12-18.
const M_EXP3: f64 = 1.9e-3;
/// Final ‖e_p‖ of IBVS alone from a visible start, measured 2026-12-18.
const M_IBVS: f64 = 1.4e-3;

#[test]
fn experiment_3_dmp_alone_misses_the_moved_goal_and_the_switched_system_reaches_it() {
    let scene = load("exp3");
    let trained = scene
        .dmp
        .trained_marker_position
        .expect("exp3 trains elsewhere");
    let shift =
        (nalgebra::Vector3::from(scene.marker.position) - nalgebra::Vector3::from(trained)).norm();
    let dmp_only = run(scene.clone(), Controller::Dmp);
    let switched = run(scene, Controller::Switched);
    assert!(dmp_only.switches.is_empty());
    assert!(
        dmp_only.final_norms.e_p >= 0.5 * shift,
        "DMP-only ends {} from the new goal (shift {shift})",
        dmp_only.final_norms.e_p
    );
    assert_eq!(switched.switches.len(), 1);
    // Measured 2026-12-18 (`-- --nocapture`); the bound is 3× it.
    eprintln!(
        "exp3 switched: final ‖e_p‖ = {:.3e}",
        switched.final_norms.e_p
    );
    assert!(
        switched.final_norms.e_p <= 3.0 * M_EXP3,
        "switched ends at {}",
        switched.final_norms.e_p
    );
}

#[test]
fn ibvs_alone_converges_from_a_start_where_the_marker_is_visible() {
    let mut scene = load("exp1");
    scene.robot.initial_q = vec![0.0, -0.65, 0.0, 1.2, 0.0, 1.0, 0.0];
    scene.duration = 25.0;
    let summary = run(scene, Controller::Ibvs);
    assert_eq!(summary.corners_visible_at_start, 4);
    assert!(summary.stop.is_none(), "{:?}", summary.stop);
    eprintln!("IBVS alone: final ‖e_p‖ = {:.3e}", summary.final_norms.e_p);
    assert!(
        summary.final_norms.e_p <= 3.0 * M_IBVS,
        "final ‖e_p‖ = {}",
        summary.final_norms.e_p
    );
}

#[test]
fn ibvs_alone_without_the_marker_stops_instead_of_moving_blind() {
    let summary = run(load("exp1"), Controller::Ibvs);
    let stop = summary.stop.expect("stopped");
    assert!(matches!(stop, Stop::Halted { t: 0.0, .. }), "{stop}");
    assert_eq!(
        summary.steps, 1,
        "stopped at the first step, before any motion"
    );
}
