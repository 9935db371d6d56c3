//! The marker's pose from its four corners: OpenCV's IPPE for squares, refined by
//! Levenberg–Marquardt. The trust gates judge a detection by it, and the pose-based servo laws
//! (`servo.law = "pbvs"`, `"2.5d"`, `servo.depth = "estimated"`) servo on it.

use crate::camera::{Marker, Pinhole};
use crate::vision::VisionError;
use crate::vision::render::camera_matrix;
use dmp_ibvs_control::features::POINTS;
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use opencv::core::{Mat, Point2f, Point3f, Vector};
use opencv::prelude::*;
use opencv::{calib3d, core};

/// The marker's square for one camera.
pub struct SquarePose {
    pinhole: Pinhole,
    camera_matrix: Mat,
    /// The corners in the marker frame, in IPPE_SQUARE's required order (the feature order).
    corners: [Point3<f64>; POINTS],
    /// The same, as OpenCV takes them.
    square: Vector<Point3f>,
}

impl SquarePose {
    /// The square of `marker` seen through `pinhole`.
    pub fn new(pinhole: &Pinhole, marker: &Marker) -> Result<Self, VisionError> {
        // As OpenCV gets them (f32), so that a residual is the same whichever copy it uses.
        let corners = marker
            .corners_in_marker()
            .map(|c| Point3::new(f64::from(c.x as f32), f64::from(c.y as f32), 0.0));
        Ok(Self {
            pinhole: *pinhole,
            camera_matrix: camera_matrix(pinhole)?,
            square: corners
                .iter()
                .map(|c| Point3f::new(c.x as f32, c.y as f32, 0.0))
                .collect(),
            corners,
        })
    }

    /// The square's corners in the marker frame (ArUco's order, which IPPE_SQUARE requires).
    pub fn corners(&self) -> &[Point3<f64>; POINTS] {
        &self.corners
    }

    /// The best pose `T_m^c` of the square for the `ideal` (undistorted) pixel corners and its
    /// largest corner residual, px; `None` when there is none with every corner in front of the
    /// camera.
    pub fn fit(
        &self,
        ideal: &[Point2<f64>; POINTS],
    ) -> Result<Option<(Isometry3<f64>, f64)>, VisionError> {
        let image: Vector<Point2f> = ideal
            .iter()
            .map(|p| Point2f::new(p.x as f32, p.y as f32))
            .collect();
        let (mut rvec, mut tvec) = (Mat::default(), Mat::default());
        let solved = calib3d::solve_pnp(
            &self.square,
            &image,
            &self.camera_matrix,
            &core::no_array(),
            &mut rvec,
            &mut tvec,
            false,
            calib3d::SOLVEPNP_IPPE_SQUARE,
        )?;
        if !solved {
            return Ok(None);
        }
        // IPPE solves from the homography; refine to the least-squares reprojection optimum.
        calib3d::solve_pnp_refine_lm_def(
            &self.square,
            &image,
            &self.camera_matrix,
            &core::no_array(),
            &mut rvec,
            &mut tvec,
        )?;
        let vector = |m: &Mat| -> Result<Vector3<f64>, VisionError> {
            Ok(Vector3::new(
                *m.at::<f64>(0)?,
                *m.at::<f64>(1)?,
                *m.at::<f64>(2)?,
            ))
        };
        let camera_from_marker = Isometry3::from_parts(
            Translation3::from(vector(&tvec)?),
            UnitQuaternion::from_scaled_axis(vector(&rvec)?),
        );
        let mut worst: f64 = 0.0;
        for (in_marker, observed) in self.corners.iter().zip(ideal) {
            let in_camera = camera_from_marker * in_marker;
            if in_camera.z <= 0.0 {
                return Ok(None);
            }
            let pixel = self
                .pinhole
                .pixel_from_normalized(&Pinhole::normalized(&in_camera));
            worst = worst.max((pixel - observed).norm());
        }
        Ok(Some((camera_from_marker, worst)))
    }
}
