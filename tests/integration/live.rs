//! Live means live (issue 15): what reaches a viewer's sink is the step the loop is at. The
//! workbench streams into an in-process sink (the real SDK's CallbackSink, as the window's
//! viewer channel would), and after Pause, Step and a nudge the arm, camera and signals it
//! holds reach the step the status reports, without another step being run. While time runs,
//! the sink is never more than the bound of `docs/telemetry.md` behind the loop (issue 26),
//! with rendered and with projected features.

use dmp_ibvs::closed_loop::Change;
use dmp_ibvs::workbench::{Command, Options, RunState, Speed, Status, Workbench};
use rerun::log::{Chunk, LogMsg};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The newest `step` index each entity of the recording has received.
type Newest = Arc<Mutex<BTreeMap<String, i64>>>;

/// The last translation logged for `world/marker`, world, m.
type MarkerAt = Arc<Mutex<Option<[f32; 3]>>>;

/// The last row's translation in a chunk of Transform3D columns.
fn last_translation(chunk: &Chunk) -> Option<[f32; 3]> {
    use rerun::external::arrow::array::{Array as _, FixedSizeListArray, Float32Array};
    let component = rerun::Transform3D::descriptor_translation().component;
    let column = chunk.raw_component_array(component)?;
    let list = column.as_any().downcast_ref::<FixedSizeListArray>()?;
    let last = list.value(list.len().checked_sub(1)?);
    let values = last.as_any().downcast_ref::<Float32Array>()?;
    Some([values.value(0), values.value(1), values.value(2)])
}

/// The chunks of `messages` on the `step` timeline, each with the newest step it holds.
fn step_chunks(messages: &[LogMsg]) -> impl Iterator<Item = (Chunk, i64)> + '_ {
    messages.iter().filter_map(|message| {
        let LogMsg::ArrowMsg(_, arrow) = message else {
            return None;
        };
        let chunk = Chunk::from_arrow_msg(arrow).ok()?;
        let step = chunk
            .timelines()
            .get(&"step".into())?
            .time_range()
            .max()
            .as_i64();
        Some((chunk, step))
    })
}

fn watching_sink(newest: &Newest, marker: &MarkerAt) -> Arc<dyn rerun::sink::LogSink> {
    let newest = Arc::clone(newest);
    let marker = Arc::clone(marker);
    Arc::new(rerun::sink::CallbackSink::new(
        move |messages: &[LogMsg]| {
            let mut newest = newest.lock().expect("not poisoned");
            for (chunk, step) in step_chunks(messages) {
                let path = chunk.entity_path().to_string();
                if path == "/world/marker"
                    && let Some(at) = last_translation(&chunk)
                {
                    *marker.lock().expect("not poisoned") = Some(at);
                }
                let entry = newest
                    .entry(path.trim_start_matches('/').to_owned())
                    .or_insert(step);
                *entry = (*entry).max(step);
            }
        },
    ))
}

/// The entities that must show the step the loop is at.
const WATCHED: [&str; 5] = [
    "world/camera",
    "world/robot/right_lower_forearm",
    "signals/e_p",
    "signals/q",
    "signals/accel",
];

/// Wait (bounded) until every watched entity has reached the status' step; the entities that
/// lag and their newest step otherwise.
fn lagging(newest: &Newest, status: &Status) -> Vec<(String, Option<i64>)> {
    let step = status.steps as i64 - 1;
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let behind: Vec<(String, Option<i64>)> = {
            let newest = newest.lock().expect("not poisoned");
            WATCHED
                .iter()
                .filter(|path| newest.get(**path).is_none_or(|s| *s < step))
                .map(|path| (path.to_string(), newest.get(*path).copied()))
                .collect()
        };
        if behind.is_empty() || Instant::now() >= deadline {
            return behind;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn wait(w: &Workbench, what: &str, done: impl Fn(&Status) -> bool) -> Status {
    let (reached, status) = w.wait_for(Duration::from_secs(120), done);
    assert!(reached, "{what}: {status:#?}");
    status
}

#[test]
fn the_viewer_holds_the_step_the_loop_is_at_after_pause_step_and_nudge() {
    let newest: Newest = Arc::default();
    let marker: MarkerAt = Arc::default();
    let w = Workbench::start(
        Path::new("scenes/exp1.toml"),
        Options {
            sinks: vec![watching_sink(&newest, &marker)],
            run: true,
            speed: Speed::Fastest,
        },
    )
    .expect("workbench");
    wait(&w, "running", |s| s.t > 3.3);
    w.send(Command::Pause).expect("running");
    let paused = wait(&w, "paused", |s| s.state == RunState::Paused);
    let behind = lagging(&newest, &paused);
    assert!(
        behind.is_empty(),
        "after Pause at step {}: {behind:?}",
        paused.steps - 1
    );

    let before = paused.steps;
    w.send(Command::Step).expect("running");
    let stepped = wait(&w, "stepped", |s| s.steps > before);
    let behind = lagging(&newest, &stepped);
    assert!(
        behind.is_empty(),
        "after Step at step {}: {behind:?}",
        stepped.steps - 1
    );

    w.send(Command::Change(Change::NudgeMarker {
        dx: 0.01,
        dy: 0.0,
        yaw: 0.0,
    }))
    .expect("running");
    let nudged = wait(&w, "nudged", |s| s.marker[0] != stepped.marker[0]);
    assert_eq!(nudged.steps, stepped.steps, "a nudge runs no step");
    let behind = lagging(&newest, &nudged);
    assert!(behind.is_empty(), "after the nudge: {behind:?}");
    let deadline = Instant::now() + Duration::from_secs(5);
    let drawn = loop {
        let drawn = *marker.lock().expect("not poisoned");
        let moved = drawn.is_some_and(|p| (f64::from(p[0]) - nudged.marker[0]).abs() < 1e-4);
        if moved || Instant::now() >= deadline {
            break drawn;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(
        drawn.is_some_and(|p| (f64::from(p[0]) - nudged.marker[0]).abs() < 1e-4),
        "the marker is drawn where the nudge put it ({:?}), not at {drawn:?}",
        nudged.marker
    );
}

/// When each step of `signals/e_p` reached the sink.
type Arrivals = Arc<Mutex<Vec<(Instant, i64)>>>;

fn arrivals_sink(arrivals: &Arrivals) -> Arc<dyn rerun::sink::LogSink> {
    let arrivals = Arc::clone(arrivals);
    Arc::new(rerun::sink::CallbackSink::new(
        move |messages: &[LogMsg]| {
            let now = Instant::now();
            let mut arrivals = arrivals.lock().expect("not poisoned");
            for (chunk, step) in step_chunks(messages) {
                if chunk.entity_path().to_string() == "/signals/e_p" {
                    arrivals.push((now, step));
                }
            }
        },
    ))
}

/// The bound of `docs/telemetry.md` (issue 15's): 50 ms of wall time, plus 5 ms for the SDK's
/// threads to hand a sent chunk on to the sink.
const WALL_BOUND: Duration = Duration::from_millis(50 + 5);

/// The share of samples that must be within [`WALL_BOUND`]. The bound is a wall time on a
/// machine whose 2 cores the test's poller, the loop, the batcher and the other tests share, so
/// a descheduled thread puts some samples over it: with a send every 50 ms, 90 % of the samples
/// trailed by at most 37 ms; with one every 100 ms, only 71 % were within the bound.
const WITHIN_SHARE: f64 = 0.8;

/// Runs `scene` at the fastest pace for about 2 s of wall time, polling the status every 2 ms;
/// returns, per sample, the wall time by which the sink trailed the step the loop had reached,
/// or zero where the sink already held a step within a camera frame of it.
fn lags_while_running(scene: &Path) -> Vec<Duration> {
    let arrivals: Arrivals = Arc::default();
    let w = Workbench::start(
        scene,
        Options {
            sinks: vec![arrivals_sink(&arrivals)],
            run: true,
            speed: Speed::Fastest,
        },
    )
    .expect("workbench");
    let loaded = dmp_ibvs::scene::load(scene).expect("scene");
    let camera_steps = (loaded.rates.control_hz / loaded.rates.camera_hz).round() as i64;
    wait(&w, "running", |s| s.steps > 10);
    let mut samples = Vec::new();
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(2) {
        let status = w.status();
        if status.state == RunState::Running {
            samples.push((Instant::now(), status.steps as i64 - 1));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    w.send(Command::Pause).expect("running");
    wait(&w, "paused", |s| s.state == RunState::Paused);
    // Let what was sent before the pause land; later arrivals only make the lags measured below
    // longer, never shorter.
    std::thread::sleep(Duration::from_millis(200));
    let arrivals = arrivals.lock().expect("not poisoned").clone();
    // When the sink first held `step` or a newer one (arrivals come in time order).
    let reached = |step: i64| arrivals.iter().find(|(_, s)| *s >= step).map(|(t, _)| *t);
    samples
        .iter()
        .map(|(at, step)| {
            if reached(step - camera_steps).is_some_and(|t| t <= *at) {
                Duration::ZERO
            } else {
                reached(*step).map_or(Duration::MAX, |t| t.saturating_duration_since(*at))
            }
        })
        .collect()
}

fn assert_live_while_running(scene: &Path) {
    let mut lags = lags_while_running(scene);
    lags.sort();
    let ms = |q: f64| lags[((lags.len() - 1) as f64 * q) as usize].as_secs_f64() * 1e3;
    println!(
        "{}: over {} samples the sink trailed the loop beyond a camera frame by \
         median {:.1} ms, 90th percentile {:.1} ms, at most {:.1} ms",
        scene.display(),
        lags.len(),
        ms(0.5),
        ms(0.9),
        ms(1.0)
    );
    assert!(lags.len() > 100, "{} samples", lags.len());
    let within = lags.iter().filter(|l| **l <= WALL_BOUND).count() as f64 / lags.len() as f64;
    assert!(
        within >= WITHIN_SHARE,
        "{}: only {:.0} % of samples within {WALL_BOUND:?} of the loop (at least {:.0} % must be)",
        scene.display(),
        within * 100.0,
        WITHIN_SHARE * 100.0
    );
}

#[test]
fn while_time_runs_the_viewer_is_within_the_bound_with_rendered_features() {
    assert_live_while_running(Path::new("scenes/exp1.toml"));
}

#[test]
fn while_time_runs_the_viewer_is_within_the_bound_with_projected_features() {
    let dir = tempfile::tempdir().expect("scratch");
    let scenes = std::fs::canonicalize("scenes").expect("scenes");
    let text = std::fs::read_to_string("scenes/exp1.toml")
        .expect("scene")
        .replace("\"../", &format!("\"{}/../", scenes.display()));
    let file = dir.path().join("exp1_projected.toml");
    std::fs::write(&file, format!("features = \"projected\"\n{text}")).expect("scene");
    assert_live_while_running(&file);
}
