//! A mutation fuzz of the four parsers a user's files reach: scene TOML, sweep TOML,
//! demonstration CSV and URDF. Each case takes a shipped file and mutates it (a value replaced by
//! another of any type, a key renamed, a line dropped or doubled, the text truncated, bytes
//! changed); the properties: the parser does not panic; an error names the file and a line
//! (≥ 1) or a key; what it accepts holds no NaN or infinity where the loop would read it (a
//! scene builds a simulation whose first steps are finite, a demonstration fits to finite
//! weights, a URDF is refused with its element or runs its first steps finite, or is ended by
//! the watchdog, within a minute). Deterministic (seeded); `SHORT_CASES` per parser (and
//! `URDF_CASES` URDFs) in `make test`, `LONG_CASES` with `cargo test --release --test
//! integration fuzz -- --ignored`.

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
/// Mutated URDFs in the default run (each accepted one builds a simulation).
const URDF_CASES: usize = 150;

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
    let names = ["exp1_starts", "exp1_laws", "exp2_occlusions", "exp3_walls"];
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
                for contender in spec.contenders(&base) {
                    let mut scene = scene.clone();
                    contender.apply(&mut scene);
                    assert!(
                        scene.validate().is_ok(),
                        "a sampled scene is invalid with {contender}\n{text}"
                    );
                }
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
    fuzz_urdfs(LONG_CASES / 10);
}

/// Values a URDF mutation may put in an attribute: the numbers that break arithmetic or
/// physics, vectors of them, and text.
const URDF_VALUES: [&str; 16] = [
    "nan",
    "inf",
    "-1",
    "0",
    "1e300",
    "-1e-300",
    "0 0 0",
    "nan 0 0",
    "1e300 0 0",
    "-1 0 0",
    "0 0 1e300",
    "1 2",
    "text",
    "",
    "base_link",
    "wrist_3_link",
];

/// One to three mutations of a URDF: an attribute's value replaced, a name given to another
/// element, a line (an element, mostly) deleted or doubled.
fn mutate_urdf(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    for _ in 0..=index(rng, 3) {
        let l = index(rng, lines.len());
        let attributes: Vec<(usize, usize)> = lines[l]
            .match_indices("=\"")
            .filter_map(|(at, _)| {
                let start = at + 2;
                lines[l][start..].find('"').map(|len| (start, start + len))
            })
            .collect();
        match index(rng, 4) {
            0 | 1 if !attributes.is_empty() => {
                let (start, end) = attributes[index(rng, attributes.len())];
                let value = pick(rng, &URDF_VALUES);
                lines[l].replace_range(start..end, value);
            }
            2 => {
                lines.remove(l);
            }
            _ => {
                let copy = lines[l].clone();
                lines.insert(l, copy);
            }
        }
    }
    lines.join("\n") + "\n"
}

/// What a mutated URDF did: refused at load with its place, or built and ran its first steps
/// finite, or was ended by the watchdog.
fn check_urdf_case(scene: &scene::Scene, file: &Path, text: &str) -> bool {
    let mut robot = scene.robot.clone();
    robot.urdf = file.to_path_buf();
    let loaded = catch_unwind(AssertUnwindSafe(|| scene::chain::read(&robot)))
        .unwrap_or_else(|_| panic!("the URDF loader panicked on\n{text}"));
    match loaded {
        Err(error @ scene::chain::ChainError::Defect { .. }) => {
            let message = error.to_string();
            let scene::chain::ChainError::Defect { defect, .. } = &error else {
                unreachable!()
            };
            assert!(
                message.starts_with(&file.display().to_string()),
                "{message}"
            );
            match &defect.element {
                scene::urdf_check::Element::Link(name)
                | scene::urdf_check::Element::Joint(name) => assert!(
                    text.contains(&format!("name=\"{name}\"")),
                    "the defect names an element the URDF does not have: {message}\n{text}"
                ),
                scene::urdf_check::Element::Robot => {}
            }
            false
        }
        Err(error @ scene::chain::ChainError::Urdf { .. }) => {
            let message = error.to_string();
            assert!(
                message.starts_with(&file.display().to_string()),
                "{message}"
            );
            false
        }
        // A `[robot]` key that no longer fits: the scene's loader names the key.
        Err(scene::chain::ChainError::Key { .. }) => false,
        Ok(_) => {
            run_urdf_case(scene, robot, text);
            true
        }
    }
}

/// A URDF the loader accepted: its simulation's first steps, in a thread of their own so that
/// a hang fails the test instead of stopping it.
fn run_urdf_case(scene: &scene::Scene, robot: scene::Robot, text: &str) {
    let mut scene = scene.clone();
    scene.robot = robot;
    let (sender, receiver) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            let Ok(mut sim) = Simulation::new(scene, Controller::Switched) else {
                return Ok(());
            };
            for _ in 0..20 {
                let Ok(record) = sim.step() else {
                    // The watchdog, or the vision, ended the run with an error.
                    return Ok(());
                };
                let finite = record.control.x.iter().chain(record.control.accel.iter());
                if !finite.clone().all(|v| v.is_finite()) {
                    return Err(format!("a NaN reached the loop at t = {}", record.t));
                }
            }
            Ok(())
        }));
        sender.send(outcome).ok();
    });
    match receiver.recv_timeout(std::time::Duration::from_secs(60)) {
        Ok(Ok(Ok(()))) => {}
        Ok(Ok(Err(message))) => panic!("{message}\n{text}"),
        Ok(Err(_)) => panic!("the simulation panicked on\n{text}"),
        Err(_) => panic!("20 steps took over 60 s (a hang) on\n{text}"),
    }
}

fn fuzz_urdfs(cases: usize) {
    let scratch = tempfile::tempdir().expect("temp folder");
    let scene = scene::load(Path::new("scenes/ur5e.toml")).expect("scene");
    let shipped = std::fs::read_to_string("assets/ur5e.urdf").expect("urdf");
    let mut rng = Rng::new(19);
    let mut accepted = 0;
    for k in 0..cases {
        let text = mutate_urdf(&shipped, &mut rng);
        let file = scratch.path().join(format!("case{k}.urdf"));
        std::fs::write(&file, &text).expect("write");
        accepted += usize::from(check_urdf_case(&scene, &file, &text));
        std::fs::remove_file(&file).ok();
    }
    eprintln!("URDFs: {cases} cases, {accepted} accepted and run");
    assert!(
        accepted * 10 >= cases,
        "only {accepted} of {cases} URDFs ran: the run path is hardly exercised"
    );
}

#[test]
fn mutated_urdfs_are_refused_with_their_element_or_run_finite_without_a_hang() {
    fuzz_urdfs(URDF_CASES);
}
