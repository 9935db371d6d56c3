//! Kinematics come from the simulated multibody: the camera pose against the published
//! description, and the camera Jacobian against finite differences of the simulated pose; the
//! joint velocity servos realise the resolved-rate command.

use dmp_ibvs::closed_loop::Simulation;
use dmp_ibvs::scene;
use dmp_ibvs::world::World;
use dmp_ibvs::world::arm::JointVector;
use dmp_ibvs_control::controller::Controller;
use nalgebra::{Matrix4, Vector6};
use std::path::Path;

fn world() -> World {
    let scene = scene::load(Path::new("scenes/exp1.toml")).expect("exp1 scene");
    World::new(&scene).expect("world")
}

#[test]
fn camera_pose_at_zero_matches_the_published_description() {
    let mut world = world();
    world.set_configuration(&JointVector::zeros(7));
    let base_from_camera = world.world_from_base.inverse() * world.arm_state().world_from_camera;
    // baxter-facts.md, "Self-check at q = 0".
    let expected = Matrix4::new(
        -0.707108, -0.000000, 0.707105, 0.816805, //
        -0.707105, -0.000000, -0.707108, -0.994837, //
        0.000000, -1.000000, 0.000000, 0.282726, //
        0.0, 0.0, 0.0, 1.0,
    );
    let error = (base_from_camera.to_homogeneous() - expected).abs().max();
    assert!(
        error < 1e-5,
        "max |Δ| = {error}\n{}",
        base_from_camera.to_homogeneous()
    );
}

#[test]
fn useful_configuration_looks_down_as_documented() {
    let mut world = world();
    world.set_configuration(&JointVector::from_row_slice(&[
        0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0,
    ]));
    let base_from_camera = world.world_from_base.inverse() * world.arm_state().world_from_camera;
    let t = base_from_camera.translation.vector;
    assert!(
        (t - nalgebra::Vector3::new(0.617, -0.795, 0.200)).norm() < 1e-3,
        "{t}"
    );
    let z = base_from_camera.rotation * nalgebra::Vector3::z();
    assert!(
        (z - nalgebra::Vector3::new(0.078, -0.078, -0.994)).norm() < 2e-3,
        "{z}"
    );
}

#[test]
fn camera_jacobian_matches_finite_differences_of_the_simulated_pose() {
    let mut world = world();
    let q0 = JointVector::from_row_slice(&[0.2, -0.6, 0.3, 0.9, -0.4, 1.0, 0.5]);
    world.set_configuration(&q0);
    let state = world.arm_state();
    let h = 1e-3;
    for j in 0..7 {
        let mut plus = q0.clone();
        plus[j] += h;
        let mut minus = q0.clone();
        minus[j] -= h;
        world.set_configuration(&plus);
        let p = world.arm_state().world_from_camera;
        world.set_configuration(&minus);
        let m = world.arm_state().world_from_camera;
        let linear = (p.translation.vector - m.translation.vector) / (2.0 * h);
        let angular = (p.rotation * m.rotation.inverse()).scaled_axis() / (2.0 * h);
        let numeric = Vector6::new(
            linear.x, linear.y, linear.z, angular.x, angular.y, angular.z,
        );
        let analytic = state.jacobian.column(j).into_owned();
        let error = (numeric - analytic).norm();
        assert!(
            error < 2e-3 * analytic.norm().max(0.1),
            "joint {j}: numeric {numeric:?} vs Jacobian {analytic:?} (|Δ| = {error})"
        );
    }
}

#[test]
fn the_joint_servos_realise_the_commanded_rates_over_experiment_1() {
    let mut scene = scene::load(Path::new("scenes/exp1.toml")).expect("exp1 scene");
    scene.features = scene::FeatureSource::Projected;
    let steps = (scene.duration * scene.rates.control_hz) as usize;
    let mut sim = Simulation::new(scene, Controller::Switched).expect("simulation");
    let mut commanded: Option<JointVector> = None;
    let (mut worst, mut sum, mut fastest) = (0.0_f64, 0.0, 0.0_f64);
    for _ in 0..steps {
        let record = sim.step().expect("step");
        // q̇ read at the start of a step is what the servos made of the last step's command.
        if let Some(command) = commanded {
            let error = (&record.arm.qdot - command).amax();
            worst = worst.max(error);
            sum += error;
        }
        fastest = fastest.max(record.qdot_command.amax());
        commanded = Some(record.qdot_command);
    }
    // The arm moves: the largest commanded joint rate is 0.15 rad/s.
    assert!(
        fastest > 0.1,
        "the fastest commanded joint rate is {fastest} rad/s"
    );
    let mean = sum / (steps - 1) as f64;
    println!("|q̇ − q̇_command|∞: worst {worst:.2e}, mean {mean:.2e} rad/s; fastest {fastest:.2}");
    // Measured with 2 solver substeps: worst 4.4e-3, mean 1.1e-4 rad/s (1 substep: 8.5e-3).
    assert!(worst < 0.006, "worst servo tracking error {worst} rad/s");
    assert!(mean < 2e-4, "mean servo tracking error {mean} rad/s");
}

/// The UR5e's published standard Denavit–Hartenberg table (`a`, `d`, `α` per joint, metres and
/// radians; Universal Robots, "DH parameters for calculations of kinematics and dynamics", as in
/// `../shared/ur5e-facts.md`), independent of the URDF written from it.
const UR5E_DH: [(f64, f64, f64); 6] = [
    (0.0, 0.1625, std::f64::consts::FRAC_PI_2),
    (-0.425, 0.0, 0.0),
    (-0.3922, 0.0, 0.0),
    (0.0, 0.1333, std::f64::consts::FRAC_PI_2),
    (0.0, 0.0997, -std::f64::consts::FRAC_PI_2),
    (0.0, 0.0996, 0.0),
];

/// Standard DH: base → flange is Π Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i).
fn ur5e_base_from_flange(q: &[f64]) -> Matrix4<f64> {
    UR5E_DH
        .iter()
        .zip(q)
        .fold(Matrix4::identity(), |t, (&(a, d, alpha), &theta)| {
            let (ct, st, ca, sa) = (theta.cos(), theta.sin(), alpha.cos(), alpha.sin());
            t * Matrix4::new(
                ct,
                -st * ca,
                st * sa,
                a * ct, //
                st,
                ct * ca,
                -ct * sa,
                a * st, //
                0.0,
                sa,
                ca,
                d, //
                0.0,
                0.0,
                0.0,
                1.0,
            )
        })
}

#[test]
fn the_ur5e_camera_pose_from_the_multibody_matches_the_published_dh_table() {
    let scene = scene::load(Path::new("scenes/ur5e.toml")).expect("ur5e scene");
    let flange_from_camera = scene.robot.link_from_camera().to_homogeneous();
    let mut world = World::new(&scene).expect("world");
    assert_eq!(world.arm.joints.len(), 6);
    let mut rng = dmp_ibvs_control::rng::Rng::new(11);
    let mut worst = (0.0_f64, 0.0_f64);
    for _ in 0..50 {
        let q: Vec<f64> = (0..6)
            .map(|_| std::f64::consts::PI * (2.0 * rng.uniform() - 1.0))
            .collect();
        world.set_configuration(&JointVector::from_row_slice(&q));
        let simulated = (world.world_from_base.inverse() * world.arm_state().world_from_camera)
            .to_homogeneous();
        let expected = ur5e_base_from_flange(&q) * flange_from_camera;
        let position =
            (simulated.fixed_view::<3, 1>(0, 3) - expected.fixed_view::<3, 1>(0, 3)).norm();
        let rotation =
            (simulated.fixed_view::<3, 3>(0, 0) - expected.fixed_view::<3, 3>(0, 0)).amax();
        worst = (worst.0.max(position), worst.1.max(rotation));
    }
    println!(
        "UR5e camera pose vs DH: worst {:.2e} m, {:.2e} in the rotation",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-6, "position error {} m", worst.0);
    assert!(worst.1 < 1e-6, "rotation error {}", worst.1);
}
