//! The pose-based gates: what the marker must look like at the best pose of its square for the
//! corners ([`crate::vision::SquarePose`]): its white quiet zone, its black border and bits.

use super::{Rejection, TrustGates};
use crate::camera::{Marker, Pinhole};
use crate::vision::VisionError;
use nalgebra::{Isometry3, Point2, Point3};
use opencv::aruco;
use opencv::core::{Mat, Ptr};
use opencv::prelude::*;

/// Quiet-zone samples per side of the square, besides the four outside its corners.
const SAMPLES_PER_SIDE: usize = 6;

/// Points in the marker frame on a square ring at `offset_cells` cells outside the black
/// square's edge (negative: inside it): along each side and at the ring's corners.
fn ring(marker: &Marker, offset_cells: f64) -> Vec<Point3<f64>> {
    let half = marker.side / 2.0;
    let at = half + offset_cells * marker.side / f64::from(marker.cells());
    let mut points = Vec::new();
    for k in 0..SAMPLES_PER_SIDE {
        let u = -half + marker.side * (k as f64 + 0.5) / SAMPLES_PER_SIDE as f64;
        points.extend([
            Point3::new(u, at, 0.0),
            Point3::new(u, -at, 0.0),
            Point3::new(at, u, 0.0),
            Point3::new(-at, u, 0.0),
        ]);
    }
    points.extend(
        [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
            .map(|(sx, sy)| Point3::new(sx * at, sy * at, 0.0)),
    );
    points
}

/// What the marker must look like, as sample points in the marker frame with the gray each
/// must show: the white quiet zone half a cell outside the black square, and four points a
/// quarter cell from the centre of every cell of the square (border and bits), black or white
/// as the dictionary draws the marker.
pub(super) fn template(
    marker: &Marker,
    dictionary: &Ptr<aruco::Dictionary>,
) -> Result<Template, VisionError> {
    let cells = marker.cells();
    let mut bits = Mat::default();
    aruco::draw_marker(dictionary, marker.id as i32, cells, &mut bits, 1)?;
    let mut points: Vec<(Point3<f64>, bool)> =
        ring(marker, 0.5).into_iter().map(|p| (p, true)).collect();
    let quiet = points.len();
    let (half, cell) = (marker.side / 2.0, marker.side / f64::from(cells));
    for row in 0..cells {
        for col in 0..cells {
            let white = *bits.at_2d::<u8>(row, col)? > 127;
            let x = -half + (f64::from(col) + 0.5) * cell;
            let y = half - (f64::from(row) + 0.5) * cell;
            for (dx, dy) in [(0.25, 0.25), (-0.25, 0.25), (0.25, -0.25), (-0.25, -0.25)] {
                points.push((Point3::new(x + dx * cell, y + dy * cell, 0.0), white));
            }
        }
    }
    Ok(Template { points, quiet })
}

/// Sample points of the marker's appearance, in the marker frame, each with whether it is
/// white: first the quiet zone's, then the cells'.
pub(super) struct Template {
    points: Vec<(Point3<f64>, bool)>,
    /// How many of the points, from the first, are the quiet zone's.
    quiet: usize,
}

/// Normalised coordinates as a plumb-bob lens `[k1, k2, p1, p2, k3]` records them.
fn distort(n: &Point2<f64>, d: &[f64; 5]) -> Point2<f64> {
    let [k1, k2, p1, p2, k3] = *d;
    let (x, y) = (n.x, n.y);
    let r2 = x * x + y * y;
    let radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    Point2::new(
        x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
        y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
    )
}

impl TrustGates {
    /// Gray level of the recorded `frame` at `point` (marker frame) seen at
    /// `camera_from_marker`, or `None` outside the image.
    fn sample(
        &self,
        frame: &Mat,
        camera_from_marker: &Isometry3<f64>,
        point: &Point3<f64>,
    ) -> Result<Option<f64>, VisionError> {
        let in_camera = camera_from_marker * point;
        if in_camera.z <= 0.0 {
            return Ok(None);
        }
        let normalized = Pinhole::normalized(&in_camera);
        let recorded = match &self.distortion {
            Some(d) => distort(&normalized, d),
            None => normalized,
        };
        let pixel = self.pinhole.pixel_from_normalized(&recorded);
        let (x, y) = (pixel.x.round() as i32, pixel.y.round() as i32);
        if (0..frame.cols()).contains(&x) && (0..frame.rows()).contains(&y) {
            return Ok(Some(f64::from(*frame.at_2d::<u8>(y, x)?)));
        }
        Ok(None)
    }

    /// At `camera_from_marker` the recorded `frame` must show the marker's template: with `hi`
    /// and `lo` the median gray of the samples that must be white and black, every sample must
    /// lie within `contrast_tolerance · (hi − lo)` of its own level. A quad that is not the
    /// marker's square (part of it covered, a corner taken at an occluder's edge) puts the
    /// quiet zone or the cell grid out of place. Fewer than a quarter of the quiet zone's or
    /// half of the black samples inside the frame is a rejection too
    /// ([`Rejection::Unsampled`]): what cannot be checked is not trusted.
    pub(super) fn contrast(
        &self,
        frame: &Mat,
        camera_from_marker: &Isometry3<f64>,
    ) -> Result<Result<(), Rejection>, VisionError> {
        let (mut white, mut black, mut quiet) = (Vec::new(), Vec::new(), 0);
        for (k, (point, is_white)) in self.template.points.iter().enumerate() {
            if let Some(gray) = self.sample(frame, camera_from_marker, point)? {
                quiet += usize::from(k < self.template.quiet);
                if *is_white {
                    white.push(gray)
                } else {
                    black.push(gray)
                }
            }
        }
        let black_total =
            self.template.points.len() - self.template.points.iter().filter(|(_, w)| *w).count();
        let unsampled = Rejection::Unsampled {
            quiet,
            quiet_total: self.template.quiet,
            black: black.len(),
            black_total,
        };
        // A marker filling the frame keeps at least the quiet zone along its sides (12 of 28
        // samples for a black square 385 of 420 rows high, a view the pose set trusts).
        if 4 * quiet < self.template.quiet || 2 * black.len() < black_total {
            return Ok(Err(unsampled));
        }
        let (Some(hi), Some(lo)) = (median(&white), median(&black)) else {
            return Ok(Err(unsampled));
        };
        let range = (hi - lo).max(1.0);
        let worst = white
            .iter()
            .map(|v| (hi - v) / range)
            .chain(black.iter().map(|v| (v - lo) / range))
            .fold(0.0, f64::max);
        if worst > self.spec.contrast_tolerance {
            return Ok(Err(Rejection::Covered { worst }));
        }
        Ok(Ok(()))
    }
}

fn median(values: &[f64]) -> Option<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.get(sorted.len() / 2).copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::calib3d;
    use opencv::core::{self, Point2f, Vector};

    /// The appearance gate fails closed: at a pose that puts the marker outside the frame
    /// there are no samples to compare, and the detection is rejected (it used to pass).
    #[test]
    fn the_appearance_gate_rejects_what_it_cannot_sample() -> Result<(), VisionError> {
        use crate::scene::{Camera, CornerRefinement, TrustSpec};
        let pinhole = Pinhole::from(&Camera::default());
        let marker = Marker {
            world_from_marker: Isometry3::identity(),
            motion: None,
            movable: false,
            side: 0.1,
            dictionary: "DICT_4X4_50".into(),
            id: 7,
        };
        let detector =
            crate::vision::Detector::new(&pinhole, &marker, None, CornerRefinement::Subpix)?;
        let gates = TrustGates::new(
            &TrustSpec::default(),
            &pinhole,
            &marker,
            detector.dictionary(),
            None,
            None,
        )?;
        let frame = Mat::new_rows_cols_with_default(
            pinhole.height as i32,
            pinhole.width as i32,
            core::CV_8UC1,
            core::Scalar::all(128.0),
        )?;
        let aside = Isometry3::translation(5.0, 0.0, 1.0);
        assert!(matches!(
            gates.contrast(&frame, &aside)?,
            Err(Rejection::Unsampled {
                quiet: 0,
                black: 0,
                ..
            })
        ));
        Ok(())
    }

    /// The published coefficients (radial and tangential) against OpenCV's own projection.
    #[test]
    fn distortion_matches_opencvs_plumb_bob_model() -> Result<(), opencv::Error> {
        let d = [0.01534, -0.04326, -0.00119, -0.00148, 0.00896];
        let objects: Vector<opencv::core::Point3f> = [(0.3, -0.2), (-0.4, 0.25), (0.05, 0.6)]
            .into_iter()
            .map(|(x, y)| opencv::core::Point3f::new(x, y, 1.0))
            .collect();
        let identity = Mat::from_slice_2d(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])?;
        let zero = Mat::from_slice(&[0.0f64, 0.0, 0.0])?.try_clone()?;
        let coefficients = Mat::from_slice(&d)?.try_clone()?;
        let mut projected: Vector<Point2f> = Vector::new();
        calib3d::project_points_def(
            &objects,
            &zero,
            &zero,
            &identity,
            &coefficients,
            &mut projected,
        )?;
        for (object, expected) in objects.iter().zip(projected.iter()) {
            let n = Point2::new(f64::from(object.x), f64::from(object.y));
            let ours = distort(&n, &d);
            let theirs = Point2::new(f64::from(expected.x), f64::from(expected.y));
            assert!((ours - theirs).norm() < 1e-6, "{ours} vs OpenCV {theirs}");
        }
        Ok(())
    }
}
