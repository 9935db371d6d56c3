//! How many times faster than real time Experiment 1 runs headless while saving an `.rrd`.
//! Run on one core: `taskset -c 0 cargo bench --bench realtime` (what `make bench` does).

use dmp_ibvs::closed_loop::Simulation;
use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs::telemetry::{Sinks, Telemetry};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

const RUNS: usize = 7;

fn main() -> anyhow::Result<()> {
    for features in [FeatureSource::Detected, FeatureSource::Projected] {
        let mut scene = dmp_ibvs::scene::load(Path::new("scenes/exp1.toml"))?;
        scene.features = features;
        bench(&scene)?;
    }
    Ok(())
}

fn bench(scene: &dmp_ibvs::scene::Scene) -> anyhow::Result<()> {
    let file = std::env::temp_dir().join(format!("dmp-ibvs-bench-{}.rrd", std::process::id()));
    let mut factors = Vec::with_capacity(RUNS);
    for _ in 0..RUNS {
        let mut sim = Simulation::new(scene.clone())?;
        let started = Instant::now();
        let mut telemetry = Telemetry::open(
            "bench",
            &Sinks {
                save: Some(file.clone()),
                ..Sinks::default()
            },
        )?;
        let summary = dmp_ibvs::run::run(
            &mut sim,
            scene.duration,
            &mut telemetry,
            &AtomicBool::new(false),
        )?;
        drop(telemetry); // writes the footer
        let wall = started.elapsed().as_secs_f64();
        factors.push(summary.duration / wall);
    }
    let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
    std::fs::remove_file(&file)?;
    factors.sort_by(f64::total_cmp);
    println!(
        "Experiment 1 ({} s simulated, --save, {:?} features): median {:.1}× real time (min {:.1}×, max {:.1}×) over {RUNS} runs; .rrd {:.1} MB",
        scene.duration,
        scene.features,
        factors[RUNS / 2],
        factors[0],
        factors[RUNS - 1],
        size as f64 / 1e6
    );
    Ok(())
}
