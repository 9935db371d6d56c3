//! Image features `s_i` (Eq. eq:Feature-Dyn): the marker's four corners (m = 4) in normalised
//! coordinates, and whether the set is usable.
//!
//! This is the seam for the feature source: the analytic projection with visibility tested by
//! parry ray casts (here), or rendered frames through OpenCV's ArUco detector
//! ([`crate::vision`]); both return a [`Measurement`].

use crate::camera::Pinhole;
use crate::world::World;
use nalgebra::{Isometry3, Point2, Point3, SVector};

/// Number of feature points (the marker corners).
pub const POINTS: usize = 4;
/// A feature vector `s_i = [y_1 … y_2m]` of normalised coordinates.
pub type FeatureVector = SVector<f64, { 2 * POINTS }>;

/// What became of one corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum CornerStatus {
    /// In front of the camera, inside the image and not hidden.
    Visible,
    /// Behind (or on) the camera's image plane.
    Behind,
    /// Projects outside the image.
    OutsideImage,
    /// Something (table, obstacle, occluder, arm) lies between the camera and the corner, or
    /// the detector did not find the marker.
    Hidden,
    /// The detector found the marker but the detection failed a trust gate
    /// ([`crate::vision::trust`]).
    Rejected,
    /// A detection dropout injected on purpose (`[faults]`).
    Dropped,
}

/// One camera frame's features.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Per-corner outcome.
    pub status: [CornerStatus; POINTS],
    /// Projected pixel coordinates (meaningful only for corners in front of the camera).
    pub pixels: [Point2<f64>; POINTS],
    /// Depth `Z_j` of each corner in the camera frame, metres.
    pub depths: [f64; POINTS],
    /// `s_i` in normalised coordinates.
    pub s: FeatureVector,
}

impl Measurement {
    /// The paper's "features match": all four corners found.
    pub fn is_complete(&self) -> bool {
        self.status.iter().all(|s| *s == CornerStatus::Visible)
    }

    /// All four corners found at `normalized` (ideal, undistorted) coordinates, at `depths`.
    pub fn found(
        pinhole: &Pinhole,
        normalized: &[Point2<f64>; POINTS],
        depths: [f64; POINTS],
    ) -> Self {
        let mut s = FeatureVector::zeros();
        for (j, n) in normalized.iter().enumerate() {
            s[2 * j] = n.x;
            s[2 * j + 1] = n.y;
        }
        Self {
            status: [CornerStatus::Visible; POINTS],
            pixels: normalized.map(|n| pinhole.pixel_from_normalized(&n)),
            depths,
            s,
        }
    }

    /// The same measurement with every visible corner marked `status` instead (the marker was
    /// not found, or its detection was not trusted or dropped).
    pub fn with_visible_marked(&self, status: CornerStatus) -> Self {
        Self {
            status: self.status.map(|s| match s {
                CornerStatus::Visible => status,
                other => other,
            }),
            ..self.clone()
        }
    }

    /// Number of corners found.
    pub fn visible_count(&self) -> usize {
        self.status
            .iter()
            .filter(|s| **s == CornerStatus::Visible)
            .count()
    }
}

/// Project the marker corners through the pinhole and classify each (no occlusion test).
pub fn project(
    pinhole: &Pinhole,
    camera_from_world: &Isometry3<f64>,
    corners_in_world: &[Point3<f64>; POINTS],
) -> Measurement {
    let mut status = [CornerStatus::Visible; POINTS];
    let mut pixels = [Point2::origin(); POINTS];
    let mut depths = [0.0; POINTS];
    let mut s = FeatureVector::zeros();
    for (j, corner) in corners_in_world.iter().enumerate() {
        let corner_in_camera = camera_from_world * corner;
        depths[j] = corner_in_camera.z;
        if corner_in_camera.z <= 1e-6 {
            status[j] = CornerStatus::Behind;
            continue;
        }
        let normalized = Pinhole::normalized(&corner_in_camera);
        s[2 * j] = normalized.x;
        s[2 * j + 1] = normalized.y;
        pixels[j] = pinhole.pixel_from_normalized(&normalized);
        if !pinhole.contains(&pixels[j]) {
            status[j] = CornerStatus::OutsideImage;
        }
    }
    Measurement {
        status,
        pixels,
        depths,
        s,
    }
}

/// Distance by which a hit must fall short of a corner to hide it, metres (the marker lies on
/// the table a hair above its surface).
const OCCLUSION_MARGIN: f64 = 1e-3;

/// Measure the marker's `corners` (in world) as the hand camera at `world_from_camera` sees them
/// in `world`: projection, then a ray cast from the camera centre to each corner against every
/// collider present (table, obstacles, occluders in their windows, the arm except the link the
/// camera looks out of).
pub fn measure(
    world: &World,
    pinhole: &Pinhole,
    corners: &[Point3<f64>; POINTS],
    world_from_camera: &Isometry3<f64>,
) -> Measurement {
    let mut measurement = project(pinhole, &world_from_camera.inverse(), corners);
    let camera_center = Point3::from(world_from_camera.translation.vector);
    for (j, corner) in corners.iter().enumerate() {
        if measurement.status[j] != CornerStatus::Visible {
            continue;
        }
        let distance = (corner - camera_center).norm();
        if let Some(hit) = world.first_hit(&camera_center, corner, world.arm.camera_mount_body)
            && hit < distance - OCCLUSION_MARGIN
        {
            measurement.status[j] = CornerStatus::Hidden;
        }
    }
    measurement
}
