//! The target the camera servos to: the marker, the goal camera frame c* that moves with it,
//! and the goal the DMP was taught (where the marker was at the demonstration).

use crate::camera::Marker;
use dmp_ibvs_control::controller::CameraPose;
use nalgebra::Isometry3;

/// Where the target is at one instant, and the camera relative to it.
pub(super) struct Frames {
    /// The marker in world.
    pub(super) world_from_marker: Isometry3<f64>,
    /// T_{c*}^w, the goal camera frame in world.
    pub(super) world_from_goal: Isometry3<f64>,
    /// The camera as the control laws take it.
    pub(super) pose: CameraPose,
}

/// The marker and the goal frames.
#[derive(Clone)]
pub(super) struct Target {
    pub(super) marker: Marker,
    /// The goal camera frame c* in the marker frame (the scene's `goal`).
    pub(super) marker_from_goal: Isometry3<f64>,
    /// The DMP's goal frame in world (relative to where the marker was when it was trained).
    pub(super) world_from_dmp_goal: Isometry3<f64>,
}

impl Target {
    /// T_{c*}^w at `t`.
    pub(super) fn world_from_goal(&self, t: f64) -> Isometry3<f64> {
        self.marker.world_from_marker_at(t) * self.marker_from_goal
    }

    /// The target at `t`, and the camera at `world_from_camera` relative to its goals.
    pub(super) fn at(&self, t: f64, world_from_camera: &Isometry3<f64>) -> Frames {
        let world_from_marker = self.marker.world_from_marker_at(t);
        let world_from_goal = world_from_marker * self.marker_from_goal;
        Frames {
            world_from_marker,
            world_from_goal,
            pose: CameraPose {
                goal_from_camera: world_from_goal.inverse() * world_from_camera,
                dmp_goal_from_camera: self.world_from_dmp_goal.inverse() * world_from_camera,
                dmp_from_goal: self.world_from_dmp_goal.rotation.inverse()
                    * world_from_goal.rotation,
            },
        }
    }
}
