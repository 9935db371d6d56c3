//! How much detector noise reaches the command: the RMS of the commanded acceleration ξ̇_{c*}
//! over the last IBVS interval of Experiments 1 and 2 with detected features, against the same
//! runs with projected features, for each ė̂_i estimator (`ibvs.feature_rate`) and with the
//! measured or the filtered e_i in the law (`ibvs.filtered_error`). The goal (issue 7) is a ratio
//! of at most 4 for the defaults. A second table runs the Kalman filter with the detector's
//! measured corner noise as `R` and bias walks (`ibvs.kalman_rate_noise`) from slow to fast,
//! beside the defaults: the command noise and the final accuracy each gives. Experiment 2 runs
//! with `dmp.resume = "as_printed"`: resumed from the current state its last IBVS interval starts
//! at the goal and the ratio is noise over nothing (`tests/integration/command_noise.rs`). Run:
//! `cargo bench --bench accel_noise`.

use dmp_ibvs::run::Run;
use dmp_ibvs::scene::{FeatureSource, Scene};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::dmp::DmpResume;
use dmp_ibvs_control::ibvs::FeatureRate;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// A scene as the noise goal reads it: Experiment 2 with the DMP resumed as printed.
fn scene_for(name: &str) -> anyhow::Result<Scene> {
    let mut scene = dmp_ibvs::scene::load(Path::new(&format!("scenes/{name}.toml")))?;
    if name == "exp2" {
        scene.dmp.resume = DmpResume::AsPrinted;
    }
    Ok(scene)
}

fn rms(
    scene: &Scene,
    features: FeatureSource,
    (rate, filtered_error): (FeatureRate, bool),
) -> anyhow::Result<[f64; 2]> {
    let mut scene = scene.clone();
    scene.ibvs.feature_rate = rate;
    scene.ibvs.filtered_error = filtered_error;
    rms_of(scene, features)
}

/// The detector's corner noise over Experiment 1, px (`tests/integration/estimator.rs`).
const MEASURED_PX: f64 = 0.132;

fn rms_of(scene: Scene, features: FeatureSource) -> anyhow::Result<[f64; 2]> {
    Ok(run(scene, features)?.0)
}

/// The last IBVS interval's RMS ξ̇ (linear, angular) and the final ‖e_p‖.
fn run(mut scene: Scene, features: FeatureSource) -> anyhow::Result<([f64; 2], f64)> {
    scene.features = features;
    let duration = scene.duration;
    let run = Run::new(scene, Controller::Switched)?;
    let summary = run.run(duration, &AtomicBool::new(false), &mut [])?.summary;
    let rms = summary
        .last_ibvs_accel_rms
        .ok_or_else(|| anyhow::anyhow!("{}: IBVS never ran", summary.scene))?;
    Ok((rms, summary.final_norms.e_p))
}

fn main() -> anyhow::Result<()> {
    println!(
        "| scene | ė̂_i | e_i in the law | RMS ξ̇ linear detected / projected | ratio | RMS ξ̇ angular detected / projected | ratio |"
    );
    println!("|---|---|---|---|---|---|---|");
    for name in ["exp1", "exp2"] {
        let scene = scene_for(name)?;
        for estimator in [
            (FeatureRate::Kalman, true),
            (FeatureRate::Kalman, false),
            (FeatureRate::FiniteDifference, false),
            (FeatureRate::Model, false),
        ] {
            let detected = rms(&scene, FeatureSource::Detected, estimator)?;
            let projected = rms(&scene, FeatureSource::Projected, estimator)?;
            let (rate, filtered) = estimator;
            let law = if filtered {
                "filtered ê_i"
            } else {
                "measured"
            };
            println!(
                "| {name} | {rate:?} | {law} | {} |",
                dmp_ibvs::report::noise_cells(detected, projected)
            );
        }
    }
    println!();
    println!(
        "| scene | ibvs.kalman_measurement_px | ibvs.kalman_rate_noise | RMS ξ̇ linear detected / projected | ratio | RMS ξ̇ angular detected / projected | ratio | final ‖e_p‖ detected |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for name in ["exp1", "exp2"] {
        let scene = scene_for(name)?;
        let defaults = (
            scene.ibvs.kalman_measurement_px,
            scene.ibvs.kalman_rate_noise,
        );
        let measured = [1e-6, 3e-6, 1.3e-5, 1e-4, 1e-3, 3e-3].map(|walk| (MEASURED_PX, walk));
        for (sigma_px, walk) in std::iter::once(defaults).chain(measured) {
            let mut tuned = scene.clone();
            tuned.ibvs.kalman_measurement_px = sigma_px;
            tuned.ibvs.kalman_rate_noise = walk;
            let (detected, e_p) = run(tuned.clone(), FeatureSource::Detected)?;
            let (projected, _) = run(tuned, FeatureSource::Projected)?;
            println!(
                "| {name} | {sigma_px} | {walk} | {} | {e_p:.2e} |",
                dmp_ibvs::report::noise_cells(detected, projected)
            );
        }
    }
    Ok(())
}
