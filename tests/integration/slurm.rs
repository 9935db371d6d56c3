//! The shipped Slurm job array, `docs/cluster/slurm_sweep.sh`, submitted to a real one-node Slurm
//! (Debian's slurm-wlm and munge, brought up by `tests/slurm/cluster.sh` in a network namespace
//! that has only its loopback): its shards, merged by the dependent job its header shows, give the
//! unsharded sweep's `runs.csv`. Without root or the packages it skips with what to install,
//! unless `make test` (as root, where it installed them) asks for it.

use crate::common::Watched;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const INSTALL: &str = "it needs root (its daemons run in a network namespace of their own) and Debian's slurm-wlm, munge and iproute2: run `make test` as root, whose `slurm-deps` step installs them";

/// Set to 1 by `make test` run as root, which installs what the test needs: then a missing
/// piece fails the test instead of skipping it.
const REQUIRED: &str = "DMP_IBVS_SLURM_REQUIRED";

/// Why this machine cannot run the cluster, if it cannot.
fn unavailable() -> Option<String> {
    let uid = Command::new("id").arg("-u").output().expect("id -u");
    if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
        return Some("not running as root".into());
    }
    let missing = Command::new("sh")
        .args(["-c", "for t in munged slurmctld slurmd sbatch sinfo ip; do command -v $t >/dev/null || echo $t; done"])
        .output()
        .expect("sh");
    let missing = String::from_utf8_lossy(&missing.stdout)
        .trim()
        .replace('\n', ", ");
    (!missing.is_empty()).then(|| format!("{missing} not found"))
}

/// The cluster of `tests/slurm/cluster.sh start DIR`; dropping it runs `stop DIR` (jobs cancelled,
/// exactly the daemons it started stopped), also when the test fails.
struct Cluster {
    script: PathBuf,
    dir: PathBuf,
    stopped: bool,
}

impl Cluster {
    fn start(dir: &Path) -> Self {
        // The guard exists before the daemons do, so that a failed start is cleaned up too.
        let cluster = Self {
            script: std::fs::canonicalize("tests/slurm/cluster.sh").expect("cluster.sh"),
            dir: dir.to_owned(),
            stopped: false,
        };
        let output = Command::new(&cluster.script)
            .arg("start")
            .arg(dir)
            .output()
            .expect("cluster.sh start");
        assert!(
            output.status.success(),
            "cluster.sh start {}:\n{}{}",
            dir.display(),
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
        cluster
    }

    /// A command run inside the cluster's network namespace with its SLURM_CONF.
    fn command(&self, program: &str) -> Command {
        let mut command = Command::new(&self.script);
        command.arg("run").arg(&self.dir).arg(program);
        command
    }

    fn stop(&mut self) {
        if !std::mem::replace(&mut self.stopped, true) {
            let status = Command::new(&self.script)
                .arg("stop")
                .arg(&self.dir)
                .status();
            assert!(
                matches!(status, Ok(s) if s.success()) || std::thread::panicking(),
                "cluster.sh stop {}: {status:?}",
                self.dir.display()
            );
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        self.stop();
    }
}

/// `command` to its end within `timeout` (killed and the test failed past it); its standard output.
fn bounded(command: &mut Command, what: &str, timeout: Duration) -> String {
    let (status, stdout, stderr) = Watched::spawn(command).finish(timeout);
    assert!(status.success(), "{what}: {status}\n{stdout}\n{stderr}");
    stdout
}

#[test]
fn the_shipped_job_array_on_a_one_node_slurm_merges_to_the_unsharded_sweep() {
    let whole = Instant::now();
    // Readable by the daemons as a plain `mkdir` folder is (a tempdir is 0700 by default).
    let scratch = tempfile::Builder::new()
        .prefix("dmp-ibvs-slurm-")
        .permissions(std::os::unix::fs::PermissionsExt::from_mode(0o755))
        .tempdir()
        .expect("scratch dir");
    let dir = scratch.path();
    let binary = env!("CARGO_BIN_EXE_dmp-ibvs");
    let job = std::fs::canonicalize("docs/cluster/slurm_sweep.sh").expect("job script");
    let scene = std::fs::canonicalize("scenes/exp1.toml").expect("exp1");
    // Eight short runs of Experiment 1's starts, projected features: seconds, not minutes.
    let sweep = dir.join("sweep.toml");
    std::fs::write(
        &sweep,
        format!(
            "scene = \"{}\"\ncontrollers = [\"switched\"]\nseed = 5\nruns = 8\nfeatures = \"projected\"\nduration = 25.0\nfailure_recordings = 1\n\n[vary]\ninitial_q = [0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2]\n",
            scene.display()
        ),
    )
    .expect("sweep file");
    let out = dir.join("out");

    if let Some(why) = unavailable() {
        let required = std::env::var(REQUIRED).is_ok_and(|v| v == "1");
        assert!(!required, "{why}: {INSTALL}");
        eprintln!("skipped: {why}; {INSTALL}");
        return;
    }
    let started = Instant::now();
    let mut cluster = Cluster::start(&dir.join("cluster"));
    let start_time = started.elapsed();

    // The script as shipped, its #SBATCH lines included; only --cpus-per-task is lowered to fit
    // this 2-core node (4 would never be scheduled), and DMP_IBVS points it at this build. Then the
    // merge as the script's header shows it, a job that depends on the array, submitted at once
    // (as a user would) and waited for; it is cancelled if a task fails (--kill-on-invalid-dep).
    let submitted = Instant::now();
    let id = bounded(
        cluster
            .command("sbatch")
            .args(["--parsable", "--cpus-per-task=1", "--array=0-3"])
            .arg(&job)
            .arg(&sweep)
            .arg(&out)
            .env("DMP_IBVS", binary)
            .current_dir(dir),
        "sbatch --array=0-3 slurm_sweep.sh",
        Duration::from_secs(30),
    );
    let id = id
        .lines()
        .last()
        .unwrap_or("")
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_owned();
    assert!(
        id.parse::<u64>().is_ok(),
        "sbatch --parsable printed `{id}`"
    );
    let task_log = |task: usize| dir.join(format!("slurm-{id}_{task}.log"));
    let (status, stdout, stderr) = Watched::spawn(
        cluster
            .command("sbatch")
            .arg("--wait")
            .arg(format!("--dependency=afterok:{id}"))
            .arg("--kill-on-invalid-dep=yes")
            .arg("--output=merge.log")
            .arg("--wrap")
            .arg(format!(
                "{binary} sweep-merge {0}/shard* -o {0}/merged",
                out.display()
            ))
            .current_dir(dir),
    )
    .finish(Duration::from_secs(240));
    let jobs_time = submitted.elapsed();
    // A merge job cancelled for its dependency still ends sbatch --wait with status 0.
    if !status.success() || !out.join("merged/runs.csv").is_file() {
        let logs: String = (0..4)
            .map(|task| {
                let text = std::fs::read_to_string(task_log(task)).unwrap_or_default();
                format!("--- task {task}:\n{text}\n")
            })
            .collect();
        let merge = std::fs::read_to_string(dir.join("merge.log")).unwrap_or_default();
        panic!(
            "the merge job after array {id} ({status}) wrote no merged/runs.csv\n{stdout}\n{stderr}\n{logs}--- merge:\n{merge}"
        );
    }
    for task in 0..4 {
        let text = std::fs::read_to_string(task_log(task)).unwrap_or_else(|e| {
            panic!("{} (the script's --output): {e}", task_log(task).display())
        });
        assert!(text.contains("wrote"), "task {task}'s log:\n{text}");
        let shard = std::fs::read_to_string(out.join(format!("shard{task}/runs.csv")))
            .unwrap_or_else(|e| panic!("shard{task}/runs.csv: {e}\ntask {task}'s log:\n{text}"));
        assert_eq!(
            shard.lines().count(),
            3,
            "header + runs {task} and {}:\n{shard}",
            task + 4
        );
    }
    let stopping = Instant::now();
    cluster.stop();
    let stop_time = stopping.elapsed();

    let unsharded = Command::new(binary)
        .arg("sweep")
        .arg(&sweep)
        .arg("-o")
        .arg(dir.join("unsharded"))
        .output()
        .expect("sweep");
    assert!(
        unsharded.status.success(),
        "{}",
        String::from_utf8_lossy(&unsharded.stderr)
    );
    let expected = std::fs::read_to_string(dir.join("unsharded/runs.csv")).expect("runs.csv");
    let merged = std::fs::read_to_string(out.join("merged/runs.csv")).unwrap_or_else(|e| {
        let log = std::fs::read_to_string(dir.join("merge.log")).unwrap_or_default();
        panic!("merged/runs.csv: {e}\nmerge.log:\n{log}")
    });
    assert_eq!(expected.lines().count(), 9, "header + 8 runs:\n{expected}");
    assert_eq!(
        merged, expected,
        "the merged shards differ from the unsharded sweep"
    );
    eprintln!(
        "slurm: cluster start {:.1} s, array of 4 and merge job (submitted to merged) {:.1} s, \
         stop {:.1} s, whole test {:.1} s",
        start_time.as_secs_f64(),
        jobs_time.as_secs_f64(),
        stop_time.as_secs_f64(),
        whole.elapsed().as_secs_f64()
    );
}
