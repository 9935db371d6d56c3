//! The SDK's threads as background work beside the control loop.
//!
//! A recording stream runs its own threads: the chunk batcher, the forwarding thread, a file
//! writer, a gRPC client. Each wakes at every message it is handed (a row logged, a column
//! sent). On one core, a thread that wakes takes the core from the loop at once, and a run of
//! Experiment 1 switched 13 000 times against its own threads. Linux's `SCHED_BATCH` policy keeps
//! a thread's fair share of the core but not that preemption: a woken batch thread waits for the
//! scheduler's next tick, or for the loop to wait, and then drains what is queued in one go. A
//! thread takes its policy from the thread that spawns it, so the stream and its sinks are opened
//! under [`spawning_background_threads`].

/// Run `open` with the calling thread under `SCHED_BATCH`, so that every thread it spawns is a
/// batch thread, and give the calling thread its own policy back afterwards. Elsewhere than on
/// Linux, or when the policy cannot be changed, `open` runs as it is.
pub fn spawning_background_threads<T>(open: impl FnOnce() -> T) -> T {
    let restore = batch::enter();
    let opened = open();
    if let Some(previous) = restore {
        batch::leave(previous);
    }
    opened
}

#[cfg(target_os = "linux")]
mod batch {
    /// The calling thread's policy and priority, to be given back.
    pub struct Previous {
        policy: libc::c_int,
        param: libc::sched_param,
    }

    /// Put the calling thread under `SCHED_BATCH`; what it had before, if the change took.
    pub fn enter() -> Option<Previous> {
        // SAFETY: the calls read and set the calling thread's (pid 0) policy through pointers to
        // a live local `sched_param`.
        unsafe {
            let policy = libc::sched_getscheduler(0);
            let mut param = std::mem::zeroed::<libc::sched_param>();
            if policy < 0 || libc::sched_getparam(0, &mut param) != 0 {
                return None;
            }
            let batch = libc::sched_param { sched_priority: 0 };
            (libc::sched_setscheduler(0, libc::SCHED_BATCH, &batch) == 0)
                .then_some(Previous { policy, param })
        }
    }

    /// Give the calling thread its policy back; say so if it cannot be (a real-time policy the
    /// process has since lost the right to), since the loop then runs as a batch thread.
    pub fn leave(previous: Previous) {
        // SAFETY: as in `enter`, on the calling thread with a live `sched_param`.
        let restored = unsafe { libc::sched_setscheduler(0, previous.policy, &previous.param) };
        if restored != 0 {
            eprintln!(
                "warning: the control loop's thread could not get its scheduling policy ({}) \
                 back after the telemetry opened: {}",
                previous.policy,
                std::io::Error::last_os_error()
            );
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod batch {
    /// Nothing to give back.
    pub struct Previous;

    /// No batch policy here.
    pub fn enter() -> Option<Previous> {
        None
    }

    /// Nothing to do.
    pub fn leave(_: Previous) {}
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// The calling thread's scheduling policy.
    fn policy() -> libc::c_int {
        // SAFETY: reads the calling thread's policy.
        unsafe { libc::sched_getscheduler(0) }
    }

    #[test]
    fn threads_spawned_while_opening_are_batch_threads_and_the_caller_keeps_its_policy() {
        let before = policy();
        assert_ne!(
            before,
            libc::SCHED_BATCH,
            "the test thread starts as a normal one"
        );
        let (inside, spawned) = spawning_background_threads(|| {
            let spawned = std::thread::spawn(policy).join().expect("thread");
            (policy(), spawned)
        });
        assert_eq!(spawned, libc::SCHED_BATCH);
        assert_eq!(inside, libc::SCHED_BATCH);
        assert_eq!(policy(), before);
        let later = std::thread::spawn(policy).join().expect("thread");
        assert_eq!(later, before, "a thread spawned afterwards is a normal one");
    }
}
