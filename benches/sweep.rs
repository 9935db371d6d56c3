//! A sweep's throughput: simulated seconds per wall-clock second per core, the switched system
//! on Experiment 1's starts (each joint ±0.35 rad), projected features, no recording, with 1 and
//! with 2 worker threads, on the arm and on the free camera. Run: `cargo bench --bench sweep`.

use dmp_ibvs::sweep::{self, Options};
use std::time::Instant;

const RUNS: usize = 16;

fn main() -> anyhow::Result<()> {
    for plant in ["exp1", "exp1_free_camera"] {
        bench(plant)?;
    }
    Ok(())
}

fn bench(plant: &str) -> anyhow::Result<()> {
    let dir = std::env::temp_dir().join(format!("dmp-ibvs-bench-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let scene = std::fs::canonicalize(format!("scenes/{plant}.toml"))?;
    let file = dir.join("sweep.toml");
    std::fs::write(
        &file,
        format!(
            "scene = \"{}\"\ncontrollers = [\"switched\"]\nruns = {RUNS}\nfeatures = \"projected\"\nfailure_recordings = 0\n\n[vary]\ninitial_q = [0.35, 0.35, 0.35, 0.35, 0.35, 0.35, 0.35]\n",
            scene.display()
        ),
    )?;
    let duration = dmp_ibvs::scene::load(&scene)?.duration;
    for jobs in [1, 2] {
        let options = Options {
            out: dir.join(format!("jobs{jobs}")),
            runs: None,
            jobs: Some(jobs),
            shard: None,
            progress_bar: false,
        };
        let started = Instant::now();
        let rows = sweep::run(&file, &options)?;
        let wall = started.elapsed().as_secs_f64();
        let simulated = rows.len() as f64 * duration;
        println!(
            "{plant}: {RUNS} runs of {duration} s on {jobs} thread(s): {wall:.1} s wall, {:.0}× real time in all, {:.0}× per core; 1000 runs would take {:.1} min",
            simulated / wall,
            simulated / wall / jobs as f64,
            1000.0 * wall / rows.len() as f64 / 60.0
        );
    }
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
