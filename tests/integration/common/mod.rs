//! What the closed-loop tests share: load a scene, run it headless, watch every step.

use dmp_ibvs::closed_loop::{Controller, Simulation, StepRecord};
use dmp_ibvs::scene::{self, Scene};
use dmp_ibvs::summary::Summary;
use dmp_ibvs::telemetry::{Sinks, Telemetry};
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// `scenes/NAME.toml`.
pub fn load(name: &str) -> Scene {
    scene::load(Path::new(&format!("scenes/{name}.toml"))).expect("scene")
}

/// Run a scene for its duration with `controller`, handing every step to `observe`.
pub fn run_observed(
    scene: Scene,
    controller: Controller,
    observe: &mut dyn FnMut(&StepRecord),
) -> Summary {
    let duration = scene.duration;
    let mut sim = Simulation::new(scene).expect("simulation");
    sim.controller = controller;
    let mut telemetry = Telemetry::open("test", &Sinks::default()).expect("telemetry");
    dmp_ibvs::run::run_observed(
        &mut sim,
        duration,
        &mut telemetry,
        &AtomicBool::new(false),
        observe,
    )
    .expect("run")
}

/// Run the switched system on a scene.
pub fn run(scene: Scene) -> Summary {
    run_observed(scene, Controller::Switched, &mut |_| {})
}

/// Largest distance, px, between the corners of an accepted detection (the features the
/// controller gets from a rendered frame) and the projection of the marker corners.
pub fn accepted_detection_error(r: &StepRecord) -> Option<f64> {
    let frame = r.camera_frame.as_ref()?;
    let m = r.frame.as_ref().filter(|m| m.is_complete())?;
    Some(
        m.pixels
            .iter()
            .zip(&frame.projected.pixels)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max),
    )
}

/// [`run_observed`], asserting that every accepted detection lies within 1 px of the
/// projection of the marker corners (issue 7: no bad frame reaches the supervisor or IBVS).
pub fn run_trusting(scene: Scene, controller: Controller) -> Summary {
    let name = scene.name.clone();
    let (mut worst, mut accepted) = (0.0_f64, 0_u64);
    let summary = run_observed(scene, controller, &mut |r| {
        if let Some(error) = accepted_detection_error(r) {
            worst = worst.max(error);
            accepted += 1;
        }
    });
    assert!(
        worst <= 1.0,
        "{name}: an accepted detection lies {worst:.2} px from the projection ({accepted} accepted)"
    );
    summary
}

/// Every entity path of a recording (without the leading `/`) and how many rows it holds.
pub fn rows_per_entity(file: &Path) -> std::collections::BTreeMap<String, usize> {
    use rerun::external::re_log_encoding::DecoderApp;
    let reader = std::io::BufReader::new(std::fs::File::open(file).expect("open rrd"));
    let mut rows = std::collections::BTreeMap::new();
    for message in DecoderApp::decode_lazy(reader) {
        if let rerun::log::LogMsg::ArrowMsg(_, arrow) = message.expect("decodable message") {
            let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).expect("chunk");
            let path = chunk.entity_path().to_string();
            *rows
                .entry(path.trim_start_matches('/').to_owned())
                .or_default() += chunk.num_rows();
        }
    }
    rows
}
