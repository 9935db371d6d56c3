//! Faults on purpose (`[faults]`, the lens, the camera rate) in Experiment 1 with detected
//! features: each run converges or stops cleanly with its reason; never a NaN, never a silent
//! divergence.

use crate::common;

use dmp_ibvs::closed_loop::Simulation;
use dmp_ibvs::faults::Fault;
use dmp_ibvs::scene::Scene;
use dmp_ibvs::summary::{Outcome, Summary};
use dmp_ibvs_control::controller::Controller;

fn exp1_with(change: impl FnOnce(&mut Scene)) -> Summary {
    let mut scene = common::load("exp1");
    change(&mut scene);
    common::run(scene)
}

/// The run converged, and its final ‖e_p‖ is within 3× of `measured` (the value measured on
/// 2026-12-18 with `cargo test --release --test integration faults -- --nocapture`).
fn assert_converged(summary: &Summary, measured: f64) {
    assert!(!summary.nan, "NaN: {summary}");
    assert!(summary.stop.is_none(), "stopped: {summary}");
    assert!(summary.converged, "{}", summary.outcome);
    let e_p = summary.final_norms.e_p;
    eprintln!("final ‖e_p‖ = {e_p:.3e} (measured {measured:.3e})");
    assert!(
        e_p <= 3.0 * measured,
        "final ‖e_p‖ = {e_p}, measured {measured}: {summary}"
    );
}

// Final ‖e_p‖ measured per run (see `assert_converged`).
const M_DROPOUTS: f64 = 7.2e-4;
const M_FALSE_DETECTIONS: f64 = 5.7e-4;
const M_LATE: f64 = 3.0e-3;
const M_TEN_FPS: f64 = 8.6e-4;
const M_DISTORTION: f64 = 1.8e-3;

/// Frames a camera with faults may miss in a row before the marker counts as lost.
const HOLD_FRAMES: usize = 3;

#[test]
fn detection_dropouts_of_one_frame_in_five_converge_when_short_gaps_are_held() {
    let summary = exp1_with(|s| {
        s.faults.dropout_probability = 0.2;
        s.vision.hold_frames = HOLD_FRAMES;
    });
    assert!(summary.faulted_frames > 100, "{summary}");
    assert_converged(&summary, M_DROPOUTS);
}

/// As the paper: every frame without the marker loses it. Dropouts then switch σ so often that
/// Algorithm 1 enforces the average dwell time and holds the DMP; the run ends where it is and
/// says why, without a NaN or a divergence.
#[test]
fn without_a_hold_dropouts_make_algorithm_1_hold_the_dmp_and_the_run_says_so() {
    let summary = exp1_with(|s| s.faults.dropout_probability = 0.2);
    assert!(!summary.nan && summary.stop.is_none(), "{summary}");
    assert!(summary.switches.len() > 5, "{summary}");
    assert!(
        summary.switches.iter().any(|s| s.compensation.is_some()),
        "{summary}"
    );
    // Measured: IBVS gets bursts of a few frames between holds, and the run ends 0.23 m from
    // the goal. It must end so and say why (a converged run would mean the faults did not
    // reach Algorithm 1).
    assert!(
        matches!(summary.outcome, Outcome::Far { .. }),
        "{}",
        summary.outcome
    );
}

#[test]
fn false_detections_are_caught_by_the_trust_gates_and_the_run_converges() {
    let mut scene = common::load("exp1");
    scene.faults.spike_probability = 0.1;
    scene.faults.spike_px = 15.0;
    scene.vision.hold_frames = HOLD_FRAMES;
    let (mut spiked, mut caught) = (0, 0);
    let summary = common::run_observed(scene, Controller::Switched, &mut |r| {
        if matches!(r.fault, Some(Fault::Spike { .. })) {
            spiked += 1;
            caught += u32::from(r.rejection.is_some());
        }
    });
    assert!(spiked > 30, "{summary}");
    // A corner 15 px off is no longer a corner: every spiked detection is rejected.
    assert_eq!(
        caught, spiked,
        "{caught} of {spiked} spiked detections rejected"
    );
    assert_converged(&summary, M_FALSE_DETECTIONS);
}

#[test]
fn features_three_frames_late_still_converge() {
    let summary = exp1_with(|s| s.faults.latency_frames = 3);
    assert_converged(&summary, M_LATE);
}

#[test]
fn a_camera_at_10_fps_still_converges() {
    let summary = exp1_with(|s| {
        s.rates.camera_hz = 10.0;
        s.vision.image_log_hz = 5.0;
    });
    assert_converged(&summary, M_TEN_FPS);
}

#[test]
fn the_published_lens_distortion_in_the_loop_still_converges() {
    let summary = exp1_with(|s| {
        s.vision.distortion = Some([0.01534, -0.04326, -0.00119, -0.00148, 0.00896]);
    });
    assert_eq!(summary.switches.len(), 1, "{summary}");
    assert_converged(&summary, M_DISTORTION);
}

/// The track follows accepted detections only: after a detection the gates reject (here a
/// spiked one), the next frame is searched whole instead of around what was rejected.
#[test]
fn a_rejected_detection_does_not_steer_the_next_search() {
    let mut scene = common::load("exp1");
    scene.faults.spike_probability = 0.1;
    scene.faults.spike_px = 15.0;
    let mut sim = Simulation::new(scene, Controller::Switched).expect("simulation");
    let mut rejected = 0;
    while sim.time() < 40.0 && rejected < 10 {
        let record = sim.step().expect("step");
        if record.rejection.is_some() {
            rejected += 1;
            let track = sim.track().expect("the scene tracks the marker");
            assert!(
                !track.is_following(),
                "t = {}: the track follows a rejected detection",
                record.t
            );
        }
    }
    assert_eq!(rejected, 10, "spiked detections rejected by 40 s");
}
