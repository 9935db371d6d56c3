//! Experiments 2 and 3 and the baselines, headless, with the claims the paper makes of them.

use crate::common;

use common::{load, run_trusting as run};
use dmp_ibvs::closed_loop::Controller;
use dmp_ibvs::summary::Summary;
use dmp_ibvs::supervisor::Mode;

/// Switches in [0, t).
fn switches_before(summary: &Summary, t: f64) -> usize {
    summary.switches.iter().filter(|s| s.t < t).count()
}

#[test]
fn experiment_2_switches_often_holds_the_dmp_and_converges() {
    let scene = load("exp2");
    let (n_0, tau_a) = (
        f64::from(scene.supervisor.n_0),
        scene.supervisor.tau_a.unwrap_or(f64::NAN),
    );
    let summary = run(scene, Controller::Switched);
    assert!(summary.switches.len() >= 4, "{:#?}", summary.switches);
    assert!(!summary.nan && !summary.diverged);
    assert!(
        summary.final_norms.e_p <= 0.02,
        "final ‖e_p‖ = {}",
        summary.final_norms.e_p
    );
    // Dwell-time compensation at work: some IBVS → DMP switch set t_c, and the DMP stayed active
    // past the end of the last occlusion (22.3 s) until the compensation had elapsed.
    let held = summary
        .switches
        .iter()
        .position(|s| s.reason.contains("compensation t_c"))
        .expect("a compensation was set");
    let resume = &summary.switches[held + 1];
    assert_eq!(resume.to, Mode::Ibvs);
    assert!(
        resume.t > 22.3 + 10.0,
        "IBVS resumed only at {} s",
        resume.t
    );
    // The average-dwell-time condition N_σ(t, 0) ≤ N_0 + t/τ_a holds where Algorithm 1 restores
    // it: just before IBVS resumes after the compensation, and over the whole run.
    for t in [resume.t, summary.duration] {
        let n = switches_before(&summary, t) as f64;
        assert!(
            n <= n_0 + t / tau_a + 1e-6,
            "N_σ(0, {t}) = {n} > {n_0} + {t}/{tau_a}"
        );
    }
    // State continuity: e_p does not jump at a switch (one control step apart).
    for pair in summary.intervals.windows(2) {
        let jump = (pair[1].e_p_start - pair[0].e_p_end).abs();
        assert!(jump < 5e-3, "‖e_p‖ jumps by {jump} at {} s", pair[1].start);
    }
    // Lyapunov functions, per active interval: every DMP interval long enough for its forcing
    // term to fade (≥ τ/5) decreases V_d; every IBVS interval decreases the pose error, and the
    // last one takes V_v down by two orders of magnitude. (Short IBVS intervals need not
    // decrease V_v itself: with detected corners its ė̂_i term carries the detector's noise, about
    // 1e-2 here, above the V_v of a nearly converged start: V_v falls to its bound, not to 0.)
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
            Mode::Ibvs => assert!(
                interval.e_p_end < interval.e_p_start,
                "{context}: ‖e_p‖ {} → {}",
                interval.e_p_start,
                interval.e_p_end
            ),
        }
    }
    let last = summary.intervals.last().expect("intervals");
    assert_eq!(last.mode, Mode::Ibvs);
    assert!(
        last.v_end <= 0.01 * last.v_start,
        "final V_v {} → {}",
        last.v_start,
        last.v_end
    );
}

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
    assert!(
        switched.final_norms.e_p <= 0.02,
        "switched ends at {}",
        switched.final_norms.e_p
    );
}

#[test]
fn ibvs_alone_converges_from_a_start_where_the_marker_is_visible() {
    let mut scene = load("exp1");
    scene.robot.initial_q = [0.0, -0.65, 0.0, 1.2, 0.0, 1.0, 0.0];
    scene.duration = 25.0;
    let summary = run(scene, Controller::Ibvs);
    assert_eq!(summary.corners_visible_at_start, 4);
    assert!(summary.stopped.is_none(), "{:?}", summary.stopped);
    assert!(
        summary.final_norms.e_p <= 0.02,
        "final ‖e_p‖ = {}",
        summary.final_norms.e_p
    );
}

#[test]
fn ibvs_alone_without_the_marker_stops_instead_of_moving_blind() {
    let summary = run(load("exp1"), Controller::Ibvs);
    let reason = summary.stopped.expect("stopped");
    assert!(reason.contains("not usable"), "{reason}");
    assert_eq!(
        summary.steps, 1,
        "stopped at the first step, before any motion"
    );
}
