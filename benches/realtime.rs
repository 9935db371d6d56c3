//! How many times faster than real time Experiment 1 runs headless while saving an `.rrd`, with
//! the telemetry batched (a file-only run) and delivered live (what a watching viewer gets:
//! issue 15's every camera frame or 50 ms). Run on one core: `taskset -c 0 cargo bench --bench
//! realtime` (what `make bench` does). Issue 8's goal with detected features: ≥ 30× real time
//! per core.

use dmp_ibvs::run::Run;
use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs::telemetry::{Delivery, Sinks, Telemetry, coalesced_file_sink};
use dmp_ibvs_control::controller::Controller;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

const RUNS: usize = 7;
/// Issue 8's goal with detected features, × real time per core.
const DETECTED_GOAL: f64 = 30.0;

fn main() -> anyhow::Result<()> {
    for features in [FeatureSource::Detected, FeatureSource::Projected] {
        let mut scene = dmp_ibvs::scene::load(Path::new("scenes/exp1.toml"))?;
        scene.features = features;
        for delivery in [Delivery::Batched, Delivery::Live] {
            bench(&scene, delivery)?;
        }
    }
    Ok(())
}

/// Telemetry writing `file`, delivered as asked.
fn telemetry(file: &Path, delivery: Delivery) -> anyhow::Result<Telemetry> {
    Ok(match delivery {
        Delivery::Batched => Telemetry::open(
            "bench",
            &Sinks {
                save: Some(file.to_path_buf()),
                ..Sinks::default()
            },
        )?,
        Delivery::Live => {
            Telemetry::with_sinks("bench", vec![Box::new(coalesced_file_sink(file)?)])?
        }
    })
}

fn bench(scene: &dmp_ibvs::scene::Scene, delivery: Delivery) -> anyhow::Result<()> {
    let scratch = tempfile::tempdir()?;
    let file = scratch.path().join("bench.rrd");
    let mut factors = Vec::with_capacity(RUNS);
    for _ in 0..RUNS {
        let run = Run::new(scene.clone(), Controller::Switched)?;
        let started = Instant::now();
        let mut telemetry = telemetry(&file, delivery)?;
        let summary = run
            .run(
                scene.duration,
                &AtomicBool::new(false),
                &mut [&mut telemetry],
            )?
            .summary;
        drop(telemetry); // writes the footer
        let wall = started.elapsed().as_secs_f64();
        factors.push(summary.duration / wall);
    }
    let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
    factors.sort_by(f64::total_cmp);
    let median = factors[RUNS / 2];
    let goal = match (scene.features, delivery) {
        (FeatureSource::Detected, Delivery::Batched) => format!(
            " (goal ≥ {DETECTED_GOAL}×: {})",
            if median >= DETECTED_GOAL {
                "met"
            } else {
                "not met"
            }
        ),
        _ => String::new(),
    };
    println!(
        "Experiment 1 ({} s simulated, --save, {:?} features, {delivery:?} telemetry): median {median:.1}× real time{goal} (min {:.1}×, max {:.1}×) over {RUNS} runs; .rrd {:.1} MB",
        scene.duration,
        scene.features,
        factors[0],
        factors[RUNS - 1],
        size as f64 / 1e6
    );
    Ok(())
}
