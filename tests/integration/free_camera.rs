//! The free-flying camera plant (`robot.kind = "free_camera"`): Experiment 1 without the arm,
//! the same supervisor, DMP, IBVS, features and telemetry.

use crate::common;

use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::supervisor::Mode;

#[test]
fn experiment_1_on_the_free_camera_switches_once_and_converges() {
    let scene = common::load("exp1_free_camera");
    let summary = common::run_trusting(scene, Controller::Switched);
    assert_eq!(summary.corners_visible_at_start, 0);
    assert_eq!(summary.switches.len(), 1, "{summary}");
    assert_eq!(summary.switches[0].to, Mode::Ibvs);
    assert!(summary.converged, "{}", summary.outcome);
}

#[test]
fn the_free_camera_starts_where_the_arms_camera_does_and_the_arm_is_out_of_the_scene() {
    use dmp_ibvs::closed_loop::Simulation;
    let arm = Simulation::new(common::load("exp1"), Controller::Switched).expect("arm");
    let mut free =
        Simulation::new(common::load("exp1_free_camera"), Controller::Switched).expect("free");
    assert!(arm.world().arm_present && !free.world().arm_present);
    let record = free.step().expect("step");
    let mut arm = arm;
    let arm_record = arm.step().expect("step");
    // The same start pose, translation and rotation, and so the same pose error.
    let difference = arm_record.arm.world_from_camera.inverse() * record.arm.world_from_camera;
    assert!(difference.translation.vector.norm() < 1e-9, "{difference}");
    assert!(difference.rotation.angle() < 1e-9, "{difference}");
    assert!((arm_record.control.e_p - record.control.e_p).norm() < 1e-9);
    // No joints carry the free camera: none is reported, commanded or checked.
    assert_eq!(arm.joints().len(), 7);
    assert!(free.joints().is_empty());
    assert!(record.arm.q.is_empty() && record.arm.qdot.is_empty());
    assert!(record.qdot_command.is_empty() && record.arm.jacobian.is_empty());
    assert_eq!(arm_record.arm.q.len(), 7);
    // Without the arm, nothing of it is drawn.
    let eye = nalgebra::Point3::from(record.arm.world_from_camera.translation.vector);
    let (_, with_arm) = arm.world().surfaces(&eye);
    let (_, without_arm) = free.world().surfaces(&eye);
    assert!(without_arm.len() < with_arm.len());
}

/// `seconds` of the scene `name` recorded into `file`.
fn record(name: &str, seconds: f64, file: &std::path::Path) {
    let mut scene = common::load(name);
    scene.duration = seconds;
    common::record(scene, file);
}

/// The layout has the joints' tabs for the arm, and not for the free camera, which has no
/// joint series to show in them; the views the two share are the same.
#[test]
fn the_free_cameras_layout_has_no_joint_tabs_and_the_arms_has() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (arm, free) = (dir.path().join("arm.rrd"), dir.path().join("free.rrd"));
    record("exp1", 0.05, &arm);
    record("exp1_free_camera", 0.05, &free);
    let (arm, free) = (common::view_names(&arm), common::view_names(&free));
    let joints = ["joint rates", "joints q"].map(str::to_owned);
    assert!(joints.iter().all(|j| arm.contains(j)), "{arm:#?}");
    let only_arm: Vec<&String> = arm.difference(&free).collect();
    assert_eq!(only_arm, joints.iter().collect::<Vec<_>>(), "{free:#?}");
    assert!(free.is_subset(&arm));
}

#[test]
fn the_free_cameras_recording_has_no_joint_series_and_a_row_a_step_of_the_others() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("free.rrd");
    record("exp1_free_camera", 1.0, &file);
    let rows = common::step_rows_per_entity(&file);
    for joint_series in ["signals/q", "signals/qdot", "signals/qdot_command"] {
        assert!(
            !rows.contains_key(joint_series),
            "{joint_series} in {rows:#?}"
        );
    }
    let (paths, _) = common::entity_paths(&file);
    assert!(!paths.contains("signals/q"), "{paths:#?}");
    // One row a control step of the others, as on the arm: 1 s at 120 Hz.
    for signal in [
        "signals/e_p",
        "signals/xi",
        "signals/accel",
        "signals/mode",
        "signals/phase",
    ] {
        assert_eq!(rows.get(signal), Some(&120), "{signal} in {rows:#?}");
    }
}
