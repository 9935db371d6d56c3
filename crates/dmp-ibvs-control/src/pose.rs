//! Rigid-motion helpers shared by the controllers: the quaternion logarithm of Eq. (eq:State)
//! and its inverse, and the skew-symmetric operator `[.]x`.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// `r = 2 log(q)`: the angle-axis product `Θ n` of a unit quaternion, with `Θ` in `[0, π]`
/// (the paper's `−π < Θ < π`, written with a non-negative angle and the axis sign absorbing
/// direction). The quaternion is first taken to the hemisphere `w ≥ 0`, so `q` and `−q` give the
/// same `r`.
pub fn quaternion_log2(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = q.quaternion();
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let sin_half = v.norm();
    if sin_half < 1e-12 {
        // log(q) → v / w for small angles (first order), so 2 log(q) → 2 v.
        return 2.0 * v;
    }
    let angle = 2.0 * sin_half.atan2(w);
    v * (angle / sin_half)
}

/// Inverse of [`quaternion_log2`]: the unit quaternion `exp(r / 2)`.
pub fn quaternion_exp2(r: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*r)
}

/// The skew-symmetric matrix `[a]x` with `[a]x b = a × b`.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation from roll-pitch-yaw angles in the URDF convention `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rotation_from_rpy(rpy: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2])
}

/// The frame at `position`, turned by roll-pitch-yaw `rpy` (as scene keys and URDF origins
/// give a pose): `parent_from_frame`.
pub fn placed(position: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(position)),
        rotation_from_rpy(rpy),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_exp_round_trip_over_angles_and_axes() {
        let axes = [
            Vector3::x(),
            Vector3::new(0.3, -0.5, 0.8).normalize(),
            Vector3::new(-1.0, 2.0, 0.1).normalize(),
        ];
        for axis in axes {
            for angle in [0.0, 1e-9, 1e-4, 0.3, 1.5, 3.0, 3.1] {
                let r = axis * angle;
                let q = quaternion_exp2(&r);
                let back = quaternion_log2(&q);
                assert!((back - r).norm() < 1e-9, "angle {angle}: {back} vs {r}");
                // -q is the same rotation and must give the same r.
                let negated = UnitQuaternion::new_unchecked(-q.into_inner());
                assert!((quaternion_log2(&negated) - r).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn skew_is_the_cross_product() {
        let a = Vector3::new(0.2, -1.0, 3.0);
        let b = Vector3::new(-0.7, 0.4, 1.1);
        assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    }

    #[test]
    fn rpy_follows_the_urdf_order() {
        let q = rotation_from_rpy([0.1, 0.2, 0.3]);
        let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1);
        assert!(q.angle_to(&expected) < 1e-12);
    }
}
