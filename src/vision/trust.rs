//! Trust gates on a detection: a marker the detector "found" is handed on only when its corners
//! can be believed. A detection is rejected when a corner lies within a margin of the image
//! border (its refinement window is cut), when the sub-pixel refinement did not converge, when
//! the four corners are not a plausible view of a square (not a convex quadrilateral,
//! implausible side ratios, or a large residual against the best pose of the marker's square:
//! OpenCV's IPPE for squares, 8 measurements, 6 unknowns), or when at that pose the frame does
//! not show the marker where it should be: its white quiet zone, black border and bit cells
//! (something covers part of the marker and the detector took its edge for the marker's).

mod pose;

use super::VisionError;
use super::square_pose::SquarePose;
use crate::camera::{Marker, Pinhole};
use crate::scene::TrustSpec;
use dmp_ibvs_control::features::POINTS;
use nalgebra::Point2;
use opencv::aruco;
use opencv::core::{Mat, Point2f, Ptr, Size, TermCriteria, Vector};
use opencv::{core, imgproc};
use std::fmt;

/// Why a detection was not trusted.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rejection {
    /// A corner lies closer to the image border than the margin.
    NearBorder {
        /// Corner index (0-based, feature order).
        corner: usize,
        /// Its distance to the nearest image edge, px.
        distance_px: f64,
    },
    /// Refining a corner from nearby starts does not come back to it.
    NotConverged {
        /// Corner index.
        corner: usize,
        /// Largest distance between the corner and a refinement from a nearby start, px.
        spread_px: f64,
    },
    /// The corners do not form a convex quadrilateral in their order.
    NotConvex,
    /// The longest side is too many times the shortest.
    SideRatio {
        /// Longest over shortest side.
        ratio: f64,
    },
    /// No pose of the marker's square reprojects onto the corners.
    Reprojection {
        /// Largest corner residual after the pose fit, px.
        residual_px: f64,
    },
    /// At the fitted pose, the white quiet zone or the black border is not uniform: something
    /// covers part of the marker and the detector took its edge for the marker's.
    Covered {
        /// The worst sample's distance from its band's level, as a fraction of the contrast.
        worst: f64,
    },
    /// At the fitted pose, fewer than half of the quiet zone's samples or of the black
    /// samples fall inside the frame: the appearance cannot be checked, so the detection is
    /// not trusted (the gate fails closed).
    Unsampled {
        /// Quiet-zone samples inside the frame, of `quiet_total`.
        quiet: usize,
        /// Quiet-zone samples in the template.
        quiet_total: usize,
        /// Black samples inside the frame, of `black_total`.
        black: usize,
        /// Black samples in the template.
        black_total: usize,
    },
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejection::NearBorder {
                corner,
                distance_px,
            } => write!(
                f,
                "corner {} is {distance_px:.2} px from the image border",
                corner + 1
            ),
            Rejection::NotConverged { corner, spread_px } => write!(
                f,
                "corner {}'s sub-pixel refinement did not converge (spread {spread_px:.2} px)",
                corner + 1
            ),
            Rejection::NotConvex => write!(f, "the corners are not a convex quadrilateral"),
            Rejection::SideRatio { ratio } => write!(f, "side ratio {ratio:.2} is implausible"),
            Rejection::Reprojection { residual_px } => write!(
                f,
                "no pose of the marker square fits the corners (residual {residual_px:.2} px)"
            ),
            Rejection::Covered { worst } => write!(
                f,
                "part of the marker is covered (quiet zone or black border {:.0} % off its level)",
                100.0 * worst
            ),
            Rejection::Unsampled {
                quiet,
                quiet_total,
                black,
                black_total,
            } => write!(
                f,
                "the marker's appearance cannot be checked: {quiet} of {quiet_total} quiet-zone \
                 and {black} of {black_total} black samples lie in the frame"
            ),
        }
    }
}

/// A rejection and the (ideal) pixels of the corners it rejected.
pub type RejectedCorners = (Rejection, [Point2<f64>; POINTS]);

/// Offsets from which each corner is refined again to test convergence, px (1 px away,
/// diagonally).
const RESTARTS: [(f32, f32); 4] = [(0.7, 0.7), (-0.7, 0.7), (0.7, -0.7), (-0.7, -0.7)];

/// The gates for one camera and marker.
pub struct TrustGates {
    spec: TrustSpec,
    pinhole: Pinhole,
    distortion: Option<[f64; 5]>,
    square: SquarePose,
    template: pose::Template,
    refinement_window: i32,
    /// Cells across the marker's black square, its border included.
    cells: i32,
}

impl TrustGates {
    /// Gates for `marker` (drawn from `dictionary`) seen through `pinhole` with lens
    /// `distortion` (plumb-bob, if any); `refinement_window` is the detector's sub-pixel window
    /// half-size, px, or `None` when it does not refine by `cornerSubPix` (then convergence is
    /// not tested).
    pub fn new(
        spec: &TrustSpec,
        pinhole: &Pinhole,
        marker: &Marker,
        dictionary: &Ptr<aruco::Dictionary>,
        distortion: Option<[f64; 5]>,
        refinement_window: Option<i32>,
    ) -> Result<Self, VisionError> {
        Ok(Self {
            spec: spec.clone(),
            pinhole: *pinhole,
            distortion,
            template: pose::template(marker, dictionary)?,
            square: SquarePose::new(pinhole, marker)?,
            refinement_window: refinement_window.unwrap_or(0),
            cells: marker.cells(),
        })
    }

    /// The pixels of a frame [`TrustGates::check`] may read for the detection `recorded`: the
    /// corners' box with, around it, the quiet zone's samples half a cell out (taken as a whole
    /// cell, for the perspective) and the refinement windows restarted 1 px away.
    pub fn footprint(&self, recorded: &[Point2<f64>; POINTS]) -> opencv::core::Rect {
        let (mut low, mut high) = (recorded[0], recorded[0]);
        let mut longest: f64 = 0.0;
        for (i, p) in recorded.iter().enumerate() {
            (low, high) = (low.inf(p), high.sup(p));
            longest = longest.max((recorded[(i + 1) % POINTS] - p).norm());
        }
        let cell = longest / f64::from(self.cells.max(1));
        let margin = (cell + 2.0).max(f64::from(self.refinement_window) + 3.0);
        let (left, top) = ((low.x - margin).floor(), (low.y - margin).floor());
        opencv::core::Rect::new(
            left as i32,
            top as i32,
            ((high.x + margin).ceil() - left) as i32,
            ((high.y + margin).ceil() - top) as i32,
        )
    }

    /// Check a detection: `recorded` are the corners as the detector returned them in `frame`,
    /// `ideal` the same corners undistorted (equal without lens distortion). Everything passes
    /// when the gates are disabled (`vision.trust.enabled = false`).
    pub fn check(
        &self,
        frame: &Mat,
        recorded: &[Point2<f64>; POINTS],
        ideal: &[Point2<f64>; POINTS],
    ) -> Result<Result<(), Rejection>, VisionError> {
        if !self.spec.enabled {
            return Ok(Ok(()));
        }
        if let Some(rejection) = self.near_border(recorded) {
            return Ok(Err(rejection));
        }
        if let Some(rejection) = self.unconverged(frame, recorded)? {
            return Ok(Err(rejection));
        }
        if let Some(rejection) = shape(ideal, self.spec.max_side_ratio) {
            return Ok(Err(rejection));
        }
        let Some((camera_from_marker, residual_px)) = self.square.fit(ideal)? else {
            return Ok(Err(Rejection::Reprojection {
                residual_px: f64::INFINITY,
            }));
        };
        if residual_px > self.spec.max_reprojection_px {
            return Ok(Err(Rejection::Reprojection { residual_px }));
        }
        self.contrast(frame, &camera_from_marker)
    }

    fn near_border(&self, corners: &[Point2<f64>; POINTS]) -> Option<Rejection> {
        let (w, h) = (
            f64::from(self.pinhole.width) - 1.0,
            f64::from(self.pinhole.height) - 1.0,
        );
        corners.iter().enumerate().find_map(|(corner, p)| {
            let distance_px = p.x.min(p.y).min(w - p.x).min(h - p.y);
            (distance_px < self.spec.border_margin_px).then_some(Rejection::NearBorder {
                corner,
                distance_px,
            })
        })
    }

    /// Refine each corner again from starts around it with the detector's own window: a
    /// converged corner is a fixed point that attracts them; `cornerSubPix` returns its start
    /// unchanged when it wanders off, so an unrefined corner does not.
    fn unconverged(
        &self,
        frame: &Mat,
        corners: &[Point2<f64>; POINTS],
    ) -> Result<Option<Rejection>, VisionError> {
        if self.refinement_window == 0 {
            return Ok(None);
        }
        let mut starts: Vector<Point2f> = Vector::new();
        for c in corners {
            for (dx, dy) in RESTARTS {
                starts.push(Point2f::new(c.x as f32 + dx, c.y as f32 + dy));
            }
        }
        let window = Size::new(self.refinement_window, self.refinement_window);
        let criteria =
            TermCriteria::new(core::TermCriteria_COUNT + core::TermCriteria_EPS, 100, 1e-3)?;
        imgproc::corner_sub_pix(frame, &mut starts, window, Size::new(-1, -1), criteria)?;
        for (corner, c) in corners.iter().enumerate() {
            let spread_px = (0..RESTARTS.len())
                .filter_map(|k| starts.get(corner * RESTARTS.len() + k).ok())
                .map(|p| ((f64::from(p.x) - c.x).powi(2) + (f64::from(p.y) - c.y).powi(2)).sqrt())
                .fold(0.0, f64::max);
            if spread_px > self.spec.refinement_tolerance_px {
                return Ok(Some(Rejection::NotConverged { corner, spread_px }));
            }
        }
        Ok(None)
    }
}

/// Convexity (every turn the same way) and the ratio of the longest to the shortest side.
fn shape(corners: &[Point2<f64>; POINTS], max_side_ratio: f64) -> Option<Rejection> {
    let edge = |i: usize| corners[(i + 1) % POINTS] - corners[i];
    let turns: Vec<f64> = (0..POINTS)
        .map(|i| {
            let (a, b) = (edge(i), edge((i + 1) % POINTS));
            a.x * b.y - a.y * b.x
        })
        .collect();
    let convex = turns.iter().all(|t| *t > 0.0) || turns.iter().all(|t| *t < 0.0);
    if !convex {
        return Some(Rejection::NotConvex);
    }
    let sides: Vec<f64> = (0..POINTS).map(|i| edge(i).norm()).collect();
    let longest = sides.iter().copied().fold(0.0, f64::max);
    let shortest = sides.iter().copied().fold(f64::INFINITY, f64::min);
    let ratio = longest / shortest;
    (ratio > max_side_ratio).then_some(Rejection::SideRatio { ratio })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> [Point2<f64>; POINTS] {
        [
            Point2::new(100.0, 100.0),
            Point2::new(200.0, 100.0),
            Point2::new(200.0, 200.0),
            Point2::new(100.0, 200.0),
        ]
    }

    #[test]
    fn a_square_passes_the_shape_check_and_a_bow_tie_or_a_sliver_does_not() {
        assert_eq!(shape(&square(), 4.0), None);
        let mut bow_tie = square();
        bow_tie.swap(1, 2);
        assert_eq!(shape(&bow_tie, 4.0), Some(Rejection::NotConvex));
        let mut sliver = square();
        sliver[2] = Point2::new(200.0, 110.0);
        sliver[3] = Point2::new(100.0, 110.0);
        assert!(matches!(
            shape(&sliver, 4.0),
            Some(Rejection::SideRatio { ratio }) if ratio > 9.0
        ));
    }
}
