//! What the closed-loop tests share: load a scene, run it headless, watch every step.

use dmp_ibvs::closed_loop::StepRecord;
use dmp_ibvs::run::{Run, Tap};
use dmp_ibvs::scene::{self, Scene};
use dmp_ibvs::summary::Summary;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::supervisor::Mode;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// `scenes/NAME.toml`.
pub fn load(name: &str) -> Scene {
    scene::load(Path::new(&format!("scenes/{name}.toml"))).expect("scene")
}

/// Run a scene for its duration with `controller` and `taps`.
pub fn run_tapped(scene: Scene, controller: Controller, taps: &mut [&mut dyn Tap]) -> Summary {
    let duration = scene.duration;
    let run = Run::new(scene, controller).expect("simulation");
    run.run(duration, &AtomicBool::new(false), taps)
        .expect("run")
        .summary
}

/// Run a scene for its duration with `controller`, handing every step to `observe`.
pub fn run_observed(
    scene: Scene,
    controller: Controller,
    observe: &mut dyn FnMut(&StepRecord),
) -> Summary {
    run_tapped(scene, controller, &mut [&mut |r: &StepRecord| observe(r)])
}

/// Run the switched system on a scene.
pub fn run(scene: Scene) -> Summary {
    run_observed(scene, Controller::Switched, &mut |_| {})
}

/// Assert Experiment 1's story: no corner in view at the start, the DMP first, one switch, to
/// IBVS, and neither a NaN nor divergence.
pub fn assert_blind_start_and_one_switch(summary: &Summary) {
    assert_eq!(
        summary.corners_visible_at_start, 0,
        "no corner in view at the start"
    );
    assert_eq!(summary.intervals[0].mode, Mode::Dmp, "starts in DMP");
    assert_eq!(summary.switches.len(), 1, "{:#?}", summary.switches);
    assert_eq!(summary.switches[0].to, Mode::Ibvs);
    assert!(!summary.nan && summary.stop.is_none(), "{:?}", summary.stop);
}

/// Assert that an IBVS interval's V_v falls to at most 1 % of its value at the switch, both of
/// the e_i the law is fed and of the measured e_i (the plant converges, not only the filter).
pub fn assert_v_v_falls_100_fold(interval: &dmp_ibvs::summary::Interval, what: &str) {
    assert!(
        interval.v_end <= 0.01 * interval.v_start,
        "{what}: V_v {} → {}, not to 1 %",
        interval.v_start,
        interval.v_end
    );
    let [start, end] = interval.v_measured.expect("V_v of the measured e_i");
    assert!(
        end <= 0.01 * start,
        "{what}: V_v of the measured e_i {start} → {end}, not to 1 %"
    );
}

/// Largest distance, px, between the corners of an accepted detection (the features the
/// controller gets from a rendered frame) and the projection of the marker corners.
pub fn accepted_detection_error(r: &StepRecord) -> Option<f64> {
    let frame = r.camera_frame.as_ref()?;
    let m = r.frame.as_ref().filter(|m| m.is_complete())?;
    Some(
        m.pixels
            .iter()
            .zip(&frame.projected.pixels)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max),
    )
}

/// [`run_observed`], asserting that every accepted detection lies within 1 px of the
/// projection of the marker corners (issue 7: no bad frame reaches the supervisor or IBVS).
pub fn run_trusting(scene: Scene, controller: Controller) -> Summary {
    let name = scene.name.clone();
    let (mut worst, mut accepted) = (0.0_f64, 0_u64);
    let summary = run_observed(scene, controller, &mut |r| {
        if let Some(error) = accepted_detection_error(r) {
            worst = worst.max(error);
            accepted += 1;
        }
    });
    assert!(
        worst <= 1.0,
        "{name}: an accepted detection lies {worst:.2} px from the projection ({accepted} accepted)"
    );
    summary
}

/// Every entity path of a recording (without the leading `/`) and how many rows it holds.
pub fn rows_per_entity(file: &Path) -> std::collections::BTreeMap<String, usize> {
    rows_where(file, |_| true)
}

/// How many rows each entity of a recording holds on the `step` timeline (its static rows, a
/// series' names or a camera's intrinsics, not counted).
pub fn step_rows_per_entity(file: &Path) -> std::collections::BTreeMap<String, usize> {
    rows_where(file, |chunk| chunk.timelines().contains_key(&"step".into()))
}

/// Every data chunk of a recording, in the order the file holds them.
pub fn chunks(file: &Path) -> impl Iterator<Item = rerun::log::Chunk> + use<> {
    use rerun::external::re_log_encoding::DecoderApp;
    let reader = std::io::BufReader::new(std::fs::File::open(file).expect("open rrd"));
    DecoderApp::decode_lazy(reader).filter_map(|message| {
        match message.expect("decodable message") {
            rerun::log::LogMsg::ArrowMsg(_, arrow) => {
                Some(rerun::log::Chunk::from_arrow_msg(&arrow).expect("chunk"))
            }
            _ => None,
        }
    })
}

/// A chunk's entity path without the leading `/`.
pub fn entity_of(chunk: &rerun::log::Chunk) -> String {
    chunk
        .entity_path()
        .to_string()
        .trim_start_matches('/')
        .to_owned()
}

/// The chunks of `entity` (without the leading `/`) in a recording.
pub fn chunks_of<'a>(
    file: &Path,
    entity: &'a str,
) -> impl Iterator<Item = rerun::log::Chunk> + use<'a> {
    chunks(file).filter(move |chunk| entity_of(chunk) == entity)
}

/// The rows per entity of the chunks that `keep` keeps.
fn rows_where(
    file: &Path,
    keep: impl Fn(&rerun::log::Chunk) -> bool,
) -> std::collections::BTreeMap<String, usize> {
    let mut rows = std::collections::BTreeMap::new();
    for chunk in chunks(file).filter(|chunk| keep(chunk)) {
        *rows.entry(entity_of(&chunk)).or_default() += chunk.num_rows();
    }
    rows
}

/// The first value of `component` that `entity` (without the leading `/`) holds in a
/// recording, if it holds one.
pub fn first_value<C: rerun::Component>(
    file: &Path,
    entity: &str,
    component: rerun::ComponentIdentifier,
) -> Option<C> {
    chunks_of(file, entity).find_map(|chunk| chunk.component_mono::<C>(component, 0)?.ok())
}

/// Every entity path a recording holds, and every `entity:component` pair.
pub fn entity_paths(
    file: &Path,
) -> (
    std::collections::BTreeSet<String>,
    std::collections::BTreeSet<String>,
) {
    let mut paths = std::collections::BTreeSet::new();
    let mut components = std::collections::BTreeSet::new();
    for chunk in chunks(file) {
        let path = entity_of(&chunk);
        for descriptor in chunk.component_descriptors() {
            components.insert(format!("{path}:{}", descriptor.component));
        }
        paths.insert(path);
    }
    (paths, components)
}

/// A run of `scene` (for its `duration`, with the switched controller) recorded into `file`.
pub fn record(scene: Scene, file: &Path) -> Summary {
    let sinks = dmp_ibvs::telemetry::Sinks {
        save: Some(file.to_owned()),
        ..dmp_ibvs::telemetry::Sinks::default()
    };
    let mut telemetry =
        dmp_ibvs::telemetry::Telemetry::open("recorded", &sinks).expect("telemetry");
    run_tapped(scene, Controller::Switched, &mut [&mut telemetry])
}

/// The display names of the views in a recording's blueprint (its chunks are among
/// [`chunks`]; only a view has that component).
pub fn view_names(file: &Path) -> std::collections::BTreeSet<String> {
    use rerun::external::arrow::array::{Array as _, StringArray};
    use rerun::external::re_sdk_types::blueprint::archetypes::ViewBlueprint;
    let name = ViewBlueprint::descriptor_display_name().component;
    let mut names = std::collections::BTreeSet::new();
    for chunk in chunks(file) {
        let Some(array) = chunk.raw_component_array(name) else {
            continue;
        };
        let strings = array
            .as_any()
            .downcast_ref::<StringArray>()
            .expect("a view's name is a string");
        names.extend((0..strings.len()).map(|i| strings.value(i).to_owned()));
    }
    names
}

/// A loopback port nobody listens on right now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// A child process whose standard output is read line by line on a thread, so that a test
/// waits for a sign from it instead of sleeping a fixed time.
pub struct Watched {
    /// The process.
    pub child: std::process::Child,
    lines: std::sync::mpsc::Receiver<String>,
    /// Every line read so far.
    pub seen: Vec<String>,
}

impl Watched {
    /// Start `command` with its standard output and error piped.
    pub fn spawn(command: &mut std::process::Command) -> Self {
        use std::io::BufRead as _;
        use std::process::Stdio;
        let mut child = command
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let stdout = child.stdout.take().expect("piped stdout");
        let (sender, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
            {
                if sender.send(line).is_err() {
                    break;
                }
            }
        });
        Self {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// The first line (from now on) that contains `needle`; fails the test with what was read
    /// when none comes within `timeout` or the output ends.
    pub fn wait_for_line(&mut self, needle: &str, timeout: std::time::Duration) -> String {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(needle) {
                        return line;
                    }
                }
                Err(_) => panic!(
                    "no line with `{needle}` within {timeout:?}; read:\n{}",
                    self.seen.join("\n")
                ),
            }
        }
    }

    /// Send SIGINT (what Ctrl-C sends).
    pub fn interrupt(&self) {
        let status = std::process::Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status()
            .expect("kill");
        assert!(status.success());
    }

    /// Wait for the process to end (killing it after `timeout`); its status, the rest of its
    /// standard output, and its standard error.
    pub fn finish(
        mut self,
        timeout: std::time::Duration,
    ) -> (std::process::ExitStatus, String, String) {
        use std::io::Read as _;
        let deadline = std::time::Instant::now() + timeout;
        let status = loop {
            if let Some(status) = self.child.try_wait().expect("try_wait") {
                break status;
            }
            if std::time::Instant::now() >= deadline {
                let _killed = self.child.kill();
                panic!(
                    "still running after {timeout:?}; read:\n{}",
                    self.seen.join("\n")
                );
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        while let Ok(line) = self
            .lines
            .recv_timeout(std::time::Duration::from_millis(500))
        {
            self.seen.push(line);
        }
        let mut stderr = String::new();
        if let Some(mut pipe) = self.child.stderr.take() {
            let _read = pipe.read_to_string(&mut stderr);
        }
        (status, self.seen.join("\n"), stderr)
    }
}

/// The `sim_time` of every row `entity` (without the leading `/`) holds in a recording, seconds,
/// in the order the file holds them.
pub fn sim_times(file: &Path, entity: &str) -> Vec<f64> {
    let mut times = Vec::new();
    for chunk in chunks_of(file, entity) {
        if let Some(column) = chunk.timelines().get(&"sim_time".into()) {
            times.extend(column.times_raw().iter().map(|ns| *ns as f64 * 1e-9));
        }
    }
    times
}
