//! Which of a run's threads wake the control loop: the SDK's are batch threads, the loop is not.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Linux's `SCHED_OTHER` and `SCHED_BATCH`, as `/proc/PID/task/TID/stat` gives them.
const SCHED_OTHER: u32 = 0;
const SCHED_BATCH: u32 = 3;

/// Each thread of process `pid`: its id, name and scheduling policy.
fn threads(pid: u32) -> Vec<(u32, String, u32)> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    tasks
        .filter_map(|task| {
            let tid: u32 = task.ok()?.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/stat")).ok()?;
            // "tid (name) state …": the name may hold spaces, so the fields start after its ')'.
            let (head, rest) = stat.rsplit_once(')')?;
            let name = head.split_once('(')?.1.to_owned();
            // After the name, field 3 (state) is the first; the policy is field 41.
            let policy = rest.split_whitespace().nth(41 - 3)?.parse().ok()?;
            Some((tid, name, policy))
        })
        .collect()
}

/// The run, stopped when the test ends, passed or failed.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        self.0.kill().ok();
        self.0.wait().ok();
    }
}

#[test]
fn the_sdks_threads_run_as_batch_threads_beside_a_normal_control_loop() {
    let scratch = tempfile::tempdir().expect("scratch");
    let run = Running(
        Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
            .args(["run", "scenes/exp1.toml", "--save"])
            .arg(scratch.path().join("run.rrd"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("dmp-ibvs run"),
    );
    let pid = run.0.id();
    let sdk = ["file_writer", "RecordingStream", "ChunkBatcher::c"];
    let started = Instant::now();
    // While the sinks open, the main thread is a batch thread too; it is a normal one again
    // once they are open and the loop runs.
    let seen = loop {
        let seen = threads(pid);
        let named = |n: &str| seen.iter().any(|(_, name, _)| name.starts_with(n));
        let main_is_normal = seen
            .iter()
            .any(|(tid, _, policy)| *tid == pid && *policy == SCHED_OTHER);
        if sdk.iter().all(|n| named(n)) && main_is_normal {
            break seen;
        }
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "the SDK's threads beside a normal main thread never showed: {seen:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    for (tid, name, policy) in &seen {
        if sdk.iter().any(|n| name.starts_with(n)) {
            assert_eq!(*policy, SCHED_BATCH, "{name} ({tid}): {seen:?}");
        }
    }
}
