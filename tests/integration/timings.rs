//! Where a run's wall time went, as `dmp-ibvs run` prints it per camera frame.

use crate::common;

use dmp_ibvs::run::Run;
use dmp_ibvs::scene::FeatureSource;
use dmp_ibvs_control::controller::Controller;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

#[test]
fn the_control_time_is_the_steps_wall_time_less_the_stages_and_the_taps() {
    let mut scene = common::load("exp1");
    scene.features = FeatureSource::Projected;
    let steps = 120;
    let duration = steps as f64 / scene.rates.control_hz;
    // A tap that takes 2 ms a step: the taps' time, which the control time must leave out.
    let tap_time = Duration::from_millis(2);
    let mut slow_tap = |_: &dmp_ibvs::closed_loop::StepRecord| std::thread::sleep(tap_time);
    let run = Run::new(scene, Controller::Switched).expect("run");
    let started = Instant::now();
    let ended = run
        .run(duration, &AtomicBool::new(false), &mut [&mut slow_tap])
        .expect("ran");
    let wall = started.elapsed();
    let (stages, taps) = (&ended.timings, &ended.taps);
    assert!(taps.logging >= tap_time * steps, "{taps:?}");
    let timed = stages.vision.render + stages.vision.detect + stages.physics + taps.theory;
    let left = wall.saturating_sub(timed + taps.logging);
    assert!(ended.control > Duration::ZERO, "{ended:?}");
    assert!(ended.control <= left, "{:?} > {left:?}", ended.control);
}
