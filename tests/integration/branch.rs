//! Rewind and branch (issue 30): a run taken back to a past instant from its snapshots steps on
//! bit for bit as it did, and a change made there gives another future.

use crate::common;
use dmp_ibvs::closed_loop::{Change, Gain, StepRecord};
use dmp_ibvs::run::{History, RewindError, Run};
use dmp_ibvs::summary::Switch;
use dmp_ibvs_control::controller::Controller;

/// Experiment 1 switches to IBVS at 14.9 s: a rewind to 12.5 s replays the switch, a branch at
/// 14.9 s changes what follows it.
const REPLAY_FROM: f64 = 12.5;
const BRANCH_AT: f64 = 14.9;
const END: f64 = 20.0;

/// Everything a step produced that its future consists of, exactly: Debug prints each f64 in
/// its shortest round-trip form, so two prints are equal only when every bit is.
fn fingerprint(r: &StepRecord) -> String {
    let c = &r.control;
    format!(
        "{} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?}",
        r.step,
        r.t,
        r.arm.q,
        r.arm.qdot,
        r.arm.world_from_camera,
        r.link_poses,
        r.measurement.pixels,
        c.mode,
        c.switch,
        c.counters,
        c.x,
        c.e_i,
        c.twist,
        r.qdot_command,
    )
}

/// Step `run` until `end` seconds, keeping snapshots in `history`.
fn run_to(run: &mut Run, history: &mut History, end: f64) -> Vec<StepRecord> {
    let mut steps = Vec::new();
    while run.simulation().time() + 1e-9 < end {
        steps.push(run.step(&mut []).expect("step"));
        history.stepped(run);
    }
    steps
}

/// The index of the first step at or after `t` in a run from the start.
fn index_at(steps: &[StepRecord], t: f64) -> usize {
    steps
        .iter()
        .position(|r| r.t + 1e-9 >= t)
        .expect("the run got there")
}

#[test]
fn a_branch_without_a_change_is_the_original_bit_for_bit_and_one_with_a_change_departs_after_it() {
    let scene = common::load("exp1");
    let hz = scene.rates.control_hz;
    let mut run = Run::new(scene, Controller::Switched).expect("simulation");
    // Room for 6 snapshots a second apart: over 20 s the history thins twice.
    let mut history = History::new(&run, hz as u64, 6);
    let original = run_to(&mut run, &mut history, END);
    assert!(history.len() <= 7, "{} snapshots kept", history.len());
    assert_eq!(history.every(), 4 * hz as u64, "the spacing doubled twice");
    let switches: Vec<Switch> = original.iter().filter_map(Switch::of).collect();
    assert_eq!(
        switches.len(),
        1,
        "Experiment 1 switches once: {switches:?}"
    );
    assert!(switches[0].t > REPLAY_FROM, "{switches:?}");

    let rewound = history.rewind(&mut run, REPLAY_FROM).expect("rewind");
    let first = index_at(&original, REPLAY_FROM);
    assert_eq!(rewound.t, original[first].t, "{rewound:?}");
    assert!(rewound.replayed > 0, "replayed from {} s", rewound.from);
    let again = run_to(&mut run, &mut history, END);
    assert_eq!(again.len(), original.len() - first);
    for (a, b) in again.iter().zip(&original[first..]) {
        assert!(
            fingerprint(a) == fingerprint(b),
            "the replay differs at t = {} s",
            b.t
        );
    }
    let replayed: Vec<Switch> = again.iter().filter_map(Switch::of).collect();
    assert_eq!(replayed, switches, "the switch comes at the same instant");

    history.rewind(&mut run, BRANCH_AT).expect("rewind again");
    let at = index_at(&original, BRANCH_AT);
    assert_eq!(run.simulation().time(), original[at].t);
    run.apply(Change::Gain(Gain::KV, 12.0), &mut [])
        .expect("taps")
        .expect("k_v = 12 is a valid gain");
    history.changed(&run);
    let branch = run_to(&mut run, &mut history, END);
    assert_eq!(branch.len(), original.len() - at);
    // The change acts through the control: the arm is where the original's was when it came.
    assert_eq!(
        format!("{:?}", (&branch[0].arm.q, branch[0].arm.world_from_camera)),
        format!(
            "{:?}",
            (&original[at].arm.q, original[at].arm.world_from_camera)
        ),
    );
    assert_ne!(branch[0].control.twist, original[at].control.twist);
    let differing = branch
        .iter()
        .zip(&original[at..])
        .filter(|(a, b)| fingerprint(a) != fingerprint(b))
        .count();
    assert_eq!(
        differing,
        branch.len(),
        "k_v = 12 changes every step after it"
    );
}

#[test]
fn a_rewind_past_what_the_run_holds_says_so_and_changes_nothing() {
    let scene = common::load("exp1");
    let mut run = Run::new(scene, Controller::Switched).expect("simulation");
    let mut history = History::new(&run, 60, 8);
    run_to(&mut run, &mut history, 1.0);
    let ahead = history
        .rewind(&mut run, 2.0)
        .expect_err("2 s has not been run");
    assert!(matches!(ahead, RewindError::NotYetRun { .. }), "{ahead:?}");
    assert_eq!(
        ahead.to_string(),
        "cannot rewind to t = 2.000 s: the run has only reached 1.000 s"
    );
    let before = history
        .rewind(&mut run, -0.5)
        .expect_err("before the start");
    assert_eq!(
        before.to_string(),
        "cannot rewind to t = -0.500 s: the run starts at 0 s"
    );
    let nan = history.rewind(&mut run, f64::NAN).expect_err("not a time");
    assert!(matches!(nan, RewindError::NotATime(_)), "{nan:?}");
    assert!((run.simulation().time() - 1.0).abs() < 1e-9);
}

/// `dmp-ibvs run scenes/exp1.toml` with `args`.
fn run_exp1(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
        .args(["run", "scenes/exp1.toml"])
        .args(args)
        .output()
        .expect("the binary")
}

#[test]
fn run_branch_at_writes_both_futures_into_one_recording_and_a_summary_of_each() {
    let scratch = tempfile::tempdir().expect("temp dir");
    let (rrd, json) = (scratch.path().join("b.rrd"), scratch.path().join("b.json"));
    let (rrd_arg, json_arg) = (rrd.to_string_lossy(), json.to_string_lossy());
    let output = run_exp1(&[
        "--branch-at",
        "14.9",
        "--set",
        "ibvs.k_v=12",
        "--duration",
        "20",
        "--save",
        &rrd_arg,
        "--summary-json",
        &json_arg,
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("branch 1 from t = 14.900 s: k_v = 12:"),
        "{stdout}"
    );
    let original = common::sim_times(&rrd, "signals/e_p");
    let branch = common::sim_times(&rrd, "signals/e_p/branches/1");
    // 120 Hz: the original's 2400 steps from 0 s, the branch's 612 from 14.9 s on.
    assert_eq!(original.len(), 2400);
    let from = original.iter().filter(|&&t| t + 1e-9 >= BRANCH_AT).count();
    assert_eq!(
        branch.len(),
        from,
        "the branch has every step from {BRANCH_AT} s on"
    );
    assert!(
        (branch[0] - BRANCH_AT).abs() < 1e-6,
        "it begins at {} s",
        branch[0]
    );
    assert_eq!(branch.last(), original.last());
    for entity in [
        "events/branches",
        "events/mode/branches/1",
        "world/paths/branch_1/0",
    ] {
        assert!(
            !common::sim_times(&rrd, entity).is_empty(),
            "{entity} is logged"
        );
    }
    let summaries: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    let e_p = |s: &serde_json::Value| s["final_norms"]["e_p"].as_f64().expect("e_p");
    let (original_e_p, branch_e_p) = (
        e_p(&summaries["original"]),
        e_p(&summaries["branch"]["summary"]),
    );
    assert_ne!(original_e_p, branch_e_p, "k_v = 12 ends elsewhere");
    assert_eq!(summaries["branch"]["changes"][0], "k_v = 12");
}

#[test]
fn a_branch_that_would_change_the_scene_itself_is_refused_with_its_reason() {
    let output = run_exp1(&["--branch-at", "5", "--set", "marker.id=3"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("--set marker.id: a branch changes what can change while the loop runs"),
        "{stderr}"
    );
}

#[test]
fn a_branch_gain_out_of_its_range_is_refused_before_anything_runs() {
    let scratch = tempfile::tempdir().expect("temp dir");
    let rrd = scratch.path().join("refused.rrd");
    let rrd_arg = rrd.to_string_lossy();
    let output = run_exp1(&[
        "--branch-at",
        "5",
        "--set",
        "ibvs.k_v=500",
        "--save",
        &rrd_arg,
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("the branch's change k_v = 500 is refused")
            && stderr.contains("k_v = 500 is outside [0, 20]"),
        "{stderr}"
    );
    assert!(
        !rrd.exists() || common::sim_times(&rrd, "signals/e_p").is_empty(),
        "nothing ran"
    );
}
