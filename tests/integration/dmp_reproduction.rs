//! The fitted DMP (eq:Optimization) reproduces the shipped demonstration from its start, and
//! the shipped demonstrations are what the project's own generator makes from their scenes.

use dmp_ibvs::closed_loop::demonstration_for;
use dmp_ibvs::scene;
use dmp_ibvs_control::demonstration::Demonstration;
use dmp_ibvs_control::dmp;
use nalgebra::Vector3;
use std::path::Path;

#[test]
fn dmp_reproduces_its_demonstration_within_1mm_and_half_a_degree() {
    let scene = scene::load(Path::new("scenes/exp1.toml")).expect("scene");
    let demo = Demonstration::read(&scene.dmp.demonstration).expect("shipped demonstration");
    let weights = scene.dmp.fit(&demo).expect("fit");
    let dt = 1e-3;
    let duration = demo.samples.last().map_or(0.0, |s| s.t);
    let steps = (duration / dt).round() as usize;
    let first = &demo.samples[0];
    let trajectory = dmp::rollout(&weights, first.e_p, first.xi, dt, steps);
    let (mut position, mut orientation, mut count) = (0.0, 0.0, 0.0);
    for sample in &demo.samples {
        let k = (sample.t / dt).round() as usize;
        let rolled = trajectory[k];
        let dp = rolled.fixed_rows::<3>(0) - sample.e_p.fixed_rows::<3>(0);
        let q_roll =
            dmp_ibvs_control::pose::quaternion_exp2(&rolled.fixed_rows::<3>(3).into_owned());
        let q_demo =
            dmp_ibvs_control::pose::quaternion_exp2(&sample.e_p.fixed_rows::<3>(3).into_owned());
        position += dp.norm_squared();
        orientation += q_roll.angle_to(&q_demo).powi(2);
        count += 1.0;
    }
    let rms_position = (position / count).sqrt();
    let rms_orientation = (orientation / count).sqrt().to_degrees();
    assert!(rms_position <= 1e-3, "RMS position error {rms_position} m");
    assert!(
        rms_orientation <= 0.5,
        "RMS orientation error {rms_orientation}°"
    );
}

#[test]
fn shipped_demonstrations_are_the_generators_output() {
    for file in ["scenes/exp1.toml", "scenes/exp3_walls.toml"] {
        let scene = scene::load(Path::new(file)).expect("scene");
        let shipped = Demonstration::read(&scene.dmp.demonstration).expect("shipped demonstration");
        let regenerated = demonstration_for(&scene, None, scene.dmp.tau, 50.0).expect("generate");
        assert_eq!(shipped.len(), regenerated.len(), "{file}");
        // The CSV keeps 10 significant digits.
        for (a, b) in shipped.samples.iter().zip(&regenerated.samples) {
            assert!((a.t - b.t).abs() < 1e-6);
            assert!((a.e_p - b.e_p).norm() < 1e-8, "{file}: t = {}", a.t);
            assert!((a.xi - b.xi).norm() < 1e-8, "{file}: t = {}", a.t);
            assert!((a.xi_dot - b.xi_dot).norm() < 1e-8, "{file}: t = {}", a.t);
        }
    }
}

#[test]
fn demonstration_ends_at_rest_on_the_goal() {
    let scene = scene::load(Path::new("scenes/exp1.toml")).expect("scene");
    let demo = Demonstration::read(&scene.dmp.demonstration).expect("shipped demonstration");
    let last = demo.samples.last().expect("samples");
    assert!(last.e_p.norm() < 1e-9 && last.xi.norm() < 1e-9 && last.xi_dot.norm() < 1e-9);
    // Velocities are the derivatives of the poses (central differences).
    for w in demo.samples.windows(3).step_by(97) {
        let dt = w[2].t - w[0].t;
        let dp: Vector3<f64> = (w[2].e_p.fixed_rows::<3>(0) - w[0].e_p.fixed_rows::<3>(0)) / dt;
        assert!(
            (dp - w[1].xi.fixed_rows::<3>(0)).norm() < 1e-4,
            "t = {}",
            w[1].t
        );
    }
}
