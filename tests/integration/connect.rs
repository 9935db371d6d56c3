//! `--connect`: a run streamed to a real Rerun receiver (the pip viewer's `rerun --save`,
//! listening for the SDK on loopback, where the chunks go uncompressed) reaches it whole.

use crate::common;
use std::net::TcpStream;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The receiver, stopped (its whole process group: `rerun` is pip's wrapper around the viewer
/// binary) when the test ends, passed or failed.
struct Receiver(Child);

impl Receiver {
    fn stop(&mut self) {
        let group = format!("-{}", self.0.id());
        Command::new("kill")
            .args(["-TERM", "--", &group])
            .status()
            .ok();
        self.0.wait().ok();
    }
}

impl Drop for Receiver {
    fn drop(&mut self) {
        self.stop();
    }
}

#[test]
fn a_run_watched_over_connect_reaches_a_real_receiver_with_every_row_its_file_has() {
    let scratch = tempfile::tempdir().expect("scratch");
    let (received, saved) = (
        scratch.path().join("received.rrd"),
        scratch.path().join("saved.rrd"),
    );
    let port = common::free_port();
    let mut receiver = Receiver(
        Command::new("rerun")
            .arg("--save")
            .arg(&received)
            .args(["--port", &port.to_string()])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .expect("`rerun` on PATH (make viewer installs it)"),
    );
    let started = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the receiver never listened"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let output = Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
        .args(["run", "scenes/exp1.toml", "--duration", "1", "--save"])
        .arg(&saved)
        .arg("--connect")
        .arg(format!("rerun+http://127.0.0.1:{port}/proxy"))
        .output()
        .expect("dmp-ibvs run");
    let stderr = String::from_utf8_lossy(&output.stderr);
    // One second is the blind approach: the run ends far from the goal, as it should.
    assert!(stderr.contains("did not converge"), "{stderr}");
    // The run flushed its stream before it exited; the receiver writes what it got.
    let mut last = (0, Instant::now());
    while last.1.elapsed() < Duration::from_secs(2) {
        let size = std::fs::metadata(&received).map(|m| m.len()).unwrap_or(0);
        if size != last.0 {
            last = (size, Instant::now());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    receiver.stop();
    let (got, kept) = (
        common::step_rows_per_entity(&received),
        common::step_rows_per_entity(&saved),
    );
    // 120 control steps in one second at 120 Hz.
    assert_eq!(kept.get("signals/e_p"), Some(&120), "{kept:?}");
    assert_eq!(got, kept);
}
