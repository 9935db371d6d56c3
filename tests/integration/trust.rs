//! The trust gates where they are weakest: a white sheet over a marker corner (the blind spot,
//! measured).

use crate::vision::{Seen, camera, distance_for, farthest_apart, see};
use dmp_ibvs::scene::CornerRefinement;
use dmp_ibvs::vision::render::Degradation;
use dmp_ibvs::world::Surface;
use nalgebra::Point3;

/// A white sheet (gray 250, as the quiet zone) 2 mm above the marker, its corner at
/// (−h + d, h − d) in the marker frame, covering the top-left corner's quiet zone (d < 0) or
/// a notch of the black square (d > 0), for d over ±half a cell; the camera as the rejection
/// tests'. Returns the corner error, px, of each detection the gates pass, with its d.
fn white_sheet_sweep() -> Vec<(f64, f64)> {
    let cell = 0.1 / 6.0;
    let h = 0.05;
    let mut accepted = Vec::new();
    for k in -16..=16 {
        let d = f64::from(k) * cell / 32.0;
        let (x, y) = (-h + d, h - d);
        let sheet = Surface {
            corners: vec![
                Point3::new(-0.3, y, 0.002),
                Point3::new(x, y, 0.002),
                Point3::new(x, 0.3, 0.002),
                Point3::new(-0.3, 0.3, 0.002),
            ],
            shade: 250,
        };
        let seen: Seen = see(
            &camera(distance_for(0.1), 0.3, 1.0, 0.2),
            Degradation::default(),
            &[sheet],
            7,
            CornerRefinement::Subpix,
        );
        let Some(corners) = seen.corners else {
            continue;
        };
        if seen.verdict(&corners).is_ok() {
            let ideal = seen.detector.ideal_pixels(&corners).expect("ideal");
            accepted.push((d, farthest_apart(&ideal, &seen.reference.pixels)));
        }
    }
    accepted
}

/// The blind spot the README admits, measured: the largest corner error among the detections
/// the gates pass while a white sheet's corner moves across the marker's. Over the quiet zone
/// (d ≤ 0) the corner stays at 0.23 px; a notch of the black square moves it unseen by up to
/// 8.68 px (d = 5.7 mm, a third of a cell: the cells' samples lie a quarter cell from their
/// edges and the quiet zone's half a cell out, so the pose fitted to the notched corner still
/// shows the template); deeper notches are rejected. Printed with `--nocapture`; the bound is
/// 1.25× the measured worst (the view is deterministic; the margin is for other machines'
/// rounding, not for a regression).
#[test]
fn a_white_sheet_over_a_corner_moves_it_at_most_a_measured_amount_unseen() {
    let accepted = white_sheet_sweep();
    for (d, error) in &accepted {
        eprintln!(
            "d = {:+.2} mm: accepted, corner error {error:.2} px",
            d * 1e3
        );
    }
    let worst = accepted.iter().map(|(_, e)| *e).fold(0.0, f64::max);
    eprintln!(
        "worst accepted corner error {worst:.2} px over {} accepted",
        accepted.len()
    );
    assert!(accepted.len() >= 8, "{} views accepted", accepted.len());
    assert!(worst <= WORST_ACCEPTED_PX, "worst accepted {worst:.2} px");
}

/// The bound of the blind-spot test, px.
const WORST_ACCEPTED_PX: f64 = 10.9;
