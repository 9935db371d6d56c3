//! Behind the walls (`scenes/exp3_walls.toml`): corners that come and go behind the box walls.
//! Without the trust gates, Algorithm 1 as printed spins out from some starts (it is chaotic
//! there: starts 1 mrad apart end differently): the half-hidden marker is "found" far from where
//! it is and IBVS's bursts hand the slow DMP a spin. The trust gates alone, and the hand-over
//! options alone (beyond the paper), each make the switched system converge.

use crate::common;

use common::accepted_detection_error;
use dmp_ibvs::report::Variant;
use dmp_ibvs::summary::{Outcome, Summary};
use dmp_ibvs_control::controller::Controller;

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
    assert!(summary.converged, "{}", summary.outcome);
    assert!(worst <= 1.0, "an accepted detection {worst:.2} px off");
}

#[test]
fn the_trust_gates_alone_make_algorithm_1_as_printed_converge() {
    let (summary, worst) = walls(Variant::AsPrinted);
    assert!(summary.rejected_frames > 0, "{summary}");
    assert!(summary.converged, "{}", summary.outcome);
    assert!(worst <= 1.0, "an accepted detection {worst:.2} px off");
}

/// The walls scene with `variant`, from the starts of a sweep around the scene's (each joint
/// ±1 mrad, seed 5): for each, how it ended and the worst accepted detection error.
fn walls_from_nearby_starts(variant: Variant) -> Vec<(Outcome, f64)> {
    let dir = tempfile::tempdir().expect("scratch dir");
    let scene = std::fs::canonicalize("scenes/exp3_walls.toml").expect("walls scene");
    let file = dir.path().join("sweep.toml");
    std::fs::write(
        &file,
        format!(
            "scene = \"{}\"\ncontrollers = [\"switched\"]\nseed = 5\nruns = {STARTS}\n\n[vary]\ninitial_q = [0.001, 0.001, 0.001, 0.001, 0.001, 0.001, 0.001]\n",
            scene.display()
        ),
    )
    .expect("sweep file");
    let (spec, mut base) = dmp_ibvs::sweep::spec::load(&file).expect("sweep");
    variant.apply(&mut base);
    (0..STARTS)
        .map(|k| {
            let (scene, _) = spec.sample(&base, k);
            let mut worst: f64 = 0.0;
            let summary = common::run_observed(scene, Controller::Switched, &mut |r| {
                worst = worst.max(accepted_detection_error(r).unwrap_or(0.0));
            });
            (summary.outcome, worst)
        })
        .collect()
}

/// Starts in [`walls_from_nearby_starts`].
const STARTS: usize = 8;

/// Without the trust gates, Algorithm 1 as printed is chaotic behind the walls: from starts
/// 1 mrad apart some runs converge and some spin out (measured with `dmp-ibvs sweep`, seed 5:
/// 5 of 12 converge). The mechanism in every run: detections far from the marker's corners
/// reach IBVS.
#[test]
fn without_the_trust_gates_algorithm_1_as_printed_spins_out_from_some_starts_and_says_so() {
    let runs = walls_from_nearby_starts(Variant::UntrustedAsPrinted);
    for (k, (_, worst)) in runs.iter().enumerate() {
        assert!(
            *worst > 5.0,
            "start {k}: worst accepted detection {worst:.2} px off"
        );
    }
    let failed: Vec<_> = runs
        .iter()
        .filter(|(outcome, _)| !matches!(outcome, Outcome::Converged { .. }))
        .collect();
    assert!(!failed.is_empty(), "all {STARTS} starts converged");
    for (outcome, _) in failed {
        assert!(matches!(outcome, Outcome::Far { .. }), "{outcome}");
    }
}

/// The same starts with the trust gates on all converge, and nothing far off reaches IBVS.
#[test]
fn the_trust_gates_make_algorithm_1_as_printed_converge_from_every_nearby_start() {
    for (k, (outcome, worst)) in walls_from_nearby_starts(Variant::AsPrinted)
        .into_iter()
        .enumerate()
    {
        assert!(
            matches!(outcome, Outcome::Converged { .. }),
            "start {k}: {outcome}"
        );
        assert!(
            worst <= 1.0,
            "start {k}: an accepted detection {worst:.2} px off"
        );
    }
}

#[test]
fn the_hand_over_bound_alone_keeps_the_dmp_from_spinning_out() {
    let (summary, worst) = walls(Variant::Untrusted);
    assert!(
        worst > 5.0,
        "bad detections still reach IBVS ({worst:.2} px)"
    );
    assert!(summary.converged, "{}", summary.outcome);
}
