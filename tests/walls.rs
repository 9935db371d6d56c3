//! Behind the walls (`scenes/exp3_walls.toml`): corners that come and go behind the box walls.
//! Without the trust gates, Algorithm 1 as printed spins out: the half-hidden marker is "found"
//! far from where it is and IBVS's bursts hand the slow DMP a spin. The trust gates alone, and
//! the hand-over options alone (beyond the paper), each make the switched system converge.

mod common;

use common::accepted_detection_error;
use dmp_ibvs::closed_loop::Controller;
use dmp_ibvs::report::Variant;
use dmp_ibvs::summary::Summary;

fn walls(variant: Variant) -> (Summary, f64) {
    let mut scene = common::load("exp3_walls");
    variant.apply(&mut scene);
    let mut worst: f64 = 0.0;
    let summary = common::run_observed(scene, Controller::Switched, &mut |r| {
        worst = worst.max(accepted_detection_error(r).unwrap_or(0.0));
    });
    assert!(!summary.nan, "{summary}");
    (summary, worst)
}

#[test]
fn the_walls_scene_as_shipped_converges_with_detected_features() {
    let (summary, worst) = walls(Variant::AsScene);
    assert!(summary.converged, "{}", summary.verdict());
    assert!(worst <= 1.0, "an accepted detection {worst:.2} px off");
}

#[test]
fn the_trust_gates_alone_make_algorithm_1_as_printed_converge() {
    let (summary, worst) = walls(Variant::AsPrinted);
    assert!(summary.rejected_frames > 0, "{summary}");
    assert!(summary.converged, "{}", summary.verdict());
    assert!(worst <= 1.0, "an accepted detection {worst:.2} px off");
}

#[test]
fn without_the_trust_gates_algorithm_1_as_printed_spins_out_and_says_so() {
    let (summary, worst) = walls(Variant::UntrustedAsPrinted);
    // The mechanism: detections far from the marker's corners reach IBVS.
    assert!(worst > 5.0, "worst accepted detection {worst:.2} px off");
    assert!(!summary.converged, "{summary}");
    assert!(
        summary.verdict().contains("limits.converged_pose_error"),
        "{}",
        summary.verdict()
    );
}

#[test]
fn the_hand_over_bound_alone_keeps_the_dmp_from_spinning_out() {
    let (summary, worst) = walls(Variant::Untrusted);
    assert!(
        worst > 5.0,
        "bad detections still reach IBVS ({worst:.2} px)"
    );
    assert!(summary.converged, "{}", summary.verdict());
}
