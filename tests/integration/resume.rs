//! A sweep killed with SIGKILL at any point and resumed with `--resume` gives the same outputs
//! as one that was never killed (issue 20), and `sweep-merge` refuses shards of another sweep.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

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

/// An 8-run sweep of Experiment 1's starts, projected features, 20 s runs, two controllers.
fn sweep_file(dir: &Path, seed: u64) -> PathBuf {
    let scene = std::fs::canonicalize("scenes/exp1.toml").expect("exp1");
    let file = dir.join("sweep.toml");
    let text = format!(
        "scene = \"{}\"\ncontrollers = [\"switched\", \"dmp\"]\nseed = {seed}\nruns = 8\nfeatures = \"projected\"\nduration = 20.0\nfailure_recordings = 0\n\n[vary]\ninitial_q = [0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2]\n",
        scene.display()
    );
    std::fs::write(&file, text).expect("sweep file");
    file
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    binary()
        .arg("sweep")
        .arg(file)
        .arg("-o")
        .arg(out)
        .args(["--jobs", "1"])
        .args(extra)
        .output()
        .expect("the binary")
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn a_killed_sweep_resumed_gives_the_same_outputs_as_one_never_killed() {
    let dir = scratch("kill");
    let file = sweep_file(dir.path(), 5);
    let whole = dir.path().join("whole");
    let started = Instant::now();
    let output = sweep(&file, &whole, &[]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let duration = started.elapsed();
    // Kill points spread over the sweep's own duration, three from each of two seeds.
    let points = [3, 17].into_iter().flat_map(|seed| {
        let mut rng = dmp_ibvs_control::rng::Rng::new(seed);
        (0..3).map(move |_| 0.1 + 0.8 * rng.uniform())
    });
    for (attempt, point) in points.enumerate() {
        let out = dir.path().join(format!("killed{attempt}"));
        let mut child = binary()
            .arg("sweep")
            .arg(&file)
            .arg("-o")
            .arg(&out)
            .args(["--jobs", "1"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        std::thread::sleep(duration.mul_f64(point));
        // SIGKILL: nothing of the process runs after it.
        child.kill().expect("SIGKILL");
        child.wait().expect("wait");
        let journal = std::fs::read_to_string(out.join("journal.csv")).unwrap_or_default();
        let killed_after = journal.matches("\nE,").count();
        println!("attempt {attempt}: killed after {killed_after} of 8 runs");
        let resumed = sweep(&file, &out, &["--resume"]);
        assert!(
            resumed.status.success(),
            "resume after {killed_after} runs: {}",
            String::from_utf8_lossy(&resumed.stderr)
        );
        for name in ["runs.csv", "paths.csv", "summary.md"] {
            assert_eq!(
                read(&whole, name),
                read(&out, name),
                "{name} after a kill at {killed_after} finished runs"
            );
        }
        let ran = String::from_utf8_lossy(&resumed.stdout)
            .lines()
            .rfind(|l| l.contains(" runs, "))
            .map(str::to_owned)
            .unwrap_or_default();
        let expected = format!("{}/{} runs", 8 - killed_after, 8 - killed_after);
        assert!(
            killed_after == 8 || ran.starts_with(&expected),
            "the resume runs only the {} runs left: `{ran}`",
            8 - killed_after
        );
    }
}

#[test]
fn a_journal_torn_in_its_last_run_loses_only_that_run() {
    let dir = scratch("torn");
    let file = sweep_file(dir.path(), 5);
    let whole = dir.path().join("whole");
    assert!(sweep(&file, &whole, &[]).status.success());
    let journal = read(&whole, "journal.csv");
    // Cut inside the fourth run's block.
    let ends: Vec<usize> = journal.match_indices("\nE,").map(|(i, _)| i).collect();
    let torn = dir.path().join("torn");
    std::fs::create_dir_all(&torn).expect("dir");
    std::fs::copy(whole.join("sweep.json"), torn.join("sweep.json")).expect("identity");
    std::fs::write(torn.join("journal.csv"), &journal[..ends[2] + 40]).expect("torn journal");
    let resumed = sweep(&file, &torn, &["--resume"]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert_eq!(read(&whole, "runs.csv"), read(&torn, "runs.csv"));
}

#[test]
fn resume_and_merge_refuse_another_sweep() {
    let dir = scratch("other");
    for sub in ["a", "b"] {
        std::fs::create_dir_all(dir.path().join(sub)).expect("dir");
    }
    let (five, six) = (
        sweep_file(&dir.path().join("a"), 5),
        sweep_file(&dir.path().join("b"), 6),
    );
    let out = dir.path().join("out");
    assert!(sweep(&five, &out, &["--runs", "2"]).status.success());
    let refused = sweep(&six, &out, &["--runs", "2", "--resume"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        stderr.contains("another sweep") && stderr.contains("sweep file contents"),
        "{stderr}"
    );

    let (shard0, shard1) = (dir.path().join("s0"), dir.path().join("s1"));
    assert!(
        sweep(&five, &shard0, &["--runs", "2", "--shard", "0/2"])
            .status
            .success()
    );
    assert!(
        sweep(&six, &shard1, &["--runs", "2", "--shard", "1/2"])
            .status
            .success()
    );
    let merged = binary()
        .arg("sweep-merge")
        .args([&shard0, &shard1])
        .arg("-o")
        .arg(dir.path().join("merged"))
        .output()
        .expect("the binary");
    let stderr = String::from_utf8_lossy(&merged.stderr);
    assert!(!merged.status.success(), "merged shards of two sweeps");
    assert!(
        stderr.contains("another sweep") && stderr.contains("sweep file contents"),
        "{stderr}"
    );
}
