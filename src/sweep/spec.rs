//! Sweep files (`sweeps/*.toml`): a base scene, the controllers to compare, a seed, and what
//! varies and how. Errors name the file, the key and the line, as scene files do.

use super::contender::Contender;
use crate::scene::{self, FeatureSource, Invalid, KeyOverride, Occluder, Scene, SceneError};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::rng::Rng;
use dmp_ibvs_control::servo::ServoLaw;
use dmp_ibvs_control::supervisor::SupervisorReading;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A validated sweep.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The base scene (relative to the sweep file).
    pub scene: PathBuf,
    /// Keys set in the base scene, each `KEY=VALUE` as `run --set` takes it.
    #[serde(default, deserialize_with = "key_overrides")]
    pub set: Vec<KeyOverride>,
    /// The controllers each run is repeated with.
    pub controllers: Vec<Controller>,
    /// The visual-servo laws each controller that runs one (`switched`, `ibvs`) is repeated
    /// with (default: the base scene's `servo.law`).
    pub laws: Option<Vec<ServoLaw>>,
    /// Seed of the sampler: run k's scene depends only on it and k.
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// Number of runs (each with every controller).
    pub runs: usize,
    /// Feature source for every run (default: the scene's).
    pub features: Option<FeatureSource>,
    /// Simulated duration of every run, s (default: the scene's).
    pub duration: Option<f64>,
    /// How Algorithm 1 counts switches in every run (default: the scene's
    /// `supervisor.reading`).
    pub reading: Option<SupervisorReading>,
    /// Generate the demonstration from each run's start (the scene's recipe) instead of the
    /// scene's demonstration file.
    #[serde(default)]
    pub demonstration_per_start: bool,
    /// Failed runs re-run with a recording, at most this many.
    #[serde(default = "d_failure_recordings")]
    pub failure_recordings: usize,
    /// What varies.
    #[serde(default)]
    pub vary: Vary,
}

fn key_overrides<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<KeyOverride>, D::Error> {
    Vec::<String>::deserialize(d)?
        .iter()
        .map(|text| text.parse().map_err(serde::de::Error::custom))
        .collect()
}

fn d_seed() -> u64 {
    1
}
fn d_failure_recordings() -> usize {
    3
}

/// What varies from run to run, each uniformly over its range.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    /// Half-width of each joint's range around the scene's `robot.initial_q`, rad.
    pub initial_q: Option<Vec<f64>>,
    /// Half-width of the marker's shift along world x and y, m; the DMP is not told (it keeps
    /// the scene's marker pose as its trained one).
    pub marker_shift: Option<[f64; 2]>,
    /// Occlusions by a sheet over the marker.
    pub occlusions: Option<Occlusions>,
    /// Range of `vision.noise_sigma`, gray levels.
    pub noise_sigma: Option<[f64; 2]>,
    /// Range of `vision.blur_sigma`, px.
    pub blur_sigma: Option<[f64; 2]>,
    /// Range of `ibvs.k_p`.
    pub k_p: Option<[f64; 2]>,
    /// Range of `ibvs.k_v`.
    pub k_v: Option<[f64; 2]>,
}

/// Occlusion windows: a sheet 5 cm above the marker (as in Experiment 2).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Occlusions {
    /// Range of the number of windows (whole numbers, inclusive).
    pub count: [u32; 2],
    /// Range of each window's start, s.
    pub start: [f64; 2],
    /// Range of each window's length, s.
    pub length: [f64; 2],
    /// Remove the base scene's occluders first, so that the sweep's windows are the only
    /// occlusions (Experiment 2's own windows would otherwise decide every run).
    #[serde(default)]
    pub without_scene_occluders: bool,
}

/// A sweep file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file itself (unreadable, malformed, a key unknown, missing or out of range).
    #[error(transparent)]
    File(SceneError),
    /// The base scene is invalid.
    #[error(transparent)]
    Scene(SceneError),
}

/// Read and validate a sweep file and its base scene.
///
/// Every run's scene must pass the scene file's own checks: the scene is varied at the low and
/// at the high end of every range and validated, and a violation names the sweep's key (read a
/// second time so that the error carries the sweep file's line).
pub fn load(path: &Path) -> Result<(SweepSpec, Scene), SweepError> {
    let mut spec: SweepSpec =
        scene::load_toml(path, SweepSpec::validate).map_err(SweepError::File)?;
    let folder = path.parent().unwrap_or(Path::new("."));
    if spec.scene.is_relative() {
        spec.scene = folder.join(&spec.scene);
    }
    // A `set` key the base scene refuses is the sweep file's error, at its `set` line.
    let scene = scene::load_with(&spec.scene, &spec.set).map_err(|error| match &error {
        SceneError::Override { message, .. } => {
            let message = format!(
                "the base scene {} refuses it: {message}",
                spec.scene.display()
            );
            let refused = |_: &SweepSpec| Err(invalid("set", message.clone()));
            scene::load_toml(path, refused)
                .err()
                .map_or(SweepError::Scene(error), SweepError::File)
        }
        _ => SweepError::Scene(error),
    })?;
    scene::load_toml(path, |s: &SweepSpec| s.validate_ends(&scene)).map_err(SweepError::File)?;
    Ok((spec, scene))
}

/// At most this many runs in a sweep (each is a full simulation of seconds to minutes).
pub const MAX_RUNS: usize = 10_000;
/// At most this many occlusion windows in one run.
pub const MAX_OCCLUSIONS: u32 = 100;

/// The sweep key a base-scene key is varied by.
fn sweep_key(scene_key: &str) -> &'static str {
    match scene_key {
        "vision.noise_sigma" => "vary.noise_sigma",
        "vision.blur_sigma" => "vary.blur_sigma",
        "ibvs.k_p" => "vary.k_p",
        "ibvs.k_v" => "vary.k_v",
        "robot.initial_q" => "vary.initial_q",
        "duration" => "duration",
        key if key.starts_with("occluders") => "vary.occlusions",
        key if key.starts_with("marker") || key.starts_with("dmp") => "vary.marker_shift",
        _ => "vary",
    }
}

fn invalid(key: &str, message: impl Into<String>) -> Invalid {
    Invalid {
        key: key.to_owned(),
        message: message.into(),
    }
}

fn range(r: &Option<[f64; 2]>, key: &str) -> Result<(), Invalid> {
    match r {
        Some([a, b]) if !(a.is_finite() && b.is_finite() && a <= b) => Err(invalid(
            key,
            format!("must be a finite [low, high] range, got [{a}, {b}]"),
        )),
        _ => Ok(()),
    }
}

impl SweepSpec {
    fn validate(&self) -> Result<(), Invalid> {
        if self.controllers.is_empty() {
            return Err(invalid("controllers", "name at least one controller"));
        }
        if let Some(twice) = repeated(&self.controllers) {
            return Err(invalid("controllers", format!("names `{twice}` twice")));
        }
        match &self.laws {
            Some(laws) if laws.is_empty() => {
                return Err(invalid(
                    "laws",
                    "name at least one law, or leave the key out for the scene's",
                ));
            }
            Some(laws) => {
                if let Some(twice) = repeated(laws) {
                    return Err(invalid("laws", format!("names `{twice}` twice")));
                }
            }
            None => {}
        }
        if !(1..=MAX_RUNS).contains(&self.runs) {
            return Err(invalid("runs", format!("must lie in 1..={MAX_RUNS}")));
        }
        if let Some(d) = self.duration
            && !(d.is_finite() && d > 0.0)
        {
            return Err(invalid(
                "duration",
                format!("must be a positive number, got {d}"),
            ));
        }
        let v = &self.vary;
        if let Some(q) = &v.initial_q
            && !q.iter().all(|h| h.is_finite() && *h >= 0.0)
        {
            return Err(invalid("vary.initial_q", "half-widths must be ≥ 0"));
        }
        if let Some(m) = &v.marker_shift
            && !m.iter().all(|h| h.is_finite() && *h >= 0.0)
        {
            return Err(invalid("vary.marker_shift", "half-widths must be ≥ 0"));
        }
        range(&v.noise_sigma, "vary.noise_sigma")?;
        range(&v.blur_sigma, "vary.blur_sigma")?;
        range(&v.k_p, "vary.k_p")?;
        range(&v.k_v, "vary.k_v")?;
        for (r, key) in [
            (&v.noise_sigma, "vary.noise_sigma"),
            (&v.blur_sigma, "vary.blur_sigma"),
        ] {
            if r.is_some_and(|[a, _]| a < 0.0) {
                return Err(invalid(key, "must not go below 0"));
            }
        }
        for (r, key) in [(&v.k_p, "vary.k_p"), (&v.k_v, "vary.k_v")] {
            if r.is_some_and(|[a, _]| a <= 0.0) {
                return Err(invalid(key, "gains must stay positive"));
            }
        }
        if let Some(o) = &v.occlusions {
            if o.count[0] > o.count[1] || o.count[1] > MAX_OCCLUSIONS {
                return Err(invalid(
                    "vary.occlusions.count",
                    format!("must be [low, high] with low ≤ high ≤ {MAX_OCCLUSIONS}"),
                ));
            }
            range(&Some(o.start), "vary.occlusions.start")?;
            if o.start[0] < 0.0 {
                return Err(invalid("vary.occlusions.start", "starts must be ≥ 0 s"));
            }
            range(&Some(o.length), "vary.occlusions.length")?;
            if o.length[0] <= 0.0 {
                return Err(invalid(
                    "vary.occlusions.length",
                    "lengths must be positive",
                ));
            }
        }
        Ok(())
    }

    /// The base scene varied at the low end of every range, then at the high end, each checked
    /// as a scene file is; a violation names the sweep's key and the end.
    fn validate_ends(&self, base: &Scene) -> Result<(), Invalid> {
        if let Some(half) = &self.vary.initial_q
            && half.len() != base.robot.initial_q.len()
        {
            return Err(invalid(
                "vary.initial_q",
                format!(
                    "{} half-width(s) for the scene's {} joints",
                    half.len(),
                    base.robot.initial_q.len()
                ),
            ));
        }
        for law in self.laws.iter().flatten() {
            let mut scene = base.clone();
            scene.servo.law = *law;
            scene.validate().map_err(|e| {
                invalid(
                    "laws",
                    format!("with `{law}` the scene's `{}` {}", e.key, e.message),
                )
            })?;
        }
        for (end, pick) in [("low", 0), ("high", 1)] {
            let (scene, _) = self.vary_scene(base, |r| r[pick]);
            scene.validate().map_err(|e| {
                invalid(
                    sweep_key(&e.key),
                    format!("at the {end} end the scene's `{}` {}", e.key, e.message),
                )
            })?;
        }
        Ok(())
    }

    /// What each run is repeated with: every controller with every law (the base scene's
    /// when the sweep names none), the DMP alone once.
    pub fn contenders(&self, base: &Scene) -> Vec<Contender> {
        let laws = self.laws.clone().unwrap_or_else(|| vec![base.servo.law]);
        Contender::all(&self.controllers, &laws)
    }

    /// The names of the varied values, in the order of [`Sample::values`].
    pub fn columns(&self) -> Vec<String> {
        let v = &self.vary;
        let mut out = Vec::new();
        if let Some(half) = &v.initial_q {
            out.extend((0..half.len()).map(|j| format!("dq{j}")));
        }
        if v.marker_shift.is_some() {
            out.extend(["marker_dx".to_owned(), "marker_dy".to_owned()]);
        }
        if v.occlusions.is_some() {
            out.extend(["occlusions".to_owned(), "occluded_s".to_owned()]);
        }
        for (present, name) in [
            (v.noise_sigma.is_some(), "noise_sigma"),
            (v.blur_sigma.is_some(), "blur_sigma"),
            (v.k_p.is_some(), "k_p"),
            (v.k_v.is_some(), "k_v"),
        ] {
            if present {
                out.push(name.to_owned());
            }
        }
        out
    }

    /// Run `k`'s scene and the values varied in it. Depends only on the seed and `k`.
    pub fn sample(&self, base: &Scene, k: usize) -> (Scene, Sample) {
        // Mixed twice, so that neighbouring seeds and runs give unrelated streams (a plain
        // `seed ^ k·γ` start would make run k + 1's stream run k's shifted by one draw).
        let mut rng = Rng::new(Rng::mix(Rng::mix(self.seed) ^ k as u64));
        // Every run gets its own pixel noise and faults.
        let (vision_seed, faults_seed) = (rng.next_u64(), rng.next_u64());
        let (mut scene, values) = self.vary_scene(base, |[a, b]| a + (b - a) * rng.uniform());
        scene.vision.seed = vision_seed;
        scene.faults.seed = faults_seed;
        (scene, Sample { run: k, values })
    }

    /// The base scene with every varied value drawn by `uniform` from its range, and the drawn
    /// values in the order of [`SweepSpec::columns`].
    fn vary_scene(
        &self,
        base: &Scene,
        mut uniform: impl FnMut([f64; 2]) -> f64,
    ) -> (Scene, Vec<f64>) {
        let mut scene = base.clone();
        if let Some(f) = self.features {
            scene.features = f;
        }
        if let Some(d) = self.duration {
            scene.duration = d;
        }
        if let Some(reading) = self.reading {
            scene.supervisor.reading = reading;
        }
        let mut values = Vec::new();
        let v = &self.vary;
        if let Some(half) = &v.initial_q {
            for (q, &h) in scene.robot.initial_q.iter_mut().zip(half) {
                let dq = uniform([-h, h]);
                *q += dq;
                values.push(dq);
            }
        }
        if let Some([hx, hy]) = v.marker_shift {
            let (dx, dy) = (uniform([-hx, hx]), uniform([-hy, hy]));
            scene.dmp.trained_marker_position = Some(
                scene
                    .dmp
                    .trained_marker_position
                    .unwrap_or(scene.marker.position),
            );
            scene.marker.position[0] += dx;
            scene.marker.position[1] += dy;
            values.extend([dx, dy]);
        }
        if let Some(o) = &v.occlusions {
            if o.without_scene_occluders {
                scene.occluders.clear();
            }
            let count = uniform([f64::from(o.count[0]), f64::from(o.count[1]) + 1.0])
                .floor()
                .min(f64::from(o.count[1])) as u32;
            let mut windows = Vec::new();
            for _ in 0..count {
                let start = uniform(o.start);
                windows.push([start, start + uniform(o.length)]);
            }
            let covered = union_length(&windows);
            if !windows.is_empty() {
                let m = scene.marker.position;
                scene.occluders.push(Occluder {
                    name: "sweep_sheet".into(),
                    center: [m[0], m[1], m[2] + 0.05],
                    size: [0.2, 0.2, 0.002],
                    rpy: [0.0; 3],
                    windows,
                });
            }
            values.extend([f64::from(count), covered]);
        }
        if let Some(r) = v.noise_sigma {
            scene.vision.noise_sigma = uniform(r);
            values.push(scene.vision.noise_sigma);
        }
        if let Some(r) = v.blur_sigma {
            scene.vision.blur_sigma = uniform(r);
            values.push(scene.vision.blur_sigma);
        }
        if let Some(r) = v.k_p {
            scene.ibvs.k_p = uniform(r);
            values.push(scene.ibvs.k_p);
        }
        if let Some(r) = v.k_v {
            scene.ibvs.k_v = uniform(r);
            values.push(scene.ibvs.k_v);
        }
        (scene, values)
    }
}

/// The first value that `values` holds twice.
fn repeated<T: PartialEq + std::fmt::Display>(values: &[T]) -> Option<&T> {
    values
        .iter()
        .enumerate()
        .find(|(k, v)| values[..*k].contains(v))
        .map(|(_, v)| v)
}

/// Total length of the union of `[start, end)` windows (overlaps counted once).
fn union_length(windows: &[[f64; 2]]) -> f64 {
    let mut sorted = windows.to_vec();
    sorted.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let (mut total, mut reach) = (0.0, f64::NEG_INFINITY);
    for [start, end] in sorted {
        let from = start.max(reach);
        if end > from {
            total += end - from;
        }
        reach = reach.max(end);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::{SweepError, load, union_length};
    use crate::scene::SceneError;

    /// Write `text` as a sweep file in a folder of its own and load it.
    fn load_text(name: &str, text: &str) -> Result<(), SweepError> {
        let folder = tempfile::tempdir().expect("temp folder");
        let path = folder.path().join(name);
        let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/exp2.toml");
        std::fs::write(&path, format!("scene = \"{scene}\"\n{text}")).expect("write");
        load(&path).map(|_| ())
    }

    /// Values that would make a sweep unbounded or meaningless are refused with the sweep
    /// file's line and key.
    #[test]
    fn unbounded_or_meaningless_ranges_are_refused_with_line_and_key() {
        let base = "controllers = [\"switched\"]\nruns = 2\n";
        assert!(load_text("ok.toml", base).is_ok());
        for (name, extra, key, line) in [
            (
                "runs.toml",
                "controllers = [\"dmp\"]\nruns = 1000000000\n",
                "runs",
                3,
            ),
            (
                "count.toml",
                "controllers = [\"dmp\"]\nruns = 2\n[vary.occlusions]\ncount = [0, 4000000000]\nstart = [1.0, 2.0]\nlength = [0.1, 0.2]\n",
                "vary.occlusions.count",
                5,
            ),
            (
                "laws.toml",
                "controllers = [\"switched\"]\nruns = 2\nlaws = [\"pbvs\", \"ibvs\", \"pbvs\"]\n",
                "laws",
                4,
            ),
            (
                "controllers.toml",
                "controllers = [\"switched\", \"dmp\", \"switched\"]\nruns = 2\n",
                "controllers",
                2,
            ),
            (
                "start.toml",
                "controllers = [\"dmp\"]\nruns = 2\n[vary.occlusions]\ncount = [0, 1]\nstart = [-1.0, 2.0]\nlength = [0.1, 0.2]\n",
                "vary.occlusions.start",
                6,
            ),
        ] {
            match load_text(name, extra) {
                Err(SweepError::File(SceneError::Invalid {
                    key: k, line: l, ..
                })) => {
                    assert_eq!((k.as_str(), l), (key, line), "{name}");
                }
                other => panic!("{name}: {other:?}"),
            }
        }
    }

    /// `set` sets keys in the base scene as `run --set` does; one that is not `KEY=VALUE` is
    /// refused with the sweep file's line.
    #[test]
    fn set_keys_reach_the_base_scene_and_a_bad_one_is_refused_with_its_line() {
        let folder = tempfile::tempdir().expect("temp folder");
        let path = folder.path().join("set.toml");
        let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/exp2.toml");
        let text = format!(
            "scene = \"{scene}\"\ncontrollers = [\"switched\"]\nruns = 2\nset = [\"ibvs.k_v=12.5\", \"servo.law=pbvs\"]\n"
        );
        std::fs::write(&path, &text).expect("write");
        let (_, base) = load(&path).expect("a sweep with set keys");
        assert_eq!(base.ibvs.k_v, 12.5);
        assert_eq!(base.servo.law.to_string(), "pbvs");
        std::fs::write(&path, text.replace("servo.law=pbvs", "servo law")).expect("write");
        match load(&path) {
            Err(SweepError::File(SceneError::Syntax { line, message, .. })) => {
                assert_eq!(line, 4, "{message}");
                assert!(
                    message.contains("`servo law` is not KEY=VALUE"),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
        // A value the base scene refuses is the sweep file's error too, at `set`'s line.
        std::fs::write(&path, text.replace("servo.law=pbvs", "servo.law=foo")).expect("write");
        match load(&path) {
            Err(SweepError::File(SceneError::Invalid {
                key, line, message, ..
            })) => {
                assert_eq!((key.as_str(), line), ("set", 4), "{message}");
                assert!(message.contains("unknown variant `foo`"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn overlapping_windows_are_counted_once() {
        assert!((union_length(&[[1.0, 3.0], [2.0, 4.0], [6.0, 7.0]]) - 4.0).abs() < 1e-12);
        assert_eq!(union_length(&[]), 0.0);
    }
}

/// One run's varied values.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Run index.
    pub run: usize,
    /// The varied values, in the order of [`SweepSpec::columns`].
    pub values: Vec<f64>,
}
