//! The `dmp-ibvs` binary: clear errors on bad input, `train`, and an interrupted run that still
//! leaves a complete recording.

use crate::common;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn binary() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
}

/// A scratch folder of its own, removed when the test ends (passed or failed).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("dmp-ibvs-{name}-"))
        .tempdir()
        .expect("scratch dir")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// exp1.toml with its relative paths made absolute, edited by `edit`, written to `dir`.
fn edited_scene(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let assets = std::fs::canonicalize("assets").expect("assets");
    let text = std::fs::read_to_string("scenes/exp1.toml")
        .expect("exp1")
        .replace("../assets", &assets.display().to_string());
    let path = dir.join("scene.toml");
    std::fs::write(&path, edit(text)).expect("write scene");
    path
}

#[test]
fn a_bad_scene_value_fails_naming_file_key_and_line() {
    let dir = scratch("bad");
    let scene = edited_scene(dir.path(), |t| t.replace("side = 0.10", "side = -0.10"));
    let output = binary().arg("run").arg(&scene).output().expect("run");
    assert!(!output.status.success());
    let message = stderr(&output);
    let line = std::fs::read_to_string(&scene)
        .expect("scene")
        .lines()
        .position(|l| l.starts_with("side = -0.10"))
        .map_or(0, |i| i + 1);
    assert!(
        message.contains(&format!("{}:{line}: key `marker.side`", scene.display())),
        "{message}"
    );
}

#[test]
fn an_initial_configuration_outside_the_joint_limits_is_named() {
    let dir = scratch("limits");
    let scene = edited_scene(dir.path(), |t| {
        t.replace(
            "initial_q = [0.6, -0.9, 0.3, 1.3, 0.0, 0.6, 0.0]",
            "initial_q = [0.6, -0.9, 0.3, -1.0, 0.0, 0.6, 0.0]",
        )
    });
    let output = binary().arg("run").arg(&scene).output().expect("run");
    assert!(!output.status.success());
    let message = stderr(&output);
    assert!(
        message.contains("robot.initial_q") && message.contains("right_e1"),
        "{message}"
    );
}

#[test]
fn a_malformed_demonstration_names_its_line_and_column() {
    let dir = scratch("demo");
    let demo = dir.path().join("demo.csv");
    let shipped = std::fs::read_to_string("assets/exp1_demo.csv").expect("demo");
    let mut lines: Vec<String> = shipped.lines().map(str::to_owned).collect();
    let mut fields: Vec<&str> = lines[3].split(',').collect();
    fields[2] = "oops";
    lines[3] = fields.join(",");
    std::fs::write(&demo, lines.join("\n")).expect("write");
    let output = binary()
        .args(["train"])
        .arg(&demo)
        .arg("-o")
        .arg(dir.path().join("w.json"))
        .output()
        .expect("train");
    assert!(!output.status.success());
    let message = stderr(&output);
    assert!(
        message.contains(&format!("{}:4: column `ty`", demo.display())),
        "{message}"
    );
}

#[test]
fn train_writes_weights_for_every_basis_function() {
    let dir = scratch("train");
    let weights = dir.path().join("weights.json");
    let output = binary()
        .args([
            "train",
            "assets/exp1_demo.csv",
            "--scene",
            "scenes/exp1.toml",
            "-o",
        ])
        .arg(&weights)
        .output()
        .expect("train");
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&weights).expect("weights")).expect("json");
    assert_eq!(json["theta_p"].as_array().map(Vec::len), Some(30));
    assert_eq!(json["theta_o"].as_array().map(Vec::len), Some(30));
    assert_eq!(json["gains"]["tau"].as_f64(), Some(25.0));
}

#[test]
fn connect_to_no_viewer_fails_fast_with_a_clear_message() {
    let port = common::free_port();
    let output = binary()
        .args(["run", "scenes/exp1.toml", "--duration", "1", "--connect"])
        .arg(format!("rerun+http://127.0.0.1:{port}/proxy"))
        .output()
        .expect("run");
    assert!(!output.status.success());
    assert!(
        stderr(&output).contains("no Rerun viewer answers"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn an_interrupted_run_leaves_a_complete_recording() {
    let dir = scratch("interrupt");
    let file = dir.path().join("long.rrd");
    let mut run = common::Watched::spawn(
        binary()
            .args(["run", "scenes/exp1.toml", "--duration", "100000", "--save"])
            .arg(&file),
    );
    // The run prints this once the Ctrl-C handler is installed and the loop is about to start.
    run.wait_for_line(
        "running scenes/exp1.toml",
        std::time::Duration::from_secs(60),
    );
    run.interrupt();
    let (status, _, stderr) = run.finish(std::time::Duration::from_secs(60));
    assert!(!status.success(), "an interrupted run exits non-zero");
    assert!(stderr.contains("interrupted at t ="), "{stderr}");
    // Every message decodes, and the file ends with its footer (the manifest it carries).
    use rerun::external::re_log_encoding::DecoderApp;
    let reader = std::io::BufReader::new(std::fs::File::open(&file).expect("rrd"));
    let mut decoder = DecoderApp::decode_lazy(reader);
    let mut count = 0;
    for message in decoder.by_ref() {
        let _message = message.expect("decodable");
        count += 1;
    }
    assert!(count > 10, "{count} messages");
    let manifests = decoder.rrd_manifests().expect("manifests");
    assert!(!manifests.is_empty(), "the recording has no footer");
}

#[test]
fn a_run_that_ends_far_from_the_goal_says_it_did_not_converge_and_fails() {
    // Experiment 1 with a short duration: the DMP is still on its way.
    let output = binary()
        .args(["run", "scenes/exp1.toml", "--duration", "5"])
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("run");
    assert!(
        !output.status.success(),
        "a run that did not converge exits non-zero"
    );
    let message = stderr(&output);
    assert!(
        message.contains("did not converge") && message.contains("limits.converged_pose_error"),
        "{message}"
    );
    // A verdict, not a bug: no backtrace, even where one is asked for.
    assert!(!message.to_lowercase().contains("backtrace"), "{message}");
    let printed = String::from_utf8_lossy(&output.stdout);
    assert!(printed.contains("did not converge"), "{printed}");
}

#[test]
fn a_bad_fault_probability_and_waypoints_out_of_order_are_named_with_their_lines() {
    let dir = scratch("faults");
    let scene = edited_scene(dir.path(), |t| {
        format!("{t}\n[faults]\ndropout_probability = 1.5\n")
    });
    let output = binary().arg("run").arg(&scene).output().expect("run");
    assert!(!output.status.success());
    let message = stderr(&output);
    let lines = std::fs::read_to_string(&scene).expect("scene");
    let line = lines
        .lines()
        .position(|l| l.starts_with("dropout_probability"))
        .map_or(0, |i| i + 1);
    assert!(
        message.contains(&format!(
            "{}:{line}: key `faults.dropout_probability`",
            scene.display()
        )),
        "{message}"
    );
    let scene = edited_scene(dir.path(), |t| {
        t.replace(
            "rpy = [0.0, 0.0, -2.356194490192345]\n",
            "rpy = [0.0, 0.0, -2.356194490192345]\nmotion = { waypoints = [[1.0, 0, 0, 0], [0.5, 0, 0, 0]] }\n",
        )
    });
    let output = binary().arg("run").arg(&scene).output().expect("run");
    let message = stderr(&output);
    let line = std::fs::read_to_string(&scene)
        .expect("scene")
        .lines()
        .position(|l| l.starts_with("motion ="))
        .map_or(0, |i| i + 1);
    assert!(
        message.contains(&format!(
            "{}:{line}: key `marker.motion.waypoints[1]`",
            scene.display()
        )) && message.contains("times must increase"),
        "{message}"
    );
}
