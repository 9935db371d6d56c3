//! The pose-based laws: position-based (PBVS) and 2½D visual servoing, each a task `e` with
//! its interaction matrix `L_e` (`ė = L_e ξ_c`, `ξ_c = [v_c; ω_c]` the camera's twist in its own
//! frame, as everywhere in this crate), from the target's pose estimated in the camera.
//!
//! - **PBVS** (Chaumette & Hutchinson 2006, §V-A; ViSP's `vpFeatureTranslation::cdMc` with
//!   `vpFeatureThetaU::cdRc`): `s = (t, θu)` of `T_c^{c*}`, `s* = 0`,
//!   `L_e = [[R_c^{c*}, 0], [0, L_θu]]`. Its velocity law `ξ_c = −λ L_e^{-1} e` is
//!   `v_c = −λ R_c^{c*ᵀ} t`, `ω_c = −λ θu`: the camera's origin goes to the goal's on a straight
//!   line.
//! - **2½D** (Malis, Chaumette & Boudet 1999; ViSP's `vpFeaturePoint`, `vpFeatureDepth` and
//!   `vpFeatureThetaU::cdRc`): the target's origin seen as the point `(x, y)` at depth `Z`,
//!   `e = (x − x*, y − y*, log(Z/Z*), θu)` with θu of `R_c^{c*}`,
//!   `L_e = [[L_p], [0, L_θu]]`, `L_p` the point's two rows of (eq:Li) and the depth's
//!   `[0, 0, −1/Z, −y, x, 0]`.
//!
//! `L_θu = I₃ + [θu/2]× + (1 − sinc θ / sinc²(θ/2)) [u]²×` for θu of `R_c^{c*}` (Malis 1998;
//! ViSP `vpFeatureThetaU::interaction`).
//!
//! The velocity law is [`crate::servo::velocity`] of [`PoseTask::twist_to_goal`]. The acceleration
//! form the switched system needs, [`crate::servo::acceleration`], turns the velocity law into a second-order
//! one as the paper turns velocity IBVS into (eq:IBVS_control):
//! `ξ̇_c = L_e^{-1}(−k_p e − k_v ė)` with `ė = L_e ξ_c`, the task's rate from the camera's own
//! twist (the pose estimate's rate is not differenced: its noise would be), so
//! `ξ̇_c = −k_p L_e^{-1} e − k_v ξ_c`.

use crate::pose::skew;
use nalgebra::{Isometry3, Matrix3, Matrix6, Vector3, Vector6};

/// A six-dimensional task: its error and interaction matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseTask {
    /// `e = s − s*`.
    pub error: Vector6<f64>,
    /// `L_e`, with `ė = L_e ξ_c`.
    pub interaction: Matrix6<f64>,
}

impl PoseTask {
    /// `L_e^{-1} e`: the twist that removes the error in one second at unit gain, the quantity
    /// whose infinity norm ViSP's adaptive gain reads. `L_e` is invertible but at θ = 2π (never
    /// reached: θ ≤ π) and for a point at `Z = 0` (refused by [`two_half_d`]); a singular one
    /// gives its pseudo-inverse's, and a zero twist if even the SVD fails.
    pub fn twist_to_goal(&self) -> Vector6<f64> {
        match self.interaction.try_inverse() {
            Some(inverse) => inverse * self.error,
            None => self
                .interaction
                .pseudo_inverse(1e-12)
                .map(|p| p * self.error)
                .unwrap_or_default(),
        }
    }
}

/// `L_θu` for θu of `R_c^{c*}` (the rotation from the camera to the goal frame).
pub fn theta_u_interaction(theta_u: &Vector3<f64>) -> Matrix3<f64> {
    let theta = theta_u.norm();
    let mut l = Matrix3::identity() + skew(&(theta_u / 2.0));
    if theta >= 1e-6 {
        let u = skew(&(theta_u / theta));
        let sinc = |a: f64| a.sin() / a;
        l += (1.0 - sinc(theta) / sinc(theta / 2.0).powi(2)) * u * u;
    }
    l
}

/// PBVS's task for the camera at `goal_from_camera` (`T_c^{c*}`).
pub fn pbvs(goal_from_camera: &Isometry3<f64>) -> PoseTask {
    let t = goal_from_camera.translation.vector;
    let theta_u = goal_from_camera.rotation.scaled_axis();
    let mut interaction = Matrix6::zeros();
    interaction
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(goal_from_camera.rotation.to_rotation_matrix().matrix());
    interaction
        .fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&theta_u_interaction(&theta_u));
    PoseTask {
        error: Vector6::new(t.x, t.y, t.z, theta_u.x, theta_u.y, theta_u.z),
        interaction,
    }
}

/// 2½D's task for the target at `camera_from_target` (`T_t^c`, estimated) and at
/// `goal_from_target` (`T_t^{c*}`, where the goal camera sees it); none when the target's
/// origin is not in front of either camera.
pub fn two_half_d(
    camera_from_target: &Isometry3<f64>,
    goal_from_target: &Isometry3<f64>,
) -> Option<PoseTask> {
    let p = camera_from_target.translation.vector;
    let p_star = goal_from_target.translation.vector;
    if p.z <= 0.0 || p_star.z <= 0.0 {
        return None;
    }
    let (x, y, z) = (p.x / p.z, p.y / p.z, p.z);
    let goal_from_camera = goal_from_target * camera_from_target.inverse();
    let theta_u = goal_from_camera.rotation.scaled_axis();
    let rows = [
        [-1.0 / z, 0.0, x / z, x * y, -(1.0 + x * x), y],
        [0.0, -1.0 / z, y / z, 1.0 + y * y, -x * y, -x],
        [0.0, 0.0, -1.0 / z, -y, x, 0.0],
    ];
    let mut interaction = Matrix6::zeros();
    for (r, row) in rows.iter().enumerate() {
        for (c, value) in row.iter().enumerate() {
            interaction[(r, c)] = *value;
        }
    }
    interaction
        .fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&theta_u_interaction(&theta_u));
    let error = Vector6::new(
        x - p_star.x / p_star.z,
        y - p_star.y / p_star.z,
        (z / p_star.z).ln(),
        theta_u.x,
        theta_u.y,
        theta_u.z,
    );
    Some(PoseTask { error, interaction })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::placed;
    use nalgebra::{Translation3, UnitQuaternion};

    /// The camera moved by the twist `xi_c` (its own frame) for `dt`: `T_{c'}^{c} = exp(ξ dt)`,
    /// to first order in `dt` and exact enough for a central difference.
    fn moved(pose_of_camera: &Isometry3<f64>, xi_c: &Vector6<f64>, dt: f64) -> Isometry3<f64> {
        let step = Isometry3::from_parts(
            Translation3::from(xi_c.fixed_rows::<3>(0) * dt),
            UnitQuaternion::from_scaled_axis(xi_c.fixed_rows::<3>(3) * dt),
        );
        pose_of_camera * step
    }

    fn starts() -> Vec<Isometry3<f64>> {
        vec![
            placed([0.15, -0.1, 0.25], [0.17, -0.17, 0.87]),
            placed([-0.1, 0.05, -0.1], [0.5, 0.3, -2.0]),
            placed([0.01, 0.0, 0.02], [0.0, 0.0, 3.0]),
        ]
    }

    fn twists() -> Vec<Vector6<f64>> {
        vec![
            Vector6::new(0.1, -0.2, 0.05, 0.0, 0.0, 0.0),
            Vector6::new(0.0, 0.0, 0.0, 0.3, -0.1, 0.2),
            Vector6::new(-0.05, 0.1, 0.2, -0.4, 0.25, 0.1),
        ]
    }

    /// `ė = L_e ξ_c` for both tasks: the interaction matrices against a central difference of
    /// the errors along each of three twists, from poses up to θ = 3 rad.
    #[test]
    fn each_interaction_matrix_is_the_rate_of_its_error_along_a_twist() {
        let goal_from_target = placed([0.02, -0.01, 0.5], [0.1, -0.05, 0.3]);
        let h = 1e-6;
        for goal_from_camera in starts() {
            for xi in twists() {
                let (after, before) = (
                    moved(&goal_from_camera, &xi, h),
                    moved(&goal_from_camera, &xi, -h),
                );
                let rate = (pbvs(&after).error - pbvs(&before).error) / (2.0 * h);
                let predicted = pbvs(&goal_from_camera).interaction * xi;
                assert!(
                    (rate - predicted).amax() < 1e-6,
                    "PBVS at {goal_from_camera}: {rate} vs {predicted}"
                );
                let camera_from_target = |pose: &Isometry3<f64>| pose.inverse() * goal_from_target;
                let task = |pose: &Isometry3<f64>| {
                    two_half_d(&camera_from_target(pose), &goal_from_target)
                        .expect("the target is in front")
                };
                let rate = (task(&after).error - task(&before).error) / (2.0 * h);
                let predicted = task(&goal_from_camera).interaction * xi;
                assert!(
                    (rate - predicted).amax() < 1e-6,
                    "2½D at {goal_from_camera}: {rate} vs {predicted}"
                );
            }
        }
    }

    /// PBVS's velocity law in closed form: `v = −λ Rᵀ t`, `ω = −λ θu`; both tasks vanish at
    /// the goal.
    #[test]
    fn pbvs_moves_the_camera_straight_to_the_goal_and_both_tasks_vanish_there() {
        for goal_from_camera in starts() {
            let v = crate::servo::velocity(&pbvs(&goal_from_camera).twist_to_goal(), 0.5);
            let t = goal_from_camera.translation.vector;
            let straight = -0.5 * (goal_from_camera.rotation.inverse() * t);
            let turn = -0.5 * goal_from_camera.rotation.scaled_axis();
            assert!((v.fixed_rows::<3>(0) - straight).amax() < 1e-12, "{v}");
            assert!((v.fixed_rows::<3>(3) - turn).amax() < 1e-12, "{v}");
        }
        let goal_from_target = placed([0.02, -0.01, 0.5], [0.1, -0.05, 0.3]);
        let at_goal = two_half_d(&goal_from_target, &goal_from_target).expect("in front");
        assert!(at_goal.error.amax() < 1e-15, "{}", at_goal.error);
        assert!(pbvs(&Isometry3::identity()).error.amax() < 1e-15);
        let behind = placed([0.0, 0.0, -0.5], [0.0, 0.0, 0.0]);
        assert!(two_half_d(&behind, &goal_from_target).is_none());
    }
}
