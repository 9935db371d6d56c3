//! The workbench without a window: commands over the channel to a real simulation thread, and
//! the egui panel driven headless with egui_kittest (the viewer's egui version) on top of it.

use dmp_ibvs::closed_loop::{Change, Gain, Simulation, StepRecord};
use dmp_ibvs::run::GainCondition;
use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs::workbench::panel::{COVER_LABEL, Panel};
use dmp_ibvs::workbench::{Command, Options, RunState, Speed, Status, Workbench};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::servo::ServoLaw;
use dmp_ibvs_control::supervisor::{Mode, SwitchReason};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use nalgebra::Vector6;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use crate::common;

use common::rows_per_entity;

const EXP1: &str = "scenes/exp1.toml";
const WAIT: Duration = Duration::from_secs(120);

fn start(options: Options) -> Workbench {
    Workbench::start(Path::new(EXP1), options).expect("workbench")
}

fn fastest() -> Options {
    Options {
        speed: Speed::Fastest,
        ..Options::default()
    }
}

fn send(w: &Workbench, command: Command) {
    w.send(command).expect("the thread is running");
}

/// Wait for `done`, failing the test with the last status when it does not come.
fn wait(w: &Workbench, what: &str, done: impl Fn(&Status) -> bool) -> Status {
    let (reached, status) = w.wait_for(WAIT, done);
    assert!(reached, "{what}: {status:#?}");
    status
}

fn paused(s: &Status) -> bool {
    s.state == RunState::Paused
}

/// Send `command` and wait until the thread has applied it (the status moves on).
fn apply(w: &Workbench, command: Command, done: impl Fn(&Status) -> bool) -> Status {
    send(w, command);
    wait(w, "command applied", done)
}

/// Run Experiment 1 to 16 s: IBVS has taken over (the switch is at 14.90 s).
fn run_into_ibvs(w: &Workbench) -> Status {
    send(w, Command::RunUntil(16.0));
    let s = wait(w, "paused at 16 s", |s| s.t >= 16.0 && paused(s));
    assert_eq!(s.mode, Some(Mode::Ibvs), "{s:#?}");
    assert!(s.usable);
    s
}

#[test]
fn pause_stops_simulated_time() {
    let w = start(Options {
        run: true,
        ..fastest()
    });
    wait(&w, "running", |s| s.t > 0.5);
    let s = apply(&w, Command::Pause, paused);
    std::thread::sleep(Duration::from_millis(300));
    let later = w.status();
    assert_eq!(later.t, s.t);
    assert_eq!(later.steps, s.steps);
    assert!(paused(&later));
}

#[test]
fn step_advances_exactly_one_camera_frame() {
    let w = start(fastest());
    let first = apply(&w, Command::Step, |s| s.frames == 1);
    let second = apply(&w, Command::Step, |s| s.frames == 2);
    std::thread::sleep(Duration::from_millis(200));
    let settled = w.status();
    assert_eq!(settled.frames, 2, "one frame per Step");
    assert!(paused(&settled));
    let camera_period = 1.0 / 30.0;
    assert!(
        (second.t - first.t - camera_period).abs() < 1e-9,
        "Δt = {} s",
        second.t - first.t
    );
}

#[test]
fn covering_the_marker_hands_over_to_the_dmp_at_the_next_frame() {
    let w = start(fastest());
    let before = run_into_ibvs(&w);
    send(&w, Command::Change(Change::Cover(true)));
    let s = apply(&w, Command::Step, |s| s.frames == before.frames + 1);
    assert!(s.covered);
    assert!(!s.usable);
    assert_eq!(s.corners_visible, 0, "the sheet hides every corner");
    assert_eq!(s.mode, Some(Mode::Dmp));
    let switch = s.last_switch.expect("a switch");
    assert!(
        switch.t >= before.t && switch.reason == SwitchReason::FeaturesLost,
        "{switch}"
    );
    // Taken away, the marker is seen again.
    send(&w, Command::Change(Change::Cover(false)));
    let s = apply(&w, Command::Step, |s| s.frames == before.frames + 2);
    assert_eq!(s.corners_visible, 4);
}

#[test]
fn a_gain_out_of_its_condition_shows_which_condition_fails() {
    let w = start(fastest());
    let failing = |s: &Status| -> Vec<GainCondition> {
        s.conditions
            .iter()
            .filter(|(_, holds)| !holds)
            .map(|(c, _)| *c)
            .collect()
    };
    let before = failing(&w.status());
    assert!(
        !before.contains(&GainCondition::CriticallyDampedV),
        "{before:?}"
    );
    let s = apply(&w, Command::Change(Change::Gain(Gain::AlphaV, 30.0)), |s| {
        s.gains.contains(&(Gain::AlphaV, 30.0))
    });
    let newly: Vec<GainCondition> = failing(&s)
        .into_iter()
        .filter(|c| !before.contains(c))
        .collect();
    assert_eq!(newly, [GainCondition::CriticallyDampedV]);
    let s = apply(&w, Command::Change(Change::Gain(Gain::KP, -1.0)), |s| {
        s.error.is_some()
    });
    assert!(
        s.error
            .as_deref()
            .is_some_and(|e| e == "key `ibvs.k_p`: must be a positive number, got -1"),
        "{s:#?}"
    );
}

#[test]
fn reset_restores_the_scene() {
    let w = start(fastest());
    let start_status = w.status();
    send(&w, Command::RunUntil(2.0));
    wait(&w, "paused at 2 s", |s| s.t >= 2.0 && paused(s));
    send(&w, Command::Change(Change::Gain(Gain::KP, 3.0)));
    send(
        &w,
        Command::Change(Change::NudgeMarker {
            dx: 0.02,
            dy: 0.0,
            yaw: 0.1,
        }),
    );
    send(&w, Command::Change(Change::Cover(true)));
    let changed = apply(&w, Command::Features(FeatureSource::Projected), |s| {
        s.next_features == Some(FeatureSource::Projected)
    });
    assert!(changed.covered && changed.marker != start_status.marker);
    let changed = apply(&w, Command::ServoLaw(ServoLaw::Pbvs), |s| {
        s.next_law == Some(ServoLaw::Pbvs)
    });
    assert_eq!(
        changed.law,
        Some(ServoLaw::Ibvs),
        "the law changes at the Reset, not before"
    );
    let s = apply(&w, Command::Reset, |s| s.generation == 1);
    assert_eq!(s.t, 0.0);
    assert_eq!(s.steps, 0);
    assert!(!s.covered);
    assert_eq!(s.marker, start_status.marker);
    assert_eq!(s.gains, start_status.gains);
    assert_eq!(s.features, Some(FeatureSource::Projected));
    assert_eq!(s.law, Some(ServoLaw::Pbvs), "the Reset runs the law chosen");
}

#[test]
fn a_scene_that_fails_to_load_leaves_the_running_scene_alone() {
    let dir = tempfile::tempdir().expect("temp dir");
    let broken = dir.path().join("broken.toml");
    let exp1 = std::fs::read_to_string(EXP1).expect("exp1.toml");
    let text: String = exp1
        .lines()
        .map(|line| {
            if line.starts_with("initial_q") {
                "initial_q = \"seven\"".to_owned()
            } else {
                line.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&broken, text).expect("write");
    let w = start(Options {
        run: true,
        ..fastest()
    });
    wait(&w, "running", |s| s.t > 0.2);
    let s = apply(&w, Command::Scene(broken.clone()), |s| s.error.is_some());
    let error = s.error.clone().unwrap_or_default();
    assert!(
        error.contains("broken.toml") && error.contains("initial_q"),
        "{error}"
    );
    assert_eq!(s.scene_file, PathBuf::from(EXP1));
    assert_eq!(s.generation, 0);
    let later = wait(&w, "still running", |later| later.t > s.t + 0.2);
    assert_eq!(later.state, RunState::Running);
}

#[test]
fn every_panel_action_is_in_the_recording() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("ui.rrd");
    let sink = rerun::sink::FileSink::new(file.clone()).expect("file sink");
    let w = start(Options {
        sinks: vec![Arc::new(sink)],
        ..fastest()
    });
    let actions = [
        Command::Step,
        Command::Change(Change::Gain(Gain::KV, 2.5)),
        Command::Change(Change::Cover(true)),
        Command::Change(Change::Cover(false)),
        Command::Change(Change::NudgeMarker {
            dx: 0.0,
            dy: 0.01,
            yaw: 0.0,
        }),
        Command::Speed(Speed::RealTime),
    ];
    for action in actions.iter().cloned() {
        send(&w, action);
    }
    wait(&w, "applied", |s| s.speed == Speed::RealTime);
    w.shutdown().expect("shutdown");
    let rows = rows_per_entity(&file);
    assert_eq!(rows.get("events/ui"), Some(&actions.len()), "{rows:#?}");
    assert_eq!(rows.get("signals/ui/k_v"), Some(&1));
    assert_eq!(rows.get("signals/ui/covered"), Some(&2));
    assert!(rows.contains_key("events/summary"), "the run was finished");
}

/// Experiment 1 with projected features, its marker movable as in the workbench.
fn exp1_projected() -> Simulation {
    let mut scene = common::load("exp1");
    scene.features = FeatureSource::Projected;
    Simulation::interactive(scene, Controller::Switched).expect("simulation")
}

/// The camera twist a step commands, in world: the Jacobian times the joint rates it sends.
fn commanded_twist(r: &StepRecord) -> Vector6<f64> {
    let twist = &r.arm.jacobian * &r.qdot_command;
    Vector6::from_column_slice(twist.as_slice())
}

/// `ξ` (world) turned by `yaw` about world z, both halves: what a twist kept in a goal frame
/// that turns with the marker (whose normal is world z) becomes when it is not re-expressed.
fn turned_about_z(xi: &Vector6<f64>, yaw: f64) -> Vector6<f64> {
    let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), yaw);
    let (v, w) = (r * xi.fixed_rows::<3>(0), r * xi.fixed_rows::<3>(3));
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

#[test]
fn a_yaw_nudge_does_not_make_the_commanded_twist_jump() {
    // Two identical runs into IBVS (the switch is at 14.90 s); one has its marker turned 20°
    // after the camera frame at 15.5 s. Until the next frame the controller sees the same
    // features, so across the nudge the commanded twist must change as it does without it;
    // the new image error then accelerates it, by a bounded acceleration, from the next frame.
    let yaw = 20f64.to_radians();
    let (mut nudged, mut plain) = (exp1_projected(), exp1_projected());
    let mut last: Option<(Mode, bool, Vector6<f64>, Vector6<f64>)> = None;
    while last.is_none_or(|(_, framed, _, _)| nudged.time() < 15.5 || !framed) {
        let (r, p) = (nudged.step().expect("step"), plain.step().expect("step"));
        let framed = r.frame.is_some();
        last = Some((
            r.control.mode,
            framed,
            commanded_twist(&r),
            commanded_twist(&p),
        ));
    }
    let Some((mode, _, before, plain_before)) = last else {
        panic!("no step before the nudge");
    };
    assert_eq!(mode, Mode::Ibvs);
    nudged
        .apply(Change::NudgeMarker {
            dx: 0.0,
            dy: 0.0,
            yaw,
        })
        .expect("nudged");
    let (r, p) = (nudged.step().expect("step"), plain.step().expect("step"));
    assert!(
        r.frame.is_none(),
        "no camera frame in the step after the nudge"
    );
    let (after, plain_after) = (commanded_twist(&r), commanded_twist(&p));
    let jump = (after - before).norm();
    let plain_change = (plain_after - plain_before).norm();
    let turned = (turned_about_z(&before, yaw) - before).norm();
    eprintln!(
        "at the nudge (t = {:.4} s): ‖Δξ‖ = {jump:.3e}, without a nudge {plain_change:.3e}; \
         ξ turned with the goal frame would jump by {turned:.3e} (‖ξ‖ = {:.3e})",
        r.t,
        before.norm()
    );
    assert!(
        jump <= 2.0 * plain_change + 1e-9,
        "the commanded twist jumps at the nudge: ‖Δξ‖ = {jump:.3e}, {:.1}× the step-to-step \
         change without it ({plain_change:.3e})",
        jump / plain_change
    );
    assert!(
        turned > 10.0 * plain_change,
        "the test could not tell a turned twist from a step ({turned:.3e})"
    );
    // From the next frame on, the new error accelerates the twist: report the changes.
    let mut previous = (after, plain_after);
    for k in 1..=8 {
        let (r, p) = (nudged.step().expect("step"), plain.step().expect("step"));
        let next = (commanded_twist(&r), commanded_twist(&p));
        eprintln!(
            "step {k} after the nudge{}: ‖Δξ‖ = {:.3e}, without a nudge {:.3e}",
            if r.frame.is_some() {
                " (camera frame)"
            } else {
                ""
            },
            (next.0 - previous.0).norm(),
            (next.1 - previous.1).norm()
        );
        previous = next;
    }
}

// ---- the panel, driven with egui_kittest ---------------------------------------------------

/// The panel drawing the workbench's live status and sending to it.
fn harness(w: &Workbench) -> Harness<'static, Panel> {
    let handle = w.handle();
    let mut harness = Harness::builder()
        .with_size(egui::vec2(420.0, 1400.0))
        .build_ui_state(
            move |ui, panel: &mut Panel| {
                let status = handle.status();
                panel.ui(ui, &status, &mut |command| {
                    handle.send(command).expect("the thread is running");
                });
            },
            Panel::default(),
        );
    harness.run_steps(2);
    harness
}

fn click(harness: &mut Harness<'_, Panel>, label: &str) {
    harness.get_by_label(label).click();
    harness.run_steps(2);
}

#[test]
fn the_panel_pauses_steps_covers_and_resets() {
    let w = start(fastest());
    let mut panel = harness(&w);
    click(&mut panel, "Run");
    wait(&w, "running", |s| s.t > 0.3);
    click(&mut panel, "Pause");
    let s = wait(&w, "paused", paused);
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(w.status().t, s.t, "Pause stops simulated time");

    click(&mut panel, "Step");
    let stepped = wait(&w, "one frame", |x| x.frames == s.frames + 1);
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(w.status().frames, stepped.frames, "exactly one frame");

    send(&w, Command::RunUntil(16.0));
    let ibvs = wait(&w, "at 16 s", |s| s.t >= 16.0 && paused(s));
    assert_eq!(ibvs.mode, Some(Mode::Ibvs));
    // Press and hold the cover button: the sheet is there while the button is held. The
    // status is settled now, so the layout the button's place is read from stays.
    panel.run_steps(2);
    let centre = panel.get_by_label(COVER_LABEL).rect().center();
    panel.hover_at(centre);
    panel.run_steps(1);
    panel.drag_at(centre);
    panel.run_steps(2);
    wait(&w, "covered", |s| s.covered);
    // The one pointer holds the cover button, so the frame is stepped over the channel.
    send(&w, Command::Step);
    let covered = wait(&w, "a frame", |s| s.frames == ibvs.frames + 1);
    assert!(!covered.usable);
    assert_eq!(covered.mode, Some(Mode::Dmp));
    panel.drop_at(centre);
    panel.run_steps(2);
    wait(&w, "uncovered", |s| !s.covered);

    click(&mut panel, "Reset");
    let reset = wait(&w, "reset", |s| s.generation == 1);
    assert_eq!((reset.t, reset.steps, reset.mode), (0.0, 0, None));
}

#[test]
fn the_panel_shows_a_failing_gain_condition() {
    let w = start(fastest());
    let mut panel = harness(&w);
    assert!(
        panel
            .query_by_label_contains("❌ fails: (eq:DMP_gain_cond)")
            .is_none()
    );
    panel.get_by_label_contains("✔ (eq:DMP_gain_cond) λ_d =");
    let before = w.status().gains;
    // Nudge the β_ω slider with the keyboard, as a user can.
    panel.get_by_label("β_ω").focus();
    panel.run_steps(1);
    panel.key_press(egui::Key::ArrowRight);
    panel.run_steps(2);
    let s = wait(&w, "β_ω changed", |s| s.gains != before);
    let changed: Vec<Gain> = s
        .gains
        .iter()
        .zip(&before)
        .filter(|(a, b)| a != b)
        .map(|(a, _)| a.0)
        .collect();
    assert_eq!(changed, [Gain::BetaW]);
    panel.run_steps(2);
    panel.get_by_label_contains("❌ fails: (eq:DMP_gain_cond) α_ω = 4β_ω");
    // The theorems' list beside them says it too, with λ_d, and keeps the rest of the list.
    panel.get_by_label_contains("❌ fails: (eq:DMP_gain_cond) λ_d =");
    panel.get_by_label_contains("(eq:Vd_soln)");
}

#[test]
fn a_broken_scene_picked_in_the_panel_shows_its_error_there() {
    // A scenes folder of our own: Experiment 1 (its assets linked beside it) and a broken copy.
    let dir = tempfile::tempdir().expect("temp dir");
    let scenes = dir.path().join("scenes");
    std::fs::create_dir_all(&scenes).expect("scenes folder");
    let shipped = std::fs::canonicalize("assets").expect("assets");
    std::os::unix::fs::symlink(shipped, dir.path().join("assets")).expect("link assets");
    let exp1 = std::fs::read_to_string(EXP1).expect("exp1.toml");
    std::fs::write(scenes.join("exp1.toml"), &exp1).expect("write");
    let broken = exp1.replacen("[robot]", "[robot]\nurdf_typo = 1", 1);
    std::fs::write(scenes.join("broken.toml"), broken).expect("write");
    let w = Workbench::start(&scenes.join("exp1.toml"), fastest()).expect("workbench");
    let mut panel = harness(&w);
    click(&mut panel, "scene");
    click(&mut panel, "broken.toml");
    let s = wait(&w, "the error", |s| s.error.is_some());
    assert_eq!(
        s.scene_file,
        scenes.join("exp1.toml"),
        "the running scene stays"
    );
    panel.run_steps(2);
    panel.get_by_label_contains("broken.toml:");
    panel.get_by_label_contains("urdf_typo");
}

/// A workbench at the fastest pace recording into `name` in `dir`.
fn recording(dir: &tempfile::TempDir, name: &str) -> (PathBuf, Workbench) {
    let file = dir.path().join(name);
    let sink = rerun::sink::FileSink::new(file.clone()).expect("file sink");
    let w = start(Options {
        sinks: vec![Arc::new(sink)],
        ..fastest()
    });
    (file, w)
}

/// Run `w` to `to` seconds, then rewind it to `back`.
fn run_then_rewind(w: &Workbench, to: f64, back: f64) -> Status {
    send(w, Command::RunUntil(to));
    wait(w, "ran on", |s| paused(s) && s.t >= to - 1e-6);
    send(w, Command::Rewind(back));
    wait(w, "rewound", |s| s.rewound.is_some())
}

#[test]
fn rewinding_to_14_9_s_and_changing_k_v_keeps_both_futures_in_the_recording() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (file, w) = recording(&dir, "branch.rrd");
    send(&w, Command::RunUntil(16.0));
    let at_16 = wait(&w, "ran to 16 s", |s| paused(s) && s.t >= 16.0 - 1e-6);
    let switch = at_16.last_switch.expect("Experiment 1 switched by 16 s");

    send(&w, Command::Rewind(20.0));
    let refused = wait(&w, "a rewind ahead refused", |s| s.error.is_some());
    assert!(
        refused
            .error
            .as_deref()
            .is_some_and(|e| e.contains("has only reached 16.000 s")),
        "{:?}",
        refused.error
    );
    assert!(
        (refused.t - at_16.t).abs() < 1e-9,
        "a refused rewind moves nothing"
    );

    send(&w, Command::Rewind(14.9));
    let rewound = wait(&w, "rewound", |s| s.rewound.is_some());
    assert!((rewound.t - 14.9).abs() < 1e-6, "at {} s", rewound.t);
    assert_eq!(rewound.state, RunState::Paused);
    assert!(rewound.t < at_16.t && rewound.steps < at_16.steps);
    assert_eq!(rewound.branch, None, "no branch before an action");
    assert!((switch.t - 14.9).abs() < 1e-6, "{switch:?}");
    assert_eq!(
        rewound.last_switch, None,
        "back before the switch step at 14.9 s"
    );

    send(&w, Command::Change(Change::Gain(Gain::KV, 12.0)));
    send(&w, Command::RunUntil(18.0));
    let on = wait(&w, "ran on to 18 s", |s| paused(s) && s.t >= 18.0 - 1e-6);
    let branch = on.branch.clone().expect("the change started a branch");
    assert_eq!((branch.index, branch.changes.len()), (1, 1), "{branch}");
    assert!((branch.t - 14.9).abs() < 1e-6, "{branch}");
    assert_eq!(branch.to_string(), "branch 1 from t = 14.900 s: k_v = 12");
    assert_eq!(on.rewound, None);
    assert_eq!(
        on.last_switch.map(|s| s.t),
        Some(switch.t),
        "the switch at 14.9 s again"
    );
    w.shutdown().expect("shutdown");

    let original = common::sim_times(&file, "signals/e_p");
    let branched = common::sim_times(&file, "signals/e_p/branches/1");
    let hz = 120.0;
    let step = |t: f64| (t * hz).round() as i64;
    // The original to 16 s (the replay to 14.9 s logs nothing); the branch from 14.9 s to 18 s.
    assert_eq!(original.len() as i64, step(16.0));
    assert_eq!(branched.len() as i64, step(18.0) - step(14.9));
    assert!(
        (branched[0] - 14.9).abs() < 1e-6,
        "the branch begins at {} s",
        branched[0]
    );
    let gains = common::sim_times(&file, "signals/ui/k_v/branches/1");
    assert_eq!(gains.len(), 1, "k_v's change is the branch's");
    assert!(!common::sim_times(&file, "events/branches").is_empty());
}

#[test]
fn the_panel_rewinds_to_the_viewer_s_cursor_and_names_the_branch_a_change_starts() {
    let w = start(fastest());
    let mut panel = harness(&w);
    send(&w, Command::RunUntil(16.0));
    wait(&w, "at 16 s", |s| s.t >= 16.0 && paused(s));
    panel.run_steps(2);
    panel.get_by_label_contains("rewind to the cursor (move it back first)");
    // The window hands the panel the cursor's time from the viewer's TimeUpdate events.
    panel.state_mut().set_cursor(Some(14.9));
    panel.run_steps(2);
    click(&mut panel, "rewind to the cursor (14.900 s)");
    let rewound = wait(&w, "rewound", |s| s.rewound.is_some());
    assert!((rewound.t - 14.9).abs() < 1e-6, "at {} s", rewound.t);
    panel.run_steps(2);
    panel.get_by_label_contains("at 14.900 s: the next action");
    send(&w, Command::Change(Change::Gain(Gain::KV, 12.0)));
    wait(&w, "branched", |s| s.branch.is_some());
    panel.run_steps(2);
    panel.get_by_label("branch 1 from t = 14.900 s: k_v = 12");
}

#[test]
fn running_on_after_a_rewind_without_a_change_is_a_branch_of_no_change() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (file, w) = recording(&dir, "replay.rrd");
    run_then_rewind(&w, 2.0, 1.0);
    send(&w, Command::RunUntil(1.5));
    let on = wait(&w, "ran on", |s| paused(s) && s.t >= 1.5 - 1e-6);
    let branch = on.branch.expect("time ran on from the rewind: a branch");
    assert_eq!(branch.to_string(), "branch 1 from t = 1.000 s: no change");
    w.shutdown().expect("shutdown");
    // The original's rows stay the original's: the replayed future went to the branch.
    assert_eq!(common::sim_times(&file, "signals/e_p").len(), 240);
    assert_eq!(common::sim_times(&file, "signals/e_p/branches/1").len(), 60);
}

#[test]
fn a_nudge_that_starts_a_branch_moves_the_marker_at_the_rewound_instant() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (file, w) = recording(&dir, "nudge.rrd");
    run_then_rewind(&w, 2.0, 1.0);
    let nudge = Change::NudgeMarker {
        dx: 0.01,
        dy: 0.0,
        yaw: 0.0,
    };
    send(&w, Command::Change(nudge));
    wait(&w, "branched", |s| s.branch.is_some());
    w.shutdown().expect("shutdown");
    // The workbench's marker is movable, so its pose goes out every step: 240 rows to 2 s,
    // then the nudge's, at the branch's first instant.
    let moved = common::sim_times(&file, "world/marker");
    assert_eq!(moved.len(), 241);
    let nudged = moved[240];
    assert!(
        (nudged - 1.0).abs() < 1e-6,
        "the nudge went out at {nudged} s; the branch began at 1 s"
    );
}
