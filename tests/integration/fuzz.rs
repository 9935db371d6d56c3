//! A mutation fuzz of the three parsers a user's files reach: scene TOML, sweep TOML and
//! demonstration CSV. Each case takes a shipped file and mutates it (a value replaced by
//! another of any type, a key renamed, a line dropped or doubled, the text truncated, bytes
//! changed); the properties: the parser does not panic; an error names the file and a line
//! (≥ 1) or a key; what it accepts holds no NaN or infinity where the loop would read it (a
//! scene builds a simulation whose first steps are finite, a demonstration fits to finite
//! weights). Deterministic (seeded); `SHORT_CASES` per parser in `make test`, `LONG_CASES` with
//! `cargo test --release --test integration fuzz -- --ignored`.

use dmp_ibvs::closed_loop::Simulation;
use dmp_ibvs::{scene, sweep};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::demonstration::Demonstration;
use dmp_ibvs_control::rng::Rng;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

/// Cases per parser in the default run.
const SHORT_CASES: usize = 300;
/// Cases per parser in the long (ignored) run.
const LONG_CASES: usize = 20_000;

/// Values a mutation may put in place of another: every TOML type, and the numbers that
/// break arithmetic.
const VALUES: [&str; 22] = [
    "0",
    "-1",
    "1",
    "3",
    "2.5",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "18446744073709551616",
    "true",
    "\"text\"",
    "[]",
    "[1.0, 2.0]",
    "[nan, 1.0, 2.0]",
    "{}",
    "1979-05-27",
    "\"DICT_4X4_50\"",
];

fn pick<'a>(rng: &mut Rng, items: &[&'a str]) -> &'a str {
    items[(rng.next_u64() % items.len() as u64) as usize]
}

fn index(rng: &mut Rng, len: usize) -> usize {
    (rng.next_u64() % len.max(1) as u64) as usize
}

/// One to three mutations of `text`.
fn mutate(text: &str, rng: &mut Rng, csv: bool) -> String {
    let mut text = text.to_owned();
    for _ in 0..=index(rng, 3) {
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        if lines.is_empty() {
            lines.push(String::new());
        }
        let l = index(rng, lines.len());
        match index(rng, 7) {
            // A value replaced: after `=` in TOML, a field in CSV.
            0 | 1 => {
                let value = pick(rng, &VALUES);
                if csv {
                    let mut fields: Vec<String> = lines[l].split(',').map(str::to_owned).collect();
                    let f = index(rng, fields.len());
                    fields[f] = value.to_owned();
                    lines[l] = fields.join(",");
                } else if let Some((key, _)) = lines[l].split_once('=') {
                    lines[l] = format!("{key}= {value}");
                }
            }
            // A key renamed, or a CSV column dropped.
            2 => {
                if csv {
                    let mut fields: Vec<&str> = lines[l].split(',').collect();
                    fields.remove(index(rng, fields.len()));
                    lines[l] = fields.join(",");
                } else if let Some((_, value)) = lines[l].split_once('=') {
                    lines[l] = format!("{} ={value}", pick(rng, &["speed", "n_0", "k_p", "x y"]));
                }
            }
            3 => {
                lines.remove(l);
            }
            4 => {
                let copy = lines[l].clone();
                lines.insert(l, copy);
            }
            5 => {
                let joined = lines.join("\n");
                let cut = joined.floor_char_boundary(index(rng, joined.len() + 1));
                lines = joined[..cut].lines().map(str::to_owned).collect();
            }
            _ => {
                let mut bytes = lines.join("\n").into_bytes();
                for _ in 0..=index(rng, 4) {
                    let at = index(rng, bytes.len());
                    let byte = (rng.next_u64() & 0xff) as u8;
                    if bytes.is_empty() {
                        bytes.push(byte);
                    } else {
                        bytes[at] = byte;
                    }
                }
                lines = String::from_utf8_lossy(&bytes)
                    .lines()
                    .map(str::to_owned)
                    .collect();
            }
        }
        text = lines.join("\n");
        text.push('\n');
    }
    text
}

/// The error names `file` and a line ≥ 1 or a key.
fn assert_located(message: &str, file: &Path, case: &str) {
    let file = file.display().to_string();
    let after = message
        .strip_prefix(&file)
        .unwrap_or_else(|| panic!("error does not start with {file}: {message}\n{case}"));
    let line = after
        .strip_prefix(':')
        .and_then(|rest| rest.split(':').next())
        .and_then(|n| n.parse::<usize>().ok());
    assert!(
        line.is_some_and(|n| n >= 1) || message.contains("key `"),
        "error names no line or key: {message}\n{case}"
    );
}

/// A scene the parser accepted: its first steps are finite.
fn assert_runs_finite(scene: scene::Scene, case: &str) {
    let Ok(mut sim) = Simulation::new(scene, Controller::Switched) else {
        return;
    };
    for _ in 0..20 {
        let Ok(record) = sim.step() else {
            return;
        };
        assert!(
            record
                .control
                .x
                .iter()
                .chain(record.control.accel.iter())
                .all(|v| v.is_finite()),
            "a NaN reached the loop at t = {}\n{case}",
            record.t
        );
    }
}

fn fuzz_scenes(cases: usize) {
    let names = [
        "exp1",
        "exp2",
        "exp3",
        "exp3_walls",
        "moving_marker",
        "exp1_free_camera",
    ];
    let mut rng = Rng::new(16);
    let mut accepted = 0;
    for k in 0..cases {
        let name = names[k % names.len()];
        let path = PathBuf::from(format!("scenes/{name}.toml"));
        let text = mutate(
            &std::fs::read_to_string(&path).expect("scene"),
            &mut rng,
            false,
        );
        let result = catch_unwind(AssertUnwindSafe(|| scene::parse(&text, &path)))
            .unwrap_or_else(|_| panic!("scene parser panicked on\n{text}"));
        match result {
            Ok(scene) => {
                accepted += 1;
                // Every few accepted scenes, a simulation's first steps (the URDF and the fit
                // cost milliseconds).
                if accepted % 10 == 1 {
                    assert_runs_finite(scene, &text);
                }
            }
            Err(error) => assert_located(&error.to_string(), &path, &text),
        }
    }
    eprintln!("scenes: {cases} cases, {accepted} accepted");
}

fn fuzz_sweeps(cases: usize) {
    let scratch = tempfile::tempdir().expect("temp folder");
    let folder = scratch.path();
    let scenes = std::fs::canonicalize("scenes").expect("scenes");
    let names = ["exp1_starts", "exp2_occlusions", "exp3_walls"];
    let mut rng = Rng::new(17);
    let mut accepted = 0;
    for k in 0..cases {
        let shipped = std::fs::read_to_string(format!("sweeps/{}.toml", names[k % names.len()]))
            .expect("sweep")
            .replace("../scenes", &scenes.display().to_string());
        let text = mutate(&shipped, &mut rng, false);
        let path = folder.join(format!("case{k}.toml"));
        std::fs::write(&path, &text).expect("write");
        let result = catch_unwind(AssertUnwindSafe(|| sweep::spec::load(&path)))
            .unwrap_or_else(|_| panic!("sweep parser panicked on\n{text}"));
        match result {
            Ok((spec, base)) => {
                accepted += 1;
                let (scene, _) = spec.sample(&base, 0);
                assert!(
                    scene.validate().is_ok(),
                    "a sampled scene is invalid\n{text}"
                );
            }
            // A mutated base-scene path names the scene file; everything else the sweep file.
            Err(sweep::SweepError::Scene(error)) => {
                let message = error.to_string();
                assert!(
                    message.contains(".toml") || message.contains("cannot read"),
                    "{message}"
                );
            }
            Err(error) => assert_located(&error.to_string(), &path, &text),
        }
        std::fs::remove_file(&path).ok();
    }
    eprintln!("sweeps: {cases} cases, {accepted} accepted");
}

fn fuzz_demonstrations(cases: usize) {
    let path = PathBuf::from("assets/exp1_demo.csv");
    let shipped = std::fs::read_to_string(&path).expect("demonstration");
    let spec = scene::load(Path::new("scenes/exp1.toml"))
        .expect("scene")
        .dmp;
    let mut rng = Rng::new(18);
    let mut accepted = 0;
    for _ in 0..cases {
        let text = mutate(&shipped, &mut rng, true);
        let result = catch_unwind(AssertUnwindSafe(|| Demonstration::parse(&text, &path)))
            .unwrap_or_else(|_| panic!("demonstration parser panicked on\n{text}"));
        match result {
            Ok(demonstration) => {
                accepted += 1;
                if let Ok(weights) = spec.fit(&demonstration) {
                    let mut values = weights.theta_p.iter().chain(&weights.theta_o).flatten();
                    assert!(
                        values.all(|v| v.is_finite()),
                        "a demonstration fitted to non-finite weights\n{text}"
                    );
                }
            }
            Err(error) => assert_located(&error.to_string(), &path, &text),
        }
    }
    eprintln!("demonstrations: {cases} cases, {accepted} accepted");
}

#[test]
fn mutated_scenes_sweeps_and_demonstrations_are_refused_with_their_place_or_run_finite() {
    fuzz_scenes(SHORT_CASES);
    fuzz_sweeps(SHORT_CASES);
    fuzz_demonstrations(SHORT_CASES);
}

#[test]
#[ignore = "the long fuzz: cargo test --release --test integration fuzz -- --ignored"]
fn long_fuzz_of_the_parsers() {
    fuzz_scenes(LONG_CASES);
    fuzz_sweeps(LONG_CASES);
    fuzz_demonstrations(LONG_CASES);
}
