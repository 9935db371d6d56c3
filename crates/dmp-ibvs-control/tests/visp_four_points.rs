//! The servo laws against ViSP's own: ViSP's 4-point benchmark (its tutorial-boost-vs: a 0.2 m
//! square, vpSimulatorCamera at 40 ms, stopped when ‖e‖² < 10⁻⁴) run with this crate's
//! velocity laws on a camera simulated as vpSimulatorCamera does (the exponential map of the
//! saturated twist), compared with what ViSP 3.5 printed for the same cases:
//! `benches/visp/compare_laws.expected`, written by `make visp-compare` from
//! `benches/visp/compare_laws.cpp` (which then runs this test on the fresh output).
//!
//! Every case must take ViSP's number of iterations and send ViSP's first command to 1e-12
//! relative (the worst is 1.4e-13). ViSP's documentation gives two of them: 191 iterations with the constant gain,
//! 91 with the adaptive one (IBVS at the current features).

use dmp_ibvs_control::features::{FeatureVector, POINTS};
use dmp_ibvs_control::ibvs::pseudo_inverse;
use dmp_ibvs_control::pose::skew;
use dmp_ibvs_control::servo::{
    self, AdaptiveGain, DepthSource, InteractionAt, ServoLaw, ServoSpec, pose_based,
};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3, Vector6};

/// ViSP's `vpHomogeneousMatrix(tx, ty, tz, θux, θuy, θuz)`.
fn visp_pose(t: [f64; 3], theta_u: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(Vector3::from(theta_u)),
    )
}

/// `vpExponentialMap::direct(v, dt)`: the SE(3) exponential of the twist held for `dt`.
fn exponential(v: &Vector6<f64>, dt: f64) -> Isometry3<f64> {
    let (linear, angular) = (v.fixed_rows::<3>(0) * dt, v.fixed_rows::<3>(3) * dt);
    let theta = angular.norm();
    let w = skew(&angular.into_owned());
    let translation = if theta < 1e-12 {
        linear.into_owned()
    } else {
        let a = (1.0 - theta.cos()) / (theta * theta);
        let b = (theta - theta.sin()) / (theta * theta * theta);
        (Matrix3::identity() + a * w + b * w * w) * linear
    };
    Isometry3::from_parts(
        Translation3::from(translation),
        UnitQuaternion::from_scaled_axis(angular.into_owned()),
    )
}

/// `vpRobot::saturateVelocities` with vpSimulatorCamera's limits, 1 m/s and 90°/s: the twist
/// scaled as a whole so that no axis exceeds its limit.
fn saturated(v: &Vector6<f64>) -> Vector6<f64> {
    let limits = [
        1.0,
        1.0,
        1.0,
        90f64.to_radians(),
        90f64.to_radians(),
        90f64.to_radians(),
    ];
    let scale = v
        .iter()
        .zip(limits)
        .map(|(v, limit)| {
            if v.abs() > limit {
                limit / v.abs()
            } else {
                1.0
            }
        })
        .fold(1.0, f64::min);
    v * scale
}

const CORNERS: [[f64; 3]; POINTS] = [
    [-0.1, -0.1, 0.0],
    [0.1, -0.1, 0.0],
    [0.1, 0.1, 0.0],
    [-0.1, 0.1, 0.0],
];

/// The points' normalised coordinates and depths seen from `camera_from_object`.
fn features(camera_from_object: &Isometry3<f64>) -> (FeatureVector, [f64; POINTS]) {
    let mut s = FeatureVector::zeros();
    let mut depths = [0.0; POINTS];
    for (j, corner) in CORNERS.iter().enumerate() {
        let p = camera_from_object * Point3::from(*corner);
        s[2 * j] = p.x / p.z;
        s[2 * j + 1] = p.y / p.z;
        depths[j] = p.z;
    }
    (s, depths)
}

/// The task error and `L̂⁺e` of `spec`'s law at `camera_from_object`.
fn task(
    spec: &ServoSpec,
    camera_from_object: &Isometry3<f64>,
    goal_from_object: &Isometry3<f64>,
) -> (Vec<f64>, Vector6<f64>) {
    match spec.law {
        ServoLaw::Ibvs => {
            let (s, depths) = features(camera_from_object);
            let (s_star, z_star) = features(goal_from_object);
            let l = servo::ibvs_interaction(spec, &s, &s_star, &z_star, Some(&depths));
            let e = s - s_star;
            (e.iter().copied().collect(), pseudo_inverse(&l) * e)
        }
        ServoLaw::Pbvs => {
            let task = pose_based::pbvs(&(goal_from_object * camera_from_object.inverse()));
            (task.error.iter().copied().collect(), task.twist_to_goal())
        }
        ServoLaw::TwoHalfD => {
            let task = pose_based::two_half_d(camera_from_object, goal_from_object)
                .expect("the object is in front");
            (task.error.iter().copied().collect(), task.twist_to_goal())
        }
    }
}

/// ViSP's loop with `spec`'s velocity law: the iterations before ‖e‖² < 10⁻⁴ and the first
/// command.
fn servo_loop(spec: &ServoSpec) -> (usize, Vector6<f64>) {
    let goal_from_object = visp_pose([0.0, 0.0, 0.75], [0.0; 3]);
    let start = [10f64.to_radians(), -10f64.to_radians(), 50f64.to_radians()];
    let camera_from_object_at_start = visp_pose([0.15, -0.1, 1.0], start);
    // The world is the camera's start, as vpSimulatorCamera's identity wMc.
    let world_from_object = camera_from_object_at_start;
    let mut world_from_camera = Isometry3::identity();
    let mut first = None;
    for iteration in 0..2000 {
        let camera_from_object = world_from_camera.inverse() * world_from_object;
        let (e, twist_to_goal) = task(spec, &camera_from_object, &goal_from_object);
        let lambda = servo::gain(0.5, spec.adaptive_gain.as_ref(), &twist_to_goal);
        let v = servo::velocity(&twist_to_goal, lambda);
        first.get_or_insert(v);
        world_from_camera *= exponential(&saturated(&v), 0.040);
        if e.iter().map(|e| e * e).sum::<f64>() < 1e-4 {
            return (iteration, first.expect("set"));
        }
    }
    panic!("{spec:?} did not converge in 2000 iterations");
}

/// One line of ViSP's output: the case, its gain, iterations and first command.
struct Expected {
    spec: ServoSpec,
    name: String,
    iterations: usize,
    v0: Vector6<f64>,
}

fn expected() -> Vec<Expected> {
    let text = include_str!("../../../benches/visp/compare_laws.expected");
    let adaptive = AdaptiveGain {
        at_zero: 4.0,
        at_infinity: 0.4,
        slope_at_zero: 30.0,
    };
    text.lines()
        .map(|line| {
            let words: Vec<&str> = line.split_whitespace().collect();
            let (law, interaction, depth) = match words[1] {
                "ibvs_current" => (
                    ServoLaw::Ibvs,
                    InteractionAt::Current,
                    DepthSource::Estimated,
                ),
                "ibvs_desired" => (ServoLaw::Ibvs, InteractionAt::Desired, DepthSource::ZStar),
                "ibvs_mean" => (ServoLaw::Ibvs, InteractionAt::Mean, DepthSource::Estimated),
                "pbvs" => (ServoLaw::Pbvs, InteractionAt::Current, DepthSource::ZStar),
                "2.5d" => (
                    ServoLaw::TwoHalfD,
                    InteractionAt::Current,
                    DepthSource::ZStar,
                ),
                other => panic!("compare_laws.expected: unknown case `{other}` in `{line}`"),
            };
            let number = |k: usize| -> f64 {
                words[k]
                    .parse()
                    .unwrap_or_else(|_| panic!("compare_laws.expected: `{}` in `{line}`", words[k]))
            };
            Expected {
                spec: ServoSpec {
                    law,
                    interaction,
                    depth,
                    adaptive_gain: (words[3] == "adaptive").then_some(adaptive),
                },
                name: format!("{} {}", words[1], words[3]),
                iterations: number(5) as usize,
                v0: Vector6::from_fn(|i, _| number(7 + i)),
            }
        })
        .collect()
}

#[test]
fn every_law_takes_visps_iterations_and_sends_its_first_command() {
    let cases = expected();
    assert_eq!(cases.len(), 10, "five laws, each with both gains");
    for case in &cases {
        let (iterations, v0) = servo_loop(&case.spec);
        let relative = (v0 - case.v0).amax() / case.v0.amax();
        println!(
            "{:22} ours {iterations:4} ViSP {:4}  first command off by {relative:.1e}",
            case.name, case.iterations
        );
        assert!(
            relative < 1e-12,
            "{}: first command {v0} vs ViSP's {}",
            case.name,
            case.v0
        );
        assert_eq!(iterations, case.iterations, "{}: iterations", case.name);
    }
}

/// ViSP's documentation (tutorial-boost-vs.dox): 191 iterations with λ = 0.5, 91 with
/// λ(0) = 4, λ(∞) = 0.4, λ'(0) = 30, IBVS at the current features.
#[test]
fn the_documented_counts_are_visps_and_ours() {
    let cases = expected();
    let count = |name: &str| {
        let case = cases
            .iter()
            .find(|c| c.name == name)
            .expect("in the output");
        (case.iterations, servo_loop(&case.spec).0)
    };
    assert_eq!(count("ibvs_current constant"), (191, 191));
    assert_eq!(count("ibvs_current adaptive"), (91, 91));
}
