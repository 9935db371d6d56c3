//! Integrating the controllers' camera acceleration to a camera twist, and the exact
//! conversions between the frames the two controllers speak.
//!
//! **The integrator keeps `ξ_{c*} = [v_{c*}; ω_{c*}]` in the goal frame c*** (fixed in world):
//! `v_{c*} = d/dt t_c^{c*}` is the velocity of the camera origin and `ω_{c*}` the camera's
//! angular velocity, both expressed in c*. This is the DMP's own state (eq:State), so its
//! output is integrated as is; the IBVS output `ξ̇_c` (camera frame) is converted with
//! [`goal_acceleration_from_camera`], which includes the rotating-frame term.
//!
//! Note on the paper: Eq. (eq:State_IBVS_nonlin) relates `ξ_c = R ξ_{c*}` with
//! `R = [[R_{c*}^c, −R_{c*}^c [t_c^{c*}]×], [0, R_{c*}^c]]`, the transformation of a *spatial*
//! twist (velocity of the point at the c* origin), whereas the DMP's `ė_p = ξ_{c*}` needs the
//! velocity of the camera origin, for which the relation has no `[t]×` term. We use the
//! camera-origin velocity throughout; the spatial form only enters the paper's analysis.

use nalgebra::{UnitQuaternion, Vector3, Vector6};

fn split(xi: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (
        xi.fixed_rows::<3>(0).into_owned(),
        xi.fixed_rows::<3>(3).into_owned(),
    )
}

fn join(v: &Vector3<f64>, w: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

/// Rotate both halves of a twist: `[R v; R ω]`.
pub fn rotate_twist(rotation: &UnitQuaternion<f64>, xi: &Vector6<f64>) -> Vector6<f64> {
    let (v, w) = split(xi);
    join(&(rotation * v), &(rotation * w))
}

/// `ξ_c` (camera frame) from `ξ_{c*}`: `v_c = R_{c*}^c v_{c*}`, `ω_c = R_{c*}^c ω_{c*}`, where
/// `goal_from_camera` is `R_c^{c*}`.
pub fn camera_twist(
    goal_from_camera: &UnitQuaternion<f64>,
    xi_goal: &Vector6<f64>,
) -> Vector6<f64> {
    rotate_twist(&goal_from_camera.inverse(), xi_goal)
}

/// `ξ̇_{c*}` from the camera-frame twist `ξ_c` and its derivative `ξ̇_c`, exactly:
/// with `v_{c*} = R v_c` and `Ṙ = R [ω_c]×`,
/// `v̇_{c*} = R (v̇_c + ω_c × v_c)` and `ω̇_{c*} = R ω̇_c` (since `ω_c × ω_c = 0`).
pub fn goal_acceleration_from_camera(
    goal_from_camera: &UnitQuaternion<f64>,
    xi_c: &Vector6<f64>,
    xi_c_dot: &Vector6<f64>,
) -> Vector6<f64> {
    let (v, w) = split(xi_c);
    let (v_dot, w_dot) = split(xi_c_dot);
    join(
        &(goal_from_camera * (v_dot + w.cross(&v))),
        &(goal_from_camera * w_dot),
    )
}

/// `ξ̇_c` from `ξ̇_{c*}`, the inverse of [`goal_acceleration_from_camera`]:
/// `v̇_c = Rᵀv̇_{c*} − ω_c × v_c` and `ω̇_c = Rᵀω̇_{c*}`.
pub fn camera_acceleration_from_goal(
    goal_from_camera: &UnitQuaternion<f64>,
    xi_c: &Vector6<f64>,
    xi_goal_dot: &Vector6<f64>,
) -> Vector6<f64> {
    let (v, w) = split(xi_c);
    let in_camera = rotate_twist(&goal_from_camera.inverse(), xi_goal_dot);
    let (v_dot, w_dot) = split(&in_camera);
    join(&(v_dot - w.cross(&v)), &w_dot)
}

/// The twist integrator: `ξ_{c*} + ξ̇_{c*} Δt`, the acceleration held over the control period.
pub fn integrate(xi_goal: &Vector6<f64>, xi_goal_dot: &Vector6<f64>, dt: f64) -> Vector6<f64> {
    xi_goal + xi_goal_dot * dt
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    /// The camera-frame acceleration converted to the goal frame and back is itself.
    #[test]
    fn the_camera_acceleration_round_trips_through_the_goal_frame() {
        let rotation = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
        let xi_c = Vector6::new(0.2, -0.1, 0.05, 0.3, -0.2, 0.4);
        let xi_c_dot = Vector6::new(-0.5, 0.25, 0.1, 0.7, 0.05, -0.3);
        let goal = goal_acceleration_from_camera(&rotation, &xi_c, &xi_c_dot);
        let back = camera_acceleration_from_goal(&rotation, &xi_c, &goal);
        assert!(
            (back - xi_c_dot).norm() < 1e-12,
            "{back} against {xi_c_dot}"
        );
    }

    /// Move a rigid body with a known camera-frame twist history and compare the numerically
    /// differentiated goal-frame twist with the converted acceleration.
    #[test]
    fn camera_acceleration_converts_with_the_rotating_frame_term() {
        let xi_c =
            |t: f64| Vector6::new(0.2 + 0.1 * t, -0.1, 0.05 * t * t, 0.3, -0.2 + 0.4 * t, 0.1);
        let xi_c_dot = |t: f64| Vector6::new(0.1, 0.0, 0.1 * t, 0.0, 0.4, 0.0);
        let dt = 1e-5;
        let mut pose = Isometry3::<f64>::rotation(Vector3::new(0.3, -0.5, 0.2));
        let mut t = 0.0;
        // Integrate the body twist up to t = 0.5 with small steps.
        while t < 0.5 {
            let (v, w) = split(&xi_c(t));
            pose *= Isometry3::new(v * dt, w * dt);
            t += dt;
        }
        let goal_twist = |pose: &Isometry3<f64>, t: f64| rotate_twist(&pose.rotation, &xi_c(t));
        let before = goal_twist(&pose, t);
        let (v, w) = split(&xi_c(t));
        let next = pose * Isometry3::new(v * dt, w * dt);
        let after = goal_twist(&next, t + dt);
        let numeric = (after - before) / dt;
        let exact = goal_acceleration_from_camera(&pose.rotation, &xi_c(t), &xi_c_dot(t));
        assert!(
            (numeric - exact).norm() < 1e-4,
            "numeric {numeric} vs exact {exact}"
        );
        // Without the ω × v term the difference is visible.
        let naive = rotate_twist(&pose.rotation, &xi_c_dot(t));
        assert!((numeric - naive).norm() > 1e-2);
    }

    #[test]
    fn camera_twist_inverts_the_rotation() {
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 1.0, -0.4));
        let xi = Vector6::new(1.0, 2.0, 3.0, -0.1, 0.2, 0.3);
        let back = rotate_twist(&r, &camera_twist(&r, &xi));
        assert!((back - xi).norm() < 1e-12);
    }
}
