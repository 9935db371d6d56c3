//! `dmp-ibvs sweep`: Monte-Carlo sweeps over start poses, marker shifts, occlusions, vision
//! noise and gains, every run with every controller and servo law compared, in parallel and
//! deterministic (run k depends only on the seed and k, whatever `--jobs` and `--shard`).

mod contender;
mod figures;
mod findings;
mod journal;
mod outputs;
mod rows;
pub mod spec;

pub use contender::Contender;
pub use findings::{summary_markdown, wilson};
pub use outputs::{finish, merge, read_rows, write_rows};
pub use rows::{Ending, Row};
pub use spec::{Sample, SweepError, SweepSpec};

use crate::closed_loop::{SetupError, StepRecord, demonstration_for};
use crate::run::{Run, Tap};
use crate::scene::Scene;
use crate::telemetry::{Sinks, Telemetry};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::dmp::Weights;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// How a sweep is run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Output folder.
    pub out: PathBuf,
    /// Number of runs, overriding the sweep file's.
    pub runs: Option<usize>,
    /// Worker threads (default: every core).
    pub jobs: Option<usize>,
    /// `(i, n)`: run only the runs `k` with `k mod n = i`.
    pub shard: Option<(usize, usize)>,
    /// Keep the runs the output folder's journal already holds (a killed sweep goes on).
    pub resume: bool,
}

/// A sweep that could not be run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The sweep file or its scene is invalid.
    #[error(transparent)]
    Spec(#[from] SweepError),
    /// The base scene cannot be simulated.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// An output could not be written or read.
    #[error(transparent)]
    Output(#[from] outputs::OutputError),
    /// The thread pool could not be built.
    #[error("cannot start {jobs} worker threads")]
    Threads {
        /// Requested threads.
        jobs: usize,
        /// Why.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
}

/// Camera positions kept per run for the sweep's recording: one every this many control steps.
const PATH_STRIDE: u64 = 12;

/// One run with one contender: its row and the camera's path in world.
fn run_one(
    scene: &Scene,
    sample: &Sample,
    contender: Contender,
    weights: &Weights,
    columns: &[String],
) -> (Row, Vec<[f32; 3]>) {
    let mut row = Row::new(sample, contender, columns);
    let (tolerance, duration) = (scene.limits.converged_pose_error, scene.duration);
    let mut scene = scene.clone();
    contender.apply(&mut scene);
    let run = match Run::with_weights(scene, contender.controller, weights.clone()) {
        Ok(run) => run,
        Err(error) => {
            row.set_up_failed(&error);
            return (row, Vec::new());
        }
    };
    let mut path = Vec::new();
    let mut inside_since: Option<f64> = None;
    let mut watch = |r: &StepRecord| {
        if r.control.e_p.norm() > tolerance {
            inside_since = None;
        } else if inside_since.is_none() {
            inside_since = Some(r.t);
        }
        if r.step.is_multiple_of(PATH_STRIDE) {
            let p = r.arm.world_from_camera.translation.vector;
            path.push([p.x as f32, p.y as f32, p.z as f32]);
        }
    };
    let ended = run.run(duration, &AtomicBool::new(false), &mut [&mut watch]);
    match ended {
        Ok(ended) => row.fill(&ended.summary, inside_since),
        Err(error) => row.failed(&error),
    }
    (row, path)
}

/// The fitted DMP of a run: the scene's demonstration (fitted once per sweep) or, with
/// `demonstration_per_start`, one generated from the run's start.
fn weights_for(spec: &SweepSpec, scene: &Scene, shared: &Weights) -> Result<Weights, SetupError> {
    if !spec.demonstration_per_start {
        return Ok(shared.clone());
    }
    let demonstration = demonstration_for(scene, None, scene.dmp.tau, 50.0)?;
    scene
        .dmp
        .fit(&demonstration)
        .map_err(|source| SetupError::Fit {
            file: "the demonstration generated for the run's start".into(),
            source,
        })
}

/// How far a sweep is, after each finished run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Runs finished by this start (each with every contender).
    pub done: usize,
    /// Runs this start has to run.
    pub total: usize,
    /// (run, contender) pairs finished.
    pub pairs: usize,
    /// Of them, how many converged.
    pub converged: usize,
    /// Wall time since the runs began, seconds.
    pub elapsed: f64,
}

/// Run the sweep file at `path` with `options`, telling `progress` after each run; writes
/// `runs.csv` and `paths.csv` into the output folder, the recordings of the first failures under
/// `failures/`, then the summary, figures and the sweep's recording ([`finish`]). Returns the
/// rows, in run order.
pub fn run(
    path: &Path,
    options: &Options,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<Vec<Row>, RunError> {
    let (mut spec, base) = spec::load(path)?;
    if let Some(runs) = options.runs {
        spec.runs = runs;
    }
    let shared = Run::new(base.clone(), Controller::Switched)?
        .simulation()
        .controller()
        .weights()
        .clone();
    let columns = spec.columns();
    let contenders = spec.contenders(&base);
    let (shard, shards) = options.shard.unwrap_or((0, 1));
    let identity = journal::Identity::new(path, spec.seed, spec.runs, (shard, shards))?;
    let header = rows::runs_header(&columns);
    let (journal, finished) = journal::open(
        &options.out,
        &identity,
        &header,
        contenders.len(),
        options.resume,
    )?;
    let done: std::collections::BTreeSet<usize> = finished
        .iter()
        .filter_map(|run| run.first().map(|(row, _)| row.run))
        .collect();
    let indices: Vec<usize> = (0..spec.runs)
        .filter(|k| k % shards == shard && !done.contains(k))
        .collect();
    let jobs = options.jobs.unwrap_or_else(rayon::current_num_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|source| RunError::Threads { jobs, source })?;
    let (done, converged) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let started = std::time::Instant::now();
    let results: Result<Vec<journal::Finished>, outputs::OutputError> = pool.install(|| {
        indices
            .par_iter()
            .map(|&k| {
                let (scene, sample) = spec.sample(&base, k);
                let out: Vec<_> = match weights_for(&spec, &scene, &shared) {
                    Ok(weights) => contenders
                        .iter()
                        .map(|&c| run_one(&scene, &sample, c, &weights, &columns))
                        .collect(),
                    Err(error) => contenders
                        .iter()
                        .map(|&c| {
                            let mut row = Row::new(&sample, c, &columns);
                            row.set_up_failed(&error);
                            (row, Vec::new())
                        })
                        .collect(),
                };
                let ok = out.iter().filter(|(r, _)| r.converged()).count();
                let ok = converged.fetch_add(ok, Ordering::Relaxed) + ok;
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(&Progress {
                    done: n,
                    total: indices.len(),
                    pairs: n * contenders.len(),
                    converged: ok,
                    elapsed: started.elapsed().as_secs_f64(),
                });
                journal.record(&out)?;
                Ok(out)
            })
            .collect()
    });
    let mut runs: Vec<journal::Finished> = finished;
    runs.extend(results?);
    // Stable: a run's rows stay in the sweep file's contender order.
    runs.sort_by_key(|run| run.first().map_or(0, |(row, _)| row.run));
    let (rows, paths): (Vec<Row>, Vec<Vec<[f32; 3]>>) = runs.into_iter().flatten().unzip();
    write_rows(&options.out, &columns, &rows, &paths)?;
    outputs::write_base_scene(&options.out, &spec.scene, &spec.set)?;
    record_failures(&spec, &base, &shared, &rows, &options.out)?;
    finish(&options.out, &base)?;
    Ok(rows)
}

/// Re-run the first `failure_recordings` failed runs with a recording, to open in the viewer:
/// the switched system's failures first, then the baselines'.
fn record_failures(
    spec: &SweepSpec,
    base: &Scene,
    shared: &Weights,
    rows: &[Row],
    out: &Path,
) -> Result<(), RunError> {
    let folder = out.join("failures");
    // A folder reused from an earlier sweep must not keep that sweep's recordings.
    if folder.is_dir() {
        std::fs::remove_dir_all(&folder).map_err(outputs::io(&folder))?;
    }
    let mut failed: Vec<&Row> = rows.iter().filter(|r| !r.converged()).collect();
    failed.sort_by_key(|r| (r.contender.controller != Controller::Switched, r.run));
    for row in failed.into_iter().take(spec.failure_recordings) {
        std::fs::create_dir_all(&folder).map_err(outputs::io(&folder))?;
        let (mut scene, _) = spec.sample(base, row.run);
        let Ok(weights) = weights_for(spec, &scene, shared) else {
            continue;
        };
        row.contender.apply(&mut scene);
        let duration = scene.duration;
        let Ok(run) = Run::with_weights(scene, row.contender.controller, weights) else {
            continue;
        };
        let file = folder.join(format!("run{}_{}.rrd", row.run, row.contender.slug()));
        let name = format!("sweep run {}, {}", row.run, row.contender);
        let sinks = Sinks {
            save: Some(file.clone()),
            ..Sinks::default()
        };
        let mut telemetry =
            Telemetry::open(&name, &sinks).map_err(outputs::recording_error(&file))?;
        // The run's own outcome is already in the row; only the recording matters here.
        let taps: &mut [&mut dyn Tap] = &mut [&mut telemetry];
        run.run(duration, &AtomicBool::new(false), taps)
            .map_err(outputs::recording_error(&file))?;
    }
    Ok(())
}
