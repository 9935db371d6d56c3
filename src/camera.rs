//! The eye-in-hand pinhole camera and the marker it looks at.
//!
//! Camera frame (optical): z forward, x image right, y image down. Normalised image
//! coordinates are `(X/Z, Y/Z)`; pixels are `(fx X/Z + cx, fy Y/Z + cy)`.

use crate::pose::rotation_from_rpy;
use crate::scene;
use nalgebra::{Isometry3, Point2, Point3, Translation3, Vector3};

/// Pinhole intrinsics and resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Focal length x, px.
    pub fx: f64,
    /// Focal length y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
}

impl From<&scene::Camera> for Pinhole {
    fn from(c: &scene::Camera) -> Self {
        Self {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width,
            height: c.height,
        }
    }
}

impl Pinhole {
    /// Normalised coordinates of a point in the camera frame (no check of its depth sign).
    pub fn normalized(point_in_camera: &Point3<f64>) -> Point2<f64> {
        Point2::new(
            point_in_camera.x / point_in_camera.z,
            point_in_camera.y / point_in_camera.z,
        )
    }

    /// Pixel coordinates of normalised coordinates.
    pub fn pixel_from_normalized(&self, normalized: &Point2<f64>) -> Point2<f64> {
        Point2::new(
            self.fx * normalized.x + self.cx,
            self.fy * normalized.y + self.cy,
        )
    }

    /// Normalised coordinates of a pixel.
    pub fn normalized_from_pixel(&self, pixel: &Point2<f64>) -> Point2<f64> {
        Point2::new((pixel.x - self.cx) / self.fx, (pixel.y - self.cy) / self.fy)
    }

    /// Whether a pixel lies inside the image `[0, width) × [0, height)`.
    pub fn contains(&self, pixel: &Point2<f64>) -> bool {
        (0.0..f64::from(self.width)).contains(&pixel.x)
            && (0.0..f64::from(self.height)).contains(&pixel.y)
    }
}

/// The ArUco marker: its pose and its four corners.
#[derive(Debug, Clone)]
pub struct Marker {
    /// Marker frame in world: origin at the centre, z out of the printed face, x to the right
    /// and y up as the marker is read.
    pub world_from_marker: Isometry3<f64>,
    /// Side length of the black square, metres.
    pub side: f64,
    /// Dictionary name.
    pub dictionary: String,
    /// Id in the dictionary.
    pub id: u32,
}

impl From<&scene::Marker> for Marker {
    fn from(m: &scene::Marker) -> Self {
        Self {
            world_from_marker: Isometry3::from_parts(
                Translation3::from(Vector3::from(m.position)),
                rotation_from_rpy(m.rpy),
            ),
            side: m.side,
            dictionary: m.dictionary.clone(),
            id: m.id,
        }
    }
}

impl Marker {
    /// The four corners in the marker frame, in OpenCV's ArUco order (top-left, top-right,
    /// bottom-right, bottom-left as the marker is read). This is the feature order of `s_i`.
    pub fn corners_in_marker(&self) -> [Point3<f64>; 4] {
        let h = self.side / 2.0;
        [
            Point3::new(-h, h, 0.0),
            Point3::new(h, h, 0.0),
            Point3::new(h, -h, 0.0),
            Point3::new(-h, -h, 0.0),
        ]
    }

    /// The four corners in world.
    pub fn corners_in_world(&self) -> [Point3<f64>; 4] {
        self.corners_in_marker()
            .map(|corner| self.world_from_marker * corner)
    }
}
