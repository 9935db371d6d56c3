//! The free-flying camera plant (`robot.kind = "free_camera"`, what ViSP's simulated camera
//! is): no arm, the camera's twist is integrated directly. The same supervisor, DMP, IBVS,
//! features and telemetry drive it; sweeps use it where the arm is not the question.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};

/// A camera flying free in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeCamera {
    /// T_c^w.
    pub world_from_camera: Isometry3<f64>,
}

impl FreeCamera {
    /// Move for `dt` seconds with `twist_in_world` = [v; ω]: the velocity of the camera origin
    /// and the angular velocity, both in world axes (exact for a constant twist of this kind:
    /// the origin translates by v dt, the frame turns by exp(ω dt) about it).
    pub fn step(&mut self, twist_in_world: &Vector6<f64>, dt: f64) {
        let v: Vector3<f64> = twist_in_world.fixed_rows::<3>(0).into();
        let w: Vector3<f64> = twist_in_world.fixed_rows::<3>(3).into();
        let rotation = UnitQuaternion::from_scaled_axis(w * dt) * self.world_from_camera.rotation;
        let translation = self.world_from_camera.translation.vector + v * dt;
        self.world_from_camera = Isometry3::from_parts(Translation3::from(translation), rotation);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_twist_moves_the_origin_and_turns_the_frame_about_it() {
        let mut camera = FreeCamera {
            world_from_camera: Isometry3::translation(1.0, 0.0, 0.0),
        };
        let twist = Vector6::new(0.1, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
        for _ in 0..100 {
            camera.step(&twist, 0.01);
        }
        let pose = camera.world_from_camera;
        assert!((pose.translation.vector - Vector3::new(1.1, 0.0, 0.0)).norm() < 1e-12);
        // A quarter turn about world z: the camera's x axis now points along world y.
        let x_axis = pose.rotation * Vector3::x();
        assert!((x_axis - Vector3::y()).norm() < 1e-9, "{x_axis}");
    }
}
