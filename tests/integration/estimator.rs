//! ė̂_i's Kalman filter set from what the detector measures: its measurement noise is the
//! detector's corner noise over Experiment 1, measured here against the projection of the
//! marker corners.

use crate::common;

use dmp_ibvs::closed_loop::Controller;
use dmp_ibvs::scene::IbvsSpec;

/// RMS over Experiment 1's accepted frames of each corner coordinate's error, detected minus
/// projected, px (the noise the Kalman filter's `R` stands for).
fn detector_noise_px() -> (f64, usize) {
    let (mut squared, mut frames) = (0.0, 0);
    common::run_observed(common::load("exp1"), Controller::Switched, &mut |r| {
        let (Some(camera), Some(m)) = (&r.camera_frame, r.frame.as_ref()) else {
            return;
        };
        if !m.is_complete() || r.rejection.is_some() {
            return;
        }
        frames += 1;
        for (a, b) in m.pixels.iter().zip(&camera.projected.pixels) {
            squared += (a - b).norm_squared();
        }
    });
    ((squared / (8 * frames.max(1)) as f64).sqrt(), frames)
}

/// The default `ibvs.kalman_measurement_px` should lie within 2× of the detector's measured
/// noise. Measured 0.132 px per coordinate over Experiment 1's 753 accepted frames: the default
/// 3 px is 23× too much, which leaves ė̂_i ≈ L̂_i ξ_c. Ignored until the default changes (with
/// the report and the README numbers it changes).
#[test]
#[ignore = "fails: the default 3 px is 23× the detector's measured 0.132 px (issue 16, item 5)"]
fn the_kalman_measurement_noise_is_the_detectors() {
    let (measured, frames) = detector_noise_px();
    let assumed = IbvsSpec::default().kalman_measurement_px;
    eprintln!(
        "detector noise {measured:.3} px per coordinate over {frames} frames; assumed {assumed} px"
    );
    assert!(frames > 300, "{frames} frames");
    assert!(
        (0.5..=2.0).contains(&(assumed / measured)),
        "assumed {assumed} px against the measured {measured:.3} px"
    );
}
