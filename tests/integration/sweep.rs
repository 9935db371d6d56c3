//! `dmp-ibvs sweep`: deterministic for any number of jobs and any sharding, honest about the
//! baselines, and clear about bad sweep files.

use dmp_ibvs::summary::OutcomeKind;
use dmp_ibvs::sweep::Ending;
use std::path::{Path, PathBuf};
use std::process::Command;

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

/// A small sweep of Experiment 1's starts (projected features, 25 s) written into `dir`.
fn sweep_file(dir: &Path, controllers: &str, vary: &str) -> PathBuf {
    let scene = std::fs::canonicalize("scenes/exp1.toml").expect("exp1");
    let text = format!(
        "scene = \"{}\"\ncontrollers = [{controllers}]\nseed = 5\nruns = 4\nfeatures = \"projected\"\nduration = 25.0\nfailure_recordings = 1\n\n[vary]\n{vary}\n",
        scene.display()
    );
    let file = dir.join("sweep.toml");
    std::fs::write(&file, text).expect("sweep file");
    file
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> String {
    let output = binary()
        .arg("sweep")
        .arg(file)
        .arg("-o")
        .arg(out)
        .args(extra)
        .output()
        .expect("sweep");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    std::fs::read_to_string(out.join("runs.csv")).expect("runs.csv")
}

#[test]
fn a_sweep_gives_the_same_runs_with_one_or_two_jobs_and_its_shards_merge_to_it() {
    let dir = scratch("determinism");
    let file = sweep_file(
        dir.path(),
        "\"switched\"",
        "initial_q = [0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2]",
    );
    let one = sweep(&file, &dir.path().join("one"), &["--jobs", "1"]);
    let two = sweep(&file, &dir.path().join("two"), &["--jobs", "2"]);
    assert_eq!(one, two);
    assert_eq!(one.lines().count(), 5, "header + 4 runs:\n{one}");
    sweep(&file, &dir.path().join("shard0"), &["--shard", "0/2"]);
    sweep(&file, &dir.path().join("shard1"), &["--shard", "1/2"]);
    let output = binary()
        .arg("sweep-merge")
        .arg(dir.path().join("shard0"))
        .arg(dir.path().join("shard1"))
        .arg("-o")
        .arg(dir.path().join("merged"))
        .output()
        .expect("merge");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let merged = std::fs::read_to_string(dir.path().join("merged/runs.csv")).expect("merged");
    assert_eq!(merged, one);
    for name in [
        "summary.md",
        "success_switched_ibvs.svg",
        "paths.svg",
        "sweep.rrd",
        "paths.csv",
    ] {
        assert!(
            dir.path().join("merged").join(name).is_file(),
            "{name} missing"
        );
    }
}

#[test]
fn ibvs_alone_from_starts_without_the_marker_never_converges_and_says_why() {
    let dir = scratch("ibvs");
    let file = sweep_file(
        dir.path(),
        "\"ibvs\"",
        "initial_q = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]",
    );
    sweep(&file, &dir.path().join("out"), &[]);
    let summary = std::fs::read_to_string(dir.path().join("out/summary.md")).expect("summary");
    assert!(
        summary.contains("| ibvs | ibvs | 4 | 0 | 0 | 0.0 %"),
        "{summary}"
    );
    let (_, rows, _) = dmp_ibvs::sweep::read_rows(&dir.path().join("out")).expect("rows");
    assert_eq!(rows.len(), 4);
    for row in &rows {
        assert_eq!(row.ending, Ending::Ran(OutcomeKind::Halted), "{row:?}");
        assert_eq!(row.value, Some(0.0), "stopped at the first step: {row:?}");
    }
    assert!(
        dir.path()
            .join("out/failures/run0_ibvs_alone.rrd")
            .is_file()
    );
    // A second sweep into the same folder keeps only its own recordings.
    let file = sweep_file(
        dir.path(),
        "\"switched\", \"ibvs\"",
        "initial_q = [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]",
    );
    sweep(&file, &dir.path().join("out"), &["--runs", "1"]);
    let kept: Vec<String> = std::fs::read_dir(dir.path().join("out/failures"))
        .expect("failures")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        kept,
        ["run0_ibvs_alone.rrd"],
        "the switched run converges; only IBVS fails"
    );
}

#[test]
fn a_bad_sweep_file_names_its_file_key_and_line() {
    let dir = scratch("bad");
    let file = sweep_file(dir.path(), "\"switched\"", "k_p = [8.0, 3.0]");
    let output = binary()
        .arg("sweep")
        .arg(&file)
        .arg("-o")
        .arg(dir.path().join("out"))
        .output()
        .expect("sweep");
    assert!(!output.status.success());
    let message = String::from_utf8_lossy(&output.stderr);
    let line = std::fs::read_to_string(&file)
        .expect("sweep file")
        .lines()
        .position(|l| l.starts_with("k_p"))
        .map_or(0, |i| i + 1);
    assert!(
        message.contains(&format!("{}:{line}: key `vary.k_p`", file.display())),
        "{message}"
    );
}

#[test]
fn the_wilson_interval_brackets_the_rate() {
    let (low, high) = dmp_ibvs::sweep::wilson(23, 24);
    assert!(
        low < 23.0 / 24.0 && high > 23.0 / 24.0 && high <= 1.0,
        "[{low}, {high}]"
    );
    // Known value: 0 of 4 gives [0, 0.490].
    let (low, high) = dmp_ibvs::sweep::wilson(0, 4);
    assert!(
        low == 0.0 && (high - 0.4899).abs() < 1e-3,
        "[{low}, {high}]"
    );
}

/// Runs are independent draws: no run's varied values are another run's shifted by a few draws
/// (a sampler seeded with `seed ^ k·γ` had exactly that defect).
#[test]
fn runs_draw_unrelated_values() {
    let (spec, base) =
        dmp_ibvs::sweep::spec::load(Path::new("sweeps/exp1_starts.toml")).expect("sweep");
    let values: Vec<Vec<f64>> = (0..12).map(|k| spec.sample(&base, k).1.values).collect();
    for (a, first) in values.iter().enumerate() {
        for (b, second) in values.iter().enumerate().filter(|(b, _)| *b != a) {
            for shift in 1..4 {
                let shared = first[shift..]
                    .iter()
                    .zip(second)
                    .filter(|(x, y)| (*x - *y).abs() < 1e-12)
                    .count();
                assert!(
                    shared == 0,
                    "run {b} repeats run {a}'s draws shifted by {shift}"
                );
            }
        }
    }
}

/// Issue 29: a sweep over the servo laws runs each law stitched to the DMP and alone, and the
/// DMP alone once; each row is the run `Run` gives for that controller with `servo.law` set
/// as `run --set` sets it, and the summary and the paths figure have a row and a panel each.
#[test]
fn a_sweep_over_the_laws_runs_each_law_switched_and_alone_as_a_run_of_it_does() {
    use dmp_ibvs::scene::{self, KeyOverride};
    use dmp_ibvs_control::controller::Controller;
    let dir = scratch("laws");
    let file = sweep_file(dir.path(), "\"switched\", \"dmp\", \"ibvs\"", "");
    let text = std::fs::read_to_string(&file).expect("sweep file");
    let text = text.replace(
        "seed = 5",
        "laws = [\"ibvs\", \"pbvs\", \"2.5d\"]\nseed = 5",
    );
    std::fs::write(&file, text).expect("sweep file");
    let out = dir.path().join("out");
    sweep(&file, &out, &["--runs", "1"]);
    let (_, rows, _) = dmp_ibvs::sweep::read_rows(&out).expect("rows");
    let names: Vec<String> = rows.iter().map(|r| r.contender.slug()).collect();
    assert_eq!(
        names,
        [
            "switched_ibvs",
            "switched_pbvs",
            "switched_2.5d",
            "dmp_alone",
            "ibvs_alone",
            "pbvs_alone",
            "2.5d_alone"
        ]
    );
    // The same run outside the sweep: the scene with only the law set (a sweep without `vary`
    // runs the base scene; with projected features its vision seed does not matter).
    for row in &rows {
        let law = row.contender.law.map(|law| format!("servo.law={law}"));
        let set: Vec<KeyOverride> = [
            "features=\"projected\"".to_owned(),
            "duration=25.0".to_owned(),
        ]
        .into_iter()
        .chain(law)
        .map(|k| k.parse().expect("KEY=VALUE"))
        .collect();
        let scene = scene::load_with(Path::new("scenes/exp1.toml"), &set).expect("exp1");
        let alone = crate::common::run_observed(scene, row.contender.controller, &mut |_| {});
        let e_p = row.norms[3].expect("final ‖e_p‖");
        println!(
            "{}: final ‖e_p‖ {e_p:.3e}, outside the sweep {:.3e}",
            row.contender, alone.final_norms.e_p
        );
        assert!(
            (e_p - alone.final_norms.e_p).abs() <= 1e-12 * e_p.abs().max(1e-3),
            "{}: the sweep's final ‖e_p‖ {e_p} against {} outside it",
            row.contender,
            alone.final_norms.e_p
        );
        assert_eq!(row.switches, alone.switches.len(), "{}", row.contender);
        // Stitched, each law converges; alone, none can start blind.
        match row.contender.controller {
            Controller::Switched => assert!(row.converged(), "{}: {}", row.contender, row.reason),
            Controller::Ibvs => assert_eq!(row.ending, Ending::Ran(OutcomeKind::Halted)),
            Controller::Dmp => {}
        }
    }
    // The laws differ: PBVS and 2½D end elsewhere than IBVS.
    let e_p = |k: usize| rows[k].norms[3].expect("final ‖e_p‖");
    assert!(e_p(0) != e_p(1) && e_p(0) != e_p(2) && e_p(1) != e_p(2));
    let summary = std::fs::read_to_string(out.join("summary.md")).expect("summary");
    for line in [
        "| switched | pbvs | 1 | 0 | 1 | 100.0 %",
        "| ibvs | 2.5d | 1 | 0 | 0 | 0.0 %",
        "| dmp | — | 1 |",
        "- pbvs alone: 1 × stopped",
    ] {
        assert!(summary.contains(line), "{line} missing from\n{summary}");
    }
    let figure = std::fs::read_to_string(out.join("paths.svg")).expect("paths.svg");
    for row in &rows {
        let caption = format!(
            "{}: {} of 1 converged",
            row.contender,
            u8::from(row.converged())
        );
        assert!(
            figure.contains(&caption),
            "{caption} missing from paths.svg"
        );
    }
}
