//! How much detector noise reaches the command (issue 7's goal, issue 16's test of it): the RMS
//! of the commanded ξ̇_{c*} over the last IBVS interval with detected features, over the same
//! run with projected features, at most 4 for the defaults. `cargo bench --bench accel_noise`
//! prints the same ratios for every estimator; this test holds the defaults to the goal.

use crate::common;

use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs_control::controller::Controller;

/// The goal: detected over projected RMS of ξ̇_{c*}, linear and angular.
const MAX_RATIO: f64 = 4.0;

#[test]
fn detector_noise_reaches_the_command_at_most_4_times_the_projected_run() {
    for name in ["exp1", "exp2"] {
        let rms = |features| {
            let mut scene = common::load(name);
            scene.features = features;
            common::run_observed(scene, Controller::Switched, &mut |_| {})
                .last_ibvs_accel_rms
                .expect("IBVS ran")
        };
        let (detected, projected) = (rms(FeatureSource::Detected), rms(FeatureSource::Projected));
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
