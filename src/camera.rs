//! The eye-in-hand pinhole camera and the marker it looks at.
//!
//! Camera frame (optical): z forward, x image right, y image down. Normalised image
//! coordinates are `(X/Z, Y/Z)`; pixels are `(fx X/Z + cx, fy Y/Z + cy)`.

use crate::scene;
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};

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

/// How the marker's centre moves: an offset from its initial position, in world.
#[derive(Debug, Clone, PartialEq)]
pub enum MarkerMotion {
    /// Constant velocity (m/s) from `start` to `end` (s).
    Velocity {
        /// Velocity in world, m/s.
        velocity: Vector3<f64>,
        /// Start time, s.
        start: f64,
        /// End time, s.
        end: f64,
    },
    /// Piecewise-linear offsets `(t, offset)`, held before the first and after the last.
    Waypoints(Vec<(f64, Vector3<f64>)>),
}

impl MarkerMotion {
    /// The offset from the initial position at time `t`, m.
    pub fn offset(&self, t: f64) -> Vector3<f64> {
        match self {
            MarkerMotion::Velocity {
                velocity,
                start,
                end,
            } => velocity * (t.min(*end) - start).max(0.0),
            MarkerMotion::Waypoints(points) => {
                let after = points.iter().position(|(time, _)| *time > t);
                match after {
                    None => points.last().map_or_else(Vector3::zeros, |p| p.1),
                    Some(0) => points[0].1,
                    Some(k) => {
                        let ((t0, a), (t1, b)) = (points[k - 1], points[k]);
                        a + (b - a) * ((t - t0) / (t1 - t0))
                    }
                }
            }
        }
    }
}

impl From<&scene::MotionSpec> for MarkerMotion {
    fn from(m: &scene::MotionSpec) -> Self {
        match (&m.velocity, &m.waypoints) {
            (Some(v), _) => MarkerMotion::Velocity {
                velocity: Vector3::from(*v),
                start: m.start,
                end: m.end.unwrap_or(f64::INFINITY),
            },
            (None, waypoints) => MarkerMotion::Waypoints(
                waypoints
                    .iter()
                    .flatten()
                    .map(|r| (r[0], Vector3::new(r[1], r[2], r[3])))
                    .collect(),
            ),
        }
    }
}

/// The ArUco marker: its pose and its four corners.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Marker frame in world at the start: origin at the centre, z out of the printed face, x to
    /// the right and y up as the marker is read.
    pub world_from_marker: Isometry3<f64>,
    /// How it moves, if it does.
    pub motion: Option<MarkerMotion>,
    /// Whether a person may move it while the loop runs (the workbench's nudges), so its pose
    /// is logged every step.
    pub movable: bool,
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
            world_from_marker: dmp_ibvs_control::pose::placed(m.position, m.rpy),
            motion: m.motion.as_ref().map(MarkerMotion::from),
            movable: false,
            side: m.side,
            dictionary: m.dictionary.clone(),
            id: m.id,
        }
    }
}

impl Marker {
    /// Where the marker is at time `t` (its initial pose when it does not move).
    pub fn world_from_marker_at(&self, t: f64) -> Isometry3<f64> {
        match &self.motion {
            None => self.world_from_marker,
            Some(motion) => Translation3::from(motion.offset(t)) * self.world_from_marker,
        }
    }

    /// Whether its pose may change during the run (a scripted motion, or by hand).
    pub fn moves(&self) -> bool {
        self.motion.is_some() || self.movable
    }

    /// Move it by `(dx, dy)` metres along world x and y and turn it by `yaw` radians about its
    /// own normal, from now on.
    pub fn nudge(&mut self, dx: f64, dy: f64, yaw: f64) {
        let m = &mut self.world_from_marker;
        m.translation.vector += Vector3::new(dx, dy, 0.0);
        m.rotation *= UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    }

    /// Cells across the marker's black square (its bit grid plus the black border), from the
    /// predefined dictionary's name.
    pub fn cells(&self) -> i32 {
        match self.dictionary.as_str() {
            d if d.starts_with("DICT_4X4") => 6,
            d if d.starts_with("DICT_5X5") | (d == "DICT_ARUCO_ORIGINAL") => 7,
            d if d.starts_with("DICT_6X6") | d.starts_with("DICT_APRILTAG_36") => 8,
            d if d.starts_with("DICT_APRILTAG_16") => 6,
            d if d.starts_with("DICT_APRILTAG_25") => 7,
            _ => 9,
        }
    }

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

    /// The four corners in world where the marker was placed at the start.
    pub fn corners_in_world(&self) -> [Point3<f64>; 4] {
        self.corners_at(&self.world_from_marker)
    }

    /// The four corners in world with the marker at `world_from_marker` (where it is at some
    /// instant: [`Marker::world_from_marker_at`]).
    pub fn corners_at(&self, world_from_marker: &Isometry3<f64>) -> [Point3<f64>; 4] {
        self.corners_in_marker()
            .map(|corner| world_from_marker * corner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_interpolate_and_hold_and_velocity_starts_and_ends() {
        let path = MarkerMotion::Waypoints(vec![
            (1.0, Vector3::new(0.0, 0.0, 0.0)),
            (3.0, Vector3::new(0.2, 0.0, 0.0)),
        ]);
        assert_eq!(path.offset(0.0), Vector3::zeros());
        assert!((path.offset(2.0) - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(path.offset(9.0), Vector3::new(0.2, 0.0, 0.0));
        let constant = MarkerMotion::Velocity {
            velocity: Vector3::new(0.0, 0.01, 0.0),
            start: 10.0,
            end: 20.0,
        };
        assert_eq!(constant.offset(5.0), Vector3::zeros());
        assert!((constant.offset(15.0) - Vector3::new(0.0, 0.05, 0.0)).norm() < 1e-12);
        assert!((constant.offset(30.0) - Vector3::new(0.0, 0.1, 0.0)).norm() < 1e-12);
    }
}
