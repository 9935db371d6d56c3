//! How much detector noise reaches the command (issue 7's goal, issue 16's test of it): the RMS
//! of the commanded ξ̇_{c*} over the last IBVS interval with detected features, over the same
//! run with projected features, at most 4 for the defaults. `cargo bench --bench accel_noise`
//! prints the same ratios for every estimator; this test holds the defaults to the goal.
//!
//! Experiment 2 is held to it with the DMP resumed as printed (`dmp.resume = "as_printed"`).
//! Resumed from the current state (the default), its DMP reaches the goal during Algorithm 1's
//! hold, so the last IBVS interval starts converged: the projected run's command there is
//! nearly zero and the ratio is noise over nothing (112× linear, 2026-12-18); what counts then is
//! how little noise reaches the command at all, which the second test bounds.

use crate::common;

use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::dmp::DmpResume;

/// The RMS of ξ̇_{c*} over the last IBVS interval, linear and angular.
fn last_ibvs_rms(name: &str, features: FeatureSource, resume: DmpResume) -> [f64; 2] {
    let mut scene = common::load(name);
    scene.features = features;
    scene.dmp.resume = resume;
    common::run_observed(scene, Controller::Switched, &mut |_| {})
        .last_ibvs_accel_rms
        .expect("IBVS ran")
}

/// The goal: detected over projected RMS of ξ̇_{c*}, linear and angular.
const MAX_RATIO: f64 = 4.0;

#[test]
fn detector_noise_reaches_the_command_at_most_4_times_the_projected_run() {
    for (name, resume) in [
        ("exp1", DmpResume::FromState),
        ("exp2", DmpResume::AsPrinted),
    ] {
        let detected = last_ibvs_rms(name, FeatureSource::Detected, resume);
        let projected = last_ibvs_rms(name, FeatureSource::Projected, resume);
        for (k, part) in ["linear", "angular"].iter().enumerate() {
            let ratio = detected[k] / projected[k];
            eprintln!(
                "{name} {part}: {:.4} / {:.4} = {ratio:.2}×",
                detected[k], projected[k]
            );
            assert!(
                ratio <= MAX_RATIO,
                "{name} {part}: {ratio:.2}× > {MAX_RATIO}×"
            );
        }
    }
}

/// Experiment 2 as shipped: the last IBVS interval starts at the goal, and the detector's noise
/// moves the command there by at most 3× the RMS measured on 2026-12-18 (`-- --nocapture`).
#[test]
fn from_the_goal_experiment_2s_last_ibvs_interval_commands_little() {
    const MEASURED: [f64; 2] = [1.5e-4, 3.7e-4];
    let detected = last_ibvs_rms("exp2", FeatureSource::Detected, DmpResume::FromState);
    eprintln!(
        "exp2 from the goal: RMS ξ̇ {:.2e} m/s², {:.2e} rad/s²",
        detected[0], detected[1]
    );
    for k in 0..2 {
        assert!(
            detected[k] <= 3.0 * MEASURED[k],
            "{detected:?} against {MEASURED:?}"
        );
    }
}
