//! `dmp-ibvs`: run a scene, fit DMP weights, or generate a demonstration.

use anyhow::{Context as _, Result, bail};
use clap::{Parser, Subcommand};
use dmp_ibvs::run::{Run, Tap};
use dmp_ibvs::scene;
use dmp_ibvs::summary::Outcome;
use dmp_ibvs::telemetry::{Sinks, Telemetry, WebServe};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::demonstration::Demonstration;
use nalgebra::Vector3;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[cfg(feature = "gui")]
mod window;

#[derive(Parser)]
#[command(
    version,
    about = "Switched DMP / IBVS visual servoing of a simulated Baxter arm, streamed to Rerun"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `--serve-web` and where it listens.
#[derive(clap::Args)]
struct WebArgs {
    /// Serve Rerun's web viewer and the live stream from this process; prints the URL to open.
    /// After the run the recording stays served until Ctrl-C.
    #[arg(long)]
    serve_web: bool,
    /// The web viewer's HTTP port.
    #[arg(long, default_value_t = WebServe::default().web_port, requires = "serve_web")]
    web_port: u16,
    /// The stream's gRPC port (the page connects to it).
    #[arg(long, default_value_t = WebServe::default().grpc_port, requires = "serve_web")]
    grpc_port: u16,
    /// The address both servers bind; 0.0.0.0 serves every interface.
    #[arg(long, default_value_t = WebServe::default().bind, requires = "serve_web")]
    web_bind: std::net::IpAddr,
}

impl WebArgs {
    fn serve(&self) -> Option<WebServe> {
        self.serve_web.then_some(WebServe {
            bind: self.web_bind,
            web_port: self.web_port,
            grpc_port: self.grpc_port,
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene's closed loop.
    Run {
        /// Scene file (scenes/*.toml).
        scene: PathBuf,
        /// Write the recording to this .rrd file.
        #[arg(long)]
        save: Option<PathBuf>,
        /// Start the `rerun` viewer and stream to it (needs a display).
        #[arg(long)]
        spawn: bool,
        /// Stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.
        #[arg(long)]
        connect: Option<String>,
        #[command(flatten)]
        web: WebArgs,
        /// Simulated duration in seconds (default: the scene's `duration`).
        #[arg(long)]
        duration: Option<f64>,
        /// Also write the summary as JSON.
        #[arg(long)]
        summary_json: Option<PathBuf>,
        /// The switched system, or a baseline: the DMP alone or IBVS alone.
        #[arg(long, default_value_t = Controller::Switched, value_parser = controller_arg)]
        controller: Controller,
        /// Check the paper's theorems on the run, or not (default: the scene's
        /// `theory.enabled`, itself on by default).
        #[arg(long, value_enum)]
        theory: Option<OnOff>,
        /// Set a scene key on top of the file, e.g. `--set servo.law=pbvs` or
        /// `--set ibvs.k_v=12` (repeatable; a bare word is a string).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<scene::KeyOverride>,
        /// Run to T seconds, on to the end, then again from T with the `--set` gains changed
        /// there: the recording holds both futures (branch 1 under `branches/1/`), and a
        /// summary of each is printed. With it, every `--set` is the branch's change.
        #[arg(long, value_name = "T")]
        branch_at: Option<f64>,
    },
    /// Fit DMP weights (eq:Optimization) to a demonstration CSV and write them as JSON.
    Train {
        /// Demonstration CSV (columns: see the README).
        demonstration: PathBuf,
        /// Output weights file.
        #[arg(short, long)]
        output: PathBuf,
        /// Take the DMP gains and basis counts from this scene (default: the paper's values).
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// Run the paper's three experiments and the baselines; write a table beside the paper's
    /// numbers (Markdown, CSV), the figure panels (SVG) and one .rrd per run.
    Report {
        /// Output folder.
        #[arg(short, long, default_value = "out/report")]
        output: PathBuf,
        /// Folder with exp1.toml, exp2.toml, exp3.toml.
        #[arg(long, default_value = "scenes")]
        scenes: PathBuf,
        /// Skip the .rrd recordings (table and figures only).
        #[arg(long)]
        without_recordings: bool,
    },
    /// Monte-Carlo sweep: many runs of a scene with varied starts, marker shifts, occlusions,
    /// noise and gains, each with every controller and servo law named in the sweep file.
    Sweep {
        /// Sweep file (sweeps/*.toml).
        sweep: PathBuf,
        /// Output folder.
        #[arg(short, long, default_value = "out/sweep")]
        output: PathBuf,
        /// Number of runs (default: the sweep file's).
        #[arg(long)]
        runs: Option<usize>,
        /// Worker threads (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only the I-th of N slices (0 ≤ I < N), e.g. $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
        /// Go on with the sweep the output folder holds: runs its journal finished are not run
        /// again (refused when the folder holds another sweep).
        #[arg(long)]
        resume: bool,
    },
    /// Merge the output folders of a sweep's shards into the outputs of the whole sweep.
    SweepMerge {
        /// The shards' output folders.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output folder.
        #[arg(short, long, default_value = "out/sweep")]
        output: PathBuf,
    },
    /// The interactive workbench: the Rerun viewer and a control panel in one window (needs a
    /// display, and a build with the `gui` feature: `make gui`).
    Gui {
        /// Scene file to open (the panel picks among the scenes beside it).
        #[arg(default_value = "scenes/exp1.toml")]
        scene: PathBuf,
        /// Also write the recording to this .rrd file.
        #[arg(long)]
        save: Option<PathBuf>,
        /// Run to `--after` seconds as fast as it goes, write a screenshot of the window, exit.
        #[arg(long, requires = "after")]
        screenshot_to: Option<PathBuf>,
        /// Simulated time of the screenshot, seconds.
        #[arg(long, requires = "screenshot_to")]
        after: Option<f64>,
        #[command(flatten)]
        web: WebArgs,
    },
    /// Generate the minimum-jerk demonstration from a scene's start pose to its goal.
    Demo {
        /// Scene file whose initial configuration and goal define the demonstration.
        scene: PathBuf,
        /// Output CSV.
        #[arg(short, long)]
        output: PathBuf,
        /// Via point in the goal frame c*, metres, as x,y,z (default: the midpoint raised 8 cm).
        #[arg(long, value_delimiter = ',', num_args = 3)]
        via: Option<Vec<f64>>,
        /// Duration, seconds (default: the scene's dmp.tau).
        #[arg(long)]
        duration: Option<f64>,
        /// Sampling rate, Hz.
        #[arg(long, default_value_t = 50.0)]
        rate: f64,
    },
}

/// A feature turned on or off from the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum OnOff {
    /// On.
    On,
    /// Off.
    Off,
}

/// The command's error, with what caused it, is printed once here and the process exits 1: a
/// verdict ("did not converge") or bad input is not a bug, and anyhow's report of `main`'s
/// error would also symbolise a backtrace wherever `RUST_BACKTRACE` is set (a panic still
/// prints one).
fn main() -> std::process::ExitCode {
    match command(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            for cause in error.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}

fn command(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run {
            scene,
            save,
            spawn,
            connect,
            web,
            duration,
            summary_json,
            controller,
            theory,
            set,
            branch_at,
        } => run(RunJob {
            path: scene,
            set,
            sinks: Sinks {
                save,
                spawn,
                connect,
                serve_web: web.serve(),
            },
            duration,
            summary_json,
            controller,
            theory: theory.map(|t| t == OnOff::On),
            branch_at,
        }),
        Command::Train {
            demonstration,
            output,
            scene,
        } => train(demonstration, output, scene),
        Command::Report {
            output,
            scenes,
            without_recordings,
        } => {
            let rows = dmp_ibvs::report::make(&scenes, &output, !without_recordings)?;
            print!("{}", dmp_ibvs::report::table_markdown(&rows));
            println!("wrote {}", output.display());
            Ok(())
        }
        Command::Demo {
            scene,
            output,
            via,
            duration,
            rate,
        } => demo(scene, output, via, duration, rate),
        Command::Sweep {
            sweep,
            output,
            runs,
            jobs,
            shard,
            resume,
        } => {
            let options = dmp_ibvs::sweep::Options {
                out: output.clone(),
                runs,
                jobs,
                shard,
                resume,
            };
            let rows = sweep_with_progress(&sweep, &options)?;
            print!("{}", dmp_ibvs::sweep::summary_markdown(&rows));
            println!("wrote {}", output.display());
            Ok(())
        }
        Command::Gui {
            scene,
            save,
            screenshot_to,
            after,
            web,
        } => gui(scene, save, screenshot_to.zip(after), web.serve()),
        Command::SweepMerge { shards, output } => {
            let rows = dmp_ibvs::sweep::merge(&shards, &output)?;
            print!("{}", dmp_ibvs::sweep::summary_markdown(&rows));
            println!("wrote {}", output.display());
            Ok(())
        }
    }
}

/// Run a sweep, showing its progress: a bar on a terminal, else a line every ten runs.
fn sweep_with_progress(
    sweep: &std::path::Path,
    options: &dmp_ibvs::sweep::Options,
) -> Result<Vec<dmp_ibvs::sweep::Row>> {
    use indicatif::{ProgressBar, ProgressStyle};
    use std::io::IsTerminal as _;
    let bar = std::io::stdout().is_terminal().then(|| {
        let style =
            ProgressStyle::with_template("{bar:30} {pos}/{len} runs, {msg}, {per_sec}, ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar());
        ProgressBar::new(0).with_style(style)
    });
    let show = |p: &dmp_ibvs::sweep::Progress| match &bar {
        Some(bar) => {
            bar.set_length(p.total as u64);
            bar.set_position(p.done as u64);
            bar.set_message(format!(
                "{}/{} (run, contender) pairs converged",
                p.converged, p.pairs
            ));
        }
        None if p.done.is_multiple_of(10) || p.done == p.total => println!(
            "{}/{} runs, {}/{} (run, contender) pairs converged, {:.2} runs/s",
            p.done,
            p.total,
            p.converged,
            p.pairs,
            p.done as f64 / p.elapsed.max(1e-9)
        ),
        None => {}
    };
    let rows = dmp_ibvs::sweep::run(sweep, options, &show)?;
    if let Some(bar) = bar {
        bar.finish();
    }
    Ok(rows)
}

/// A controller by its name (`switched`, `dmp`, `ibvs`).
fn controller_arg(text: &str) -> Result<Controller, String> {
    use strum::VariantNames as _;
    text.parse().map_err(|_| {
        format!(
            "`{text}` is not a controller; one of {}",
            Controller::VARIANTS.join(", ")
        )
    })
}

/// `I/N` with 0 ≤ I < N.
fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let (i, n) = text
        .split_once('/')
        .ok_or_else(|| format!("`{text}`: expected I/N, e.g. 0/4"))?;
    let parse = |s: &str| {
        s.trim()
            .parse::<usize>()
            .map_err(|_| format!("`{text}`: `{s}` is not a whole number"))
    };
    let (i, n) = (parse(i)?, parse(n)?);
    if n == 0 || i >= n {
        return Err(format!("`{text}`: needs 0 ≤ I < N"));
    }
    Ok((i, n))
}

/// What `dmp-ibvs run` was asked.
struct RunJob {
    path: PathBuf,
    set: Vec<scene::KeyOverride>,
    sinks: Sinks,
    duration: Option<f64>,
    summary_json: Option<PathBuf>,
    controller: Controller,
    theory: Option<bool>,
    branch_at: Option<f64>,
}

fn run(job: RunJob) -> Result<()> {
    let RunJob {
        path,
        set,
        sinks,
        duration,
        summary_json,
        controller,
        theory,
        branch_at,
    } = job;
    let stop = Arc::new(AtomicBool::new(false));
    let handler_flag = stop.clone();
    ctrlc::set_handler(move || handler_flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let (scene_keys, changes) = match branch_at {
        Some(_) => (Vec::new(), dmp_ibvs::run::branch::changes(&set)?),
        None => (set, Vec::new()),
    };
    let mut scene = scene::load_with(&path, &scene_keys)?;
    if let Some(enabled) = theory {
        scene.theory.enabled = enabled;
    }
    if let Some(d) = duration
        && !(d.is_finite() && d > 0.0)
    {
        bail!("--duration must be a positive number of seconds, got {d}");
    }
    let duration = duration.unwrap_or(scene.duration);
    if let Some(at) = branch_at {
        return branched(
            &path,
            scene,
            controller,
            (at, changes),
            duration,
            &sinks,
            summary_json,
            &stop,
        );
    }
    let name = scene.name.clone();
    let run =
        Run::new(scene, controller).with_context(|| format!("setting up {}", path.display()))?;
    for message in run.messages() {
        if message.holds {
            println!("{}", message.text);
        } else {
            eprintln!("warning: {}", message.text);
        }
    }
    let mut telemetry = Telemetry::open(&name, &sinks)?;
    if let Some(url) = telemetry.web_url() {
        println!("serving the web viewer: open {url}");
    }
    println!("running {} for {duration} s", path.display());
    let started = std::time::Instant::now();
    // Without a sink the telemetry records nothing, and the run hands its steps to no tap.
    let mut telemetry_tap: [&mut dyn Tap; 1] = [&mut telemetry];
    let taps: &mut [&mut dyn Tap] = if sinks.any() {
        &mut telemetry_tap
    } else {
        &mut []
    };
    let ended = run.run(duration, &stop, taps)?;
    let wall = started.elapsed().as_secs_f64();
    let summary = ended.summary;
    let interrupted = stop.load(Ordering::Relaxed);
    if let Some(url) = telemetry.web_url().filter(|_| !interrupted) {
        println!("the run has ended; {url} serves its recording until Ctrl-C");
        while !stop.load(Ordering::Relaxed) {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }
    drop(telemetry);
    print!("{summary}");
    println!(
        "wall time {:.4} s: {:.1}× real time",
        wall,
        summary.duration / wall.max(1e-9)
    );
    let (t, taps) = (&ended.timings, &ended.taps);
    let frames = t.vision.frames;
    let per_frame = |d: std::time::Duration| 1e3 * d.as_secs_f64() / (frames.max(1) as f64);
    println!(
        "time per camera frame ({frames} frames): render {:.2} ms, detect {:.2} ms, control {:.2} ms, physics {:.2} ms, logging {:.2} ms, theory {:.2} ms",
        per_frame(t.vision.render),
        per_frame(t.vision.detect),
        per_frame(ended.control),
        per_frame(t.physics),
        per_frame(taps.logging),
        per_frame(taps.theory)
    );
    if let Some(file) = summary_json {
        let json = serde_json::to_string_pretty(&summary)?;
        std::fs::write(&file, json).with_context(|| format!("writing {}", file.display()))?;
    }
    if interrupted {
        bail!(
            "interrupted at t = {:.3} s; the recording holds everything up to then",
            summary.duration
        );
    }
    if !matches!(summary.outcome, Outcome::Converged { .. }) {
        bail!("did not converge: {}", summary.outcome);
    }
    Ok(())
}

/// `run --branch-at`: both futures into one recording, a summary of each.
#[allow(clippy::too_many_arguments)]
fn branched(
    path: &std::path::Path,
    scene: scene::Scene,
    controller: Controller,
    (at, changes): (f64, Vec<dmp_ibvs::closed_loop::Change>),
    duration: f64,
    sinks: &Sinks,
    summary_json: Option<PathBuf>,
    stop: &AtomicBool,
) -> Result<()> {
    let mut telemetry = Telemetry::open(&scene.name, sinks)?;
    if let Some(url) = telemetry.web_url() {
        println!("serving the web viewer: open {url}");
    }
    println!(
        "running {} for {duration} s, branching at {at} s",
        path.display()
    );
    let mut telemetry_tap: [&mut dyn Tap; 1] = [&mut telemetry];
    let taps: &mut [&mut dyn Tap] = if sinks.any() {
        &mut telemetry_tap
    } else {
        &mut []
    };
    let both = dmp_ibvs::run::branch::run(scene, controller, at, changes, duration, stop, taps)?;
    drop(telemetry);
    println!("original:");
    print!("{}", both.original.summary);
    println!("{}:", both.branch);
    print!("{}", both.branched.summary);
    if let Some(file) = summary_json {
        let json = serde_json::json!({
            "original": both.original.summary,
            "branch": {
                "index": both.branch.index,
                "t": both.branch.t,
                "changes": both.branch.changes.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "summary": both.branched.summary,
            },
        });
        let text = serde_json::to_string_pretty(&json)?;
        std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    }
    if stop.load(Ordering::Relaxed) {
        bail!("interrupted; the recording holds everything up to then");
    }
    Ok(())
}

#[cfg(feature = "gui")]
fn gui(
    scene: PathBuf,
    save: Option<PathBuf>,
    screenshot: Option<(PathBuf, f64)>,
    web: Option<WebServe>,
) -> Result<()> {
    if let Some((_, after)) = &screenshot
        && !(after.is_finite() && *after >= 0.0)
    {
        bail!("--after must be a non-negative number of seconds, got {after}");
    }
    let stop = Arc::new(AtomicBool::new(false));
    let handler_flag = stop.clone();
    ctrlc::set_handler(move || handler_flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let options = window::WindowOptions {
        scene,
        save,
        screenshot,
        web,
    };
    window::run(options, stop)?;
    Ok(())
}

#[cfg(not(feature = "gui"))]
fn gui(
    _scene: PathBuf,
    _save: Option<PathBuf>,
    _screenshot: Option<(PathBuf, f64)>,
    _web: Option<WebServe>,
) -> Result<()> {
    bail!(
        "this dmp-ibvs was built without the `gui` feature (cargo build --no-default-features); `make gui` builds it with the window"
    )
}

fn train(demonstration: PathBuf, output: PathBuf, scene: Option<PathBuf>) -> Result<()> {
    let spec = match scene {
        Some(path) => scene::load(&path)?.dmp,
        None => toml::from_str::<scene::DmpSpec>("demonstration = \"\"")
            .context("the built-in DMP defaults")?,
    };
    let demo = Demonstration::read(&demonstration)?;
    let weights = spec
        .fit(&demo)
        .with_context(|| format!("fitting {}", demonstration.display()))?;
    let json = serde_json::to_string_pretty(&weights)?;
    std::fs::write(&output, json).with_context(|| format!("writing {}", output.display()))?;
    println!(
        "fitted θ_p ({}×3) and θ_o ({}×3) to {} samples; wrote {}",
        weights.theta_p.len(),
        weights.theta_o.len(),
        demo.len(),
        output.display()
    );
    Ok(())
}

fn demo(
    path: PathBuf,
    output: PathBuf,
    via: Option<Vec<f64>>,
    duration: Option<f64>,
    rate: f64,
) -> Result<()> {
    let scene = scene::load(&path)?;
    let duration = duration.unwrap_or(scene.dmp.tau);
    if let Err(error) = dmp_ibvs_control::demonstration::sample_intervals(duration, rate) {
        use dmp_ibvs_control::demonstration::SamplingError;
        let flag = match error {
            SamplingError::Rate(_) => "--rate",
            SamplingError::Duration(_) => "--duration",
            SamplingError::Count { .. } => "--duration × --rate",
        };
        bail!("{flag}: {error}");
    }
    let demonstration = dmp_ibvs::closed_loop::demonstration_for(
        &scene,
        via.map(|v| Vector3::new(v[0], v[1], v[2])),
        duration,
        rate,
    )?;
    demonstration.write(&output)?;
    println!(
        "wrote {} samples over {duration} s to {}",
        demonstration.len(),
        output.display()
    );
    Ok(())
}
