//! The detector's corner noise over Experiment 1, measured against the projection of the marker
//! corners: the number ė̂_i's Kalman filter is compared with (`docs/paper.md`, "ė̂_i").

use crate::common;

use dmp_ibvs_control::controller::Controller;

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

/// The detector's corner noise is what the guide reports (0.132 px per coordinate over
/// Experiment 1's accepted frames, `docs/results.md`), within 25 %. The Kalman filter's default
/// `R` (3 px) is not this noise but a bandwidth: only the ratio of the bias walk to `R` sets
/// its gain, and with `R` at the measured noise no bias walk measured keeps both Experiment 2's
/// command noise within 4× and Experiment 1's accuracy (`cargo bench --bench accel_noise`,
/// second table; `docs/paper.md`, "ė̂_i").
#[test]
fn the_detectors_corner_noise_is_what_the_guide_reports() {
    let (measured, frames) = detector_noise_px();
    eprintln!("detector noise {measured:.3} px per coordinate over {frames} frames");
    assert!(frames > 300, "{frames} frames");
    assert!(
        (0.099..=0.165).contains(&measured),
        "measured {measured:.3} px against the documented 0.132 px"
    );
}
