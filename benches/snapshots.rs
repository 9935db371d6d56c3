//! What rewinding costs (issue 30): the heap one snapshot of Experiment 1's run holds at several
//! instants, the heap the workbench's snapshot history holds over the whole run (one a
//! simulated second, as `src/workbench/session.rs` keeps them), the time a snapshot takes, and
//! a rewind's replay. Bytes are counted by a global allocator that tallies what is live. Run:
//! `cargo bench --bench snapshots`.

use dmp_ibvs::run::{History, Run};
use dmp_ibvs_control::controller::Controller;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicIsize, Ordering};
use std::time::Instant;

/// The system allocator, counting the bytes live.
struct Counting;

static LIVE: AtomicIsize = AtomicIsize::new(0);

// SAFETY: every call is forwarded to the system allocator unchanged; the counter only adds.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.fetch_add(
            new_size as isize - layout.size() as isize,
            Ordering::Relaxed,
        );
        // SAFETY: as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn live() -> isize {
    LIVE.load(Ordering::Relaxed)
}

fn kib(bytes: isize) -> f64 {
    bytes as f64 / 1024.0
}

/// `steps` of `scene` with the workbench's history (a snapshot a simulated second, 128 kept),
/// and the wall time they took.
fn run_with_history(
    scene: &dmp_ibvs::scene::Scene,
    steps: u64,
) -> anyhow::Result<(Run, History, std::time::Duration)> {
    let mut run = Run::new(scene.clone(), Controller::Switched)?;
    let mut history = History::new(&run, scene.rates.control_hz.round() as u64, 128);
    let started = Instant::now();
    for _ in 0..steps {
        run.step(&mut [])?;
        history.stepped(&run);
    }
    Ok((run, history, started.elapsed()))
}

fn main() -> anyhow::Result<()> {
    let scene = dmp_ibvs::scene::load(Path::new("scenes/exp1.toml"))?;
    let hz = scene.rates.control_hz;
    let duration = scene.duration;
    let mut run = Run::new(scene.clone(), Controller::Switched)?;
    println!("Experiment 1 ({duration} s at {hz} Hz), one snapshot of the whole run:");
    for at in [0.0_f64, 1.0, 10.0, 20.0, 40.0] {
        while run.simulation().time() + 1e-9 < at.min(duration - 0.5 / hz) {
            run.step(&mut [])?;
        }
        let before = live();
        let started = Instant::now();
        let snapshot = run.snapshot();
        let took = started.elapsed();
        println!(
            "  at {:5.1} s: {:8.1} KiB, taken in {:6.1} µs",
            run.simulation().time(),
            kib(live() - before),
            took.as_secs_f64() * 1e6
        );
        drop(snapshot);
    }

    let mut plain = Run::new(scene.clone(), Controller::Switched)?;
    let steps = (duration * hz).round() as u64;
    let started = Instant::now();
    for _ in 0..steps {
        plain.step(&mut [])?;
    }
    let without_history = started.elapsed();
    drop(plain);

    let before = live();
    let (run, history, with_history) = run_with_history(&scene, steps)?;
    let held = live() - before;
    println!(
        "the workbench's history over the run: {} snapshots, {:.1} KiB with the run's own growth ({:.1} KiB per simulated second); the run took {:.3} s with it, {:.3} s without",
        history.len(),
        kib(held),
        kib(held) / duration,
        with_history.as_secs_f64(),
        without_history.as_secs_f64()
    );
    let before = live();
    drop(history);
    let history_bytes = before - live();
    println!(
        "  of which the snapshots: {:.1} KiB ({:.1} KiB per simulated second, {:.1} KiB each)",
        kib(history_bytes),
        kib(history_bytes) / duration,
        kib(history_bytes) / (duration + 1.0)
    );

    drop(run);
    let (mut run, mut history, ran) = run_with_history(&scene, steps)?;
    let mut worst = 0.0_f64;
    for target in [30.5, 14.9, 5.99, 1.0] {
        let started = Instant::now();
        let rewound = history.rewind(&mut run, target)?;
        let took = started.elapsed().as_secs_f64();
        worst = worst.max(took);
        println!(
            "rewind to {target} s: replayed {} steps from {:.3} s in {:.1} ms",
            rewound.replayed,
            rewound.from,
            took * 1e3
        );
    }
    println!(
        "the 40 s run took {:.3} s; the slowest rewind {:.1} ms",
        ran.as_secs_f64(),
        worst * 1e3
    );
    Ok(())
}
