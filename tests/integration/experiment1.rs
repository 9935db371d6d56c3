//! Experiment 1 headless: the real physics, the real supervisor, the real Rerun SDK.

use crate::common;

use dmp_ibvs::closed_loop::StepRecord;
use dmp_ibvs::scene::{self, FeatureSource};
use dmp_ibvs::summary::Summary;
use dmp_ibvs::telemetry::{Sinks, Telemetry};
use dmp_ibvs_control::controller::Controller;
use std::path::Path;

fn run_exp1(sinks: &Sinks) -> Summary {
    run_exp1_with(sinks, FeatureSource::Detected)
}

fn run_exp1_with(sinks: &Sinks, features: FeatureSource) -> Summary {
    let mut scene = scene::load(Path::new("scenes/exp1.toml")).expect("exp1 scene");
    scene.features = features;
    let mut telemetry = Telemetry::open("exp1 test", sinks).expect("telemetry");
    let mut worst: f64 = 0.0;
    let mut watch =
        |r: &StepRecord| worst = worst.max(common::accepted_detection_error(r).unwrap_or(0.0));
    let summary = common::run_tapped(
        scene,
        Controller::Switched,
        &mut [&mut telemetry, &mut watch],
    );
    // No bad frame reaches the supervisor or IBVS (issue 7).
    assert!(worst <= 1.0, "an accepted detection lies {worst:.2} px off");
    summary
}

#[test]
fn experiment_1_switches_once_and_converges_with_detected_features() {
    check_experiment_1(&run_exp1(&Sinks::default()));
}

#[test]
fn experiment_1_switches_once_and_converges_with_projected_features() {
    check_experiment_1(&run_exp1_with(&Sinks::default(), FeatureSource::Projected));
}

fn check_experiment_1(summary: &Summary) {
    common::assert_blind_start_and_one_switch(summary);
    // Measured 9.2e-4 m detected (2.8e-5 projected); the bound is about 2× the detected value:
    // the run is deterministic, the factor absorbs other machines' rounding, not a regression.
    assert!(
        summary.final_norms.e_p <= 2e-3,
        "final ‖e_p‖ = {} (paper's hardware: 0.0658)",
        summary.final_norms.e_p
    );
    let [dmp, ibvs] = &summary.intervals[..] else {
        panic!("expected two intervals: {:#?}", summary.intervals);
    };
    assert!(
        dmp.v_end < dmp.v_start,
        "V_d at the switch {} < at the start {}",
        dmp.v_end,
        dmp.v_start
    );
    common::assert_v_v_falls_100_fold(ibvs, "from the switch to the end");
    assert!(summary.final_norms.rho.is_some() && summary.final_norms.e_i.is_some());
}

#[test]
fn the_same_scene_gives_the_same_summary_to_the_last_digit() {
    let a = run_exp1(&Sinks::default());
    let b = run_exp1(&Sinks::default());
    assert_eq!(a, b);
}

#[test]
fn a_saved_recording_reads_back_with_the_documented_entities() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("exp1.rrd");
    let summary = run_exp1(&Sinks {
        save: Some(file.clone()),
        ..Sinks::default()
    });
    assert_eq!(summary.switches.len(), 1);
    let (paths, components) = common::entity_paths(&file);
    // The rendered frames are in the recording, under the camera's Pinhole.
    assert!(
        components
            .iter()
            .any(|c| c.starts_with("world/camera/image:EncodedImage:blob")),
        "no camera frame in {:#?}",
        components
            .iter()
            .filter(|c| c.starts_with("world/camera/image"))
            .collect::<Vec<_>>()
    );
    for expected in [
        "world/robot/base",
        "world/robot/right_upper_shoulder",
        "world/robot/right_hand",
        "world/camera",
        "world/camera/image",
        "world/camera/image/features/current",
        "world/camera/image/features/desired",
        "world/camera/image/features/detected",
        "world/camera/image/features/projected",
        "world/camera/image/features/rejected",
        "world/camera/image/features/candidates",
        "world/marker",
        "world/goal_camera",
        "world/marker/corners",
        "signals/q",
        "signals/qdot",
        "signals/e_p",
        "signals/e_i",
        "signals/xi",
        "signals/accel",
        "signals/V_d",
        "signals/V_v",
        "signals/mode",
        "signals/usable",
        "signals/supervisor",
        "events/switch",
        "events/mode",
    ] {
        assert!(
            paths.contains(expected),
            "{expected} missing from {paths:#?}"
        );
    }
    // The marker's corners keep their numbers, hidden: drawn, the four labels piled up on each
    // other over the marker in the 3D view at any distance but close.
    let show = common::first_value::<rerun::components::ShowLabels>(
        &file,
        "world/marker/corners",
        rerun::Points3D::descriptor_show_labels().component,
    );
    assert_eq!(show.map(|s| s.0.0), Some(false));
}
