//! The detector's corner noise over Experiment 1, measured against the projection of the marker
//! corners: the number ė̂_i's Kalman filter is compared with (`docs/paper.md`, "ė̂_i").

use crate::common;

use dmp_ibvs_control::controller::Controller;

/// Over Experiment 1's accepted frames, detected minus projected corner coordinates, px: their
/// RMS (the noise the Kalman filter's `R` stands for) and their mean per coordinate (a bias).
fn detector_noise_px() -> (f64, [f64; 2], usize) {
    let (mut squared, mut sum, mut frames) = (0.0, [0.0; 2], 0);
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
            sum[0] += a.x - b.x;
            sum[1] += a.y - b.y;
        }
    });
    let n = (4 * frames.max(1)) as f64;
    let rms = (squared / (2.0 * n)).sqrt();
    (rms, [sum[0] / n, sum[1] / n], frames)
}

/// The detector's corners sit on the projection: their RMS error per coordinate is at most
/// 0.4 px (3× the 0.132 px measured on 2026-12-17, `docs/results.md`; a better detector passes)
/// and their mean at most 0.1 px per axis (3× the (−0.002, 0.032) px measured on 2026-12-18;
/// a half-pixel convention error would show as 0.5). The Kalman filter's default `R` (3 px) is not this
/// noise but a bandwidth: only the ratio of the bias walk to `R` sets its gain (`docs/paper.md`,
/// "ė̂_i").
#[test]
fn the_detectors_corners_sit_on_the_projection() {
    let (rms, mean, frames) = detector_noise_px();
    eprintln!(
        "detector error {rms:.3} px RMS per coordinate, mean ({:.4}, {:.4}) px, over {frames} frames",
        mean[0], mean[1]
    );
    assert!(frames > 300, "{frames} frames");
    assert!(rms <= 0.4, "RMS {rms:.3} px per coordinate");
    assert!(
        mean.iter().all(|m| m.abs() <= 0.1),
        "a bias of ({:.4}, {:.4}) px",
        mean[0],
        mean[1]
    );
}
