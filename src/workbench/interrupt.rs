//! Ctrl-C while a window shows the workbench: the window is asked to close, and when it does not
//! (a minimised window is not redrawn, so it never reads the request), the run is finished from
//! here and the caller ends the process.

use super::{Command, Handle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How often the watcher looks at its flags.
const POLL: Duration = Duration::from_millis(20);

/// What became of the watch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interrupt {
    /// The window closed (by itself, or when asked after Ctrl-C): its own ending finishes the
    /// run.
    Closed,
    /// Ctrl-C, and the window did not close within the grace period: Quit was sent to the
    /// simulation thread, and it finished the run's summary and recording in time (`true`) or
    /// not (`false`). The caller ends the process.
    Forced {
        /// Whether the thread finished within the timeout.
        finished: bool,
    },
}

/// Watch `stop` (raised by Ctrl-C) until `closed` (raised once the window is gone). On `stop`,
/// call `close` (it asks the window to close and to redraw, so that it reads the request) every
/// poll for `grace`; if the window is still there then, send Quit and wait up to
/// `finish_timeout` for the thread to finish the recording.
pub fn watch_stop(
    stop: &AtomicBool,
    closed: &AtomicBool,
    workbench: &Handle,
    close: &dyn Fn(),
    grace: Duration,
    finish_timeout: Duration,
) -> Interrupt {
    while !stop.load(Ordering::Relaxed) {
        if closed.load(Ordering::Acquire) {
            return Interrupt::Closed;
        }
        std::thread::sleep(POLL);
    }
    let asked = Instant::now();
    while asked.elapsed() < grace {
        if closed.load(Ordering::Acquire) {
            return Interrupt::Closed;
        }
        close();
        std::thread::sleep(POLL);
    }
    if closed.load(Ordering::Acquire) {
        return Interrupt::Closed;
    }
    // The thread may have ended by itself; then it has nothing left to finish.
    let _ended = workbench.send(Command::Quit);
    let deadline = Instant::now() + finish_timeout;
    while !workbench.finished() && Instant::now() < deadline {
        std::thread::sleep(POLL);
    }
    Interrupt::Forced {
        finished: workbench.finished(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::workbench::{Options, Speed, Workbench};
    use std::path::Path;
    use std::sync::atomic::AtomicUsize;

    const GRACE: Duration = Duration::from_millis(200);
    const FINISH: Duration = Duration::from_secs(30);

    fn running() -> Workbench {
        let options = Options {
            run: true,
            speed: Speed::Fastest,
            ..Options::default()
        };
        Workbench::start(Path::new("scenes/exp1.toml"), options).expect("workbench")
    }

    #[test]
    fn a_window_that_never_closes_gets_its_run_finished_and_is_forced() {
        let workbench = running();
        let (stop, closed) = (AtomicBool::new(true), AtomicBool::new(false));
        let asked = AtomicUsize::new(0);
        // A minimised window: asked to close, it never does.
        let close = || {
            asked.fetch_add(1, Ordering::Relaxed);
        };
        let started = Instant::now();
        let outcome = watch_stop(&stop, &closed, &workbench.handle(), &close, GRACE, FINISH);
        assert_eq!(outcome, Interrupt::Forced { finished: true });
        assert!(started.elapsed() >= GRACE, "it waited the grace period");
        assert!(
            asked.load(Ordering::Relaxed) > 1,
            "it kept asking the window"
        );
        let handle = workbench.handle();
        assert!(handle.finished(), "the thread finished the recording");
        assert!(handle.send(Command::Run).is_err(), "the thread has ended");
    }

    #[test]
    fn a_window_that_closes_when_asked_ends_the_watch_and_the_run_goes_on() {
        let workbench = running();
        let (stop, closed) = (AtomicBool::new(true), AtomicBool::new(false));
        let close = || closed.store(true, Ordering::Release);
        let outcome = watch_stop(&stop, &closed, &workbench.handle(), &close, GRACE, FINISH);
        assert_eq!(outcome, Interrupt::Closed);
        assert!(
            workbench.send(Command::Pause).is_ok(),
            "no Quit: the window's own ending finishes the run"
        );
    }

    #[test]
    fn without_ctrl_c_the_watch_ends_with_the_window() {
        let workbench = running();
        let (stop, closed) = (AtomicBool::new(false), AtomicBool::new(true));
        let asked = AtomicUsize::new(0);
        let close = || {
            asked.fetch_add(1, Ordering::Relaxed);
        };
        let outcome = watch_stop(&stop, &closed, &workbench.handle(), &close, GRACE, FINISH);
        assert_eq!(outcome, Interrupt::Closed);
        assert_eq!(
            asked.load(Ordering::Relaxed),
            0,
            "no Ctrl-C, no request to close"
        );
    }
}
