//! A sweep's throughput: simulated seconds per wall-clock second per core, the switched system
//! on Experiment 1's starts (each joint ±0.35 rad), projected features, no recording, with 1 and
//! with 2 worker threads, on the arm and on the free camera, beside issue 8's goals (≥ 250× per
//! core on the arm, ≥ 2000× on the free camera, 1000 arm runs in under 3 min on 2 cores), and on
//! the second arm (the UR5e's starts, each joint ±0.35 rad; no goal was set for it); and
//! what a run's set-up costs (the URDF's read and parse in it). Run: `cargo bench --bench sweep`.

use dmp_ibvs::closed_loop::Simulation;
use dmp_ibvs::sweep::{self, Options};
use dmp_ibvs_control::controller::Controller;
use std::time::Instant;

const RUNS: usize = 16;
/// Set-ups timed for the mean.
const SETUPS: u32 = 200;

fn main() -> anyhow::Result<()> {
    for (plant, goal_per_core) in [
        ("exp1", Some(250.0)),
        ("exp1_free_camera", Some(2000.0)),
        ("ur5e", None),
    ] {
        bench(plant, goal_per_core)?;
    }
    setup()
}

/// The set-up of one sweep run (the DMP already fitted, as the sweep fits it once), and the
/// URDF's read and parse, which it does every run.
fn setup() -> anyhow::Result<()> {
    let scene = dmp_ibvs::scene::load(std::path::Path::new("scenes/exp1.toml"))?;
    let weights = Simulation::new(scene.clone(), Controller::Switched)?
        .controller()
        .weights()
        .clone();
    let started = Instant::now();
    for _ in 0..SETUPS {
        Simulation::with_weights(scene.clone(), Controller::Switched, weights.clone())?;
    }
    let per_run = started.elapsed() / SETUPS;
    let started = Instant::now();
    for _ in 0..SETUPS {
        let text = std::fs::read_to_string(&scene.robot.urdf)?;
        rapier3d_urdf::urdf_rs::read_from_string(&text)?;
    }
    let urdf = started.elapsed() / SETUPS;
    println!(
        "set-up of one run (Experiment 1): {:.2} ms, of which the URDF's read and parse {:.2} ms",
        per_run.as_secs_f64() * 1e3,
        urdf.as_secs_f64() * 1e3
    );
    Ok(())
}

/// The goal for 1000 arm runs on 2 cores, minutes.
const THOUSAND_RUNS_GOAL_MIN: f64 = 3.0;

fn verdict(met: bool) -> &'static str {
    if met { "met" } else { "not met" }
}

fn bench(plant: &str, goal_per_core: Option<f64>) -> anyhow::Result<()> {
    let scratch = tempfile::tempdir()?;
    let dir = scratch.path();
    let scene = std::fs::canonicalize(format!("scenes/{plant}.toml"))?;
    let base = dmp_ibvs::scene::load(&scene)?;
    let half_widths = vec!["0.35"; base.robot.initial_q.len()].join(", ");
    let file = dir.join("sweep.toml");
    std::fs::write(
        &file,
        format!(
            "scene = \"{}\"\ncontrollers = [\"switched\"]\nruns = {RUNS}\nfeatures = \"projected\"\nfailure_recordings = 0\n\n[vary]\ninitial_q = [{half_widths}]\n",
            scene.display()
        ),
    )?;
    let duration = base.duration;
    for jobs in [1, 2] {
        let options = Options {
            out: dir.join(format!("jobs{jobs}")),
            runs: None,
            jobs: Some(jobs),
            shard: None,
            resume: false,
        };
        let started = Instant::now();
        let rows = sweep::run(&file, &options, &|_| {})?;
        let wall = started.elapsed().as_secs_f64();
        let simulated = rows.len() as f64 * duration;
        let per_core = simulated / wall / jobs as f64;
        let thousand_runs_min = 1000.0 * wall / rows.len() as f64 / 60.0;
        let thousand_runs_goal = if plant == "exp1" && jobs == 2 {
            format!(
                " (goal < {THOUSAND_RUNS_GOAL_MIN} min: {})",
                verdict(thousand_runs_min < THOUSAND_RUNS_GOAL_MIN)
            )
        } else {
            String::new()
        };
        let goal = goal_per_core.map_or_else(String::new, |goal| {
            format!(" (goal ≥ {goal}×: {})", verdict(per_core >= goal))
        });
        println!(
            "{plant}: {RUNS} runs of {duration} s on {jobs} thread(s): {wall:.1} s wall, {:.0}× real time in all, {per_core:.0}× per core{goal}; 1000 runs would take {thousand_runs_min:.1} min{thousand_runs_goal}",
            simulated / wall,
        );
    }
    Ok(())
}
