//! A moving marker (`marker.motion`, the paper's future work): IBVS tracks it with a bounded
//! image error; when it is snatched out of the field of view the supervisor hands over to the
//! DMP; when it is put back, IBVS takes over again and converges.

use crate::common;

use dmp_ibvs::summary::Lost;
use dmp_ibvs::vision::trust::Rejection;
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::supervisor::Mode;

#[test]
fn ibvs_tracks_the_sliding_marker_and_the_dmp_takes_over_when_it_leaves() {
    let scene = common::load("moving_marker");
    let mut worst_tracking_error: f64 = 0.0;
    let mut modes_while_sliding = Vec::new();
    let summary = common::run_observed(scene, Controller::Switched, &mut |r| {
        // The marker slides at 1 cm/s during [25, 35) s; allow 2 s to settle into tracking.
        if (27.0..35.0).contains(&r.t) {
            modes_while_sliding.push(r.control.mode);
            if let Some(e_i) = r.control.e_i {
                worst_tracking_error = worst_tracking_error.max(e_i.norm());
            }
        }
    });
    assert!(
        modes_while_sliding.iter().all(|m| *m == Mode::Ibvs),
        "IBVS tracks throughout the slide"
    );
    // Measured 0.007 (issue 16); bounded by 1.5× of it.
    assert!(
        worst_tracking_error < 0.0105,
        "‖e_i‖ while tracking at 1 cm/s: {worst_tracking_error}"
    );
    let lost = summary
        .switches
        .iter()
        .find(|s| s.t >= 35.0)
        .expect("a switch after the snatch");
    assert_eq!(lost.to, Mode::Dmp, "{lost:?}");
    // It leaves across the image border: lost, or rejected at the border on the way out.
    let leaving = matches!(
        lost.lost,
        Some(Lost::Corners(_) | Lost::Rejected(Rejection::NearBorder { .. }))
    );
    assert!(lost.t < 35.6 && leaving, "{lost:?}");
    let found = summary
        .switches
        .iter()
        .find(|s| s.t > lost.t)
        .expect("IBVS again once the marker is back");
    assert_eq!(found.to, Mode::Ibvs);
    assert!(summary.converged, "{}", summary.outcome);
}
