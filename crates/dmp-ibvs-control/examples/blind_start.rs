//! The switched controller on a plant of your own, without the simulator: a camera that flies
//! where its commanded twist takes it, four target points seen through a pinhole, and a start
//! from which none of them is in view. The DMP, taught by one demonstration, brings the camera
//! towards the goal it was taught; once the points are usable IBVS takes over and converges on
//! the target, which has moved 4 cm since the demonstration (the paper's Experiment 3).
//!
//! `cargo run -p dmp-ibvs-control --example blind_start` (exits non-zero unless it converges).

use dmp_ibvs_control::controller::{Camera, CameraPose, Goal, Input, Params, SwitchedController};
use dmp_ibvs_control::demonstration::Demonstration;
use dmp_ibvs_control::dmp::{self, Gains};
use dmp_ibvs_control::features::{FeatureVector, POINTS};
use dmp_ibvs_control::supervisor::Mode;
use dmp_ibvs_control::twist;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3, Vector6};

/// Control rate, Hz; the camera gives a frame every fourth step (30 Hz).
const CONTROL_HZ: f64 = 120.0;
const FRAME_EVERY: u64 = 4;
/// The pinhole's focal length, px, and its field of view in normalised coordinates (a
/// 640 × 420 image).
const FOCAL_PX: f64 = 407.0;
const HALF_FIELD: [f64; 2] = [0.78, 0.51];

/// A square of side 10 cm centred at `centre`, in the plane z = 0 of the world.
fn target(centre: Vector3<f64>) -> [Point3<f64>; POINTS] {
    [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
        .map(|(x, y)| Point3::from(centre + Vector3::new(0.05 * x, 0.05 * y, 0.0)))
}

/// The camera's features of `points`, when all of them are in front of it and in view, with
/// their depths.
fn project(
    world_from_camera: &Isometry3<f64>,
    points: &[Point3<f64>; POINTS],
) -> Option<(FeatureVector, [f64; POINTS])> {
    let mut s = FeatureVector::zeros();
    let mut depths = [0.0; POINTS];
    for (j, p) in points.iter().enumerate() {
        let p = world_from_camera.inverse() * p;
        let (x, y) = (p.x / p.z, p.y / p.z);
        if p.z <= 0.0 || x.abs() > HALF_FIELD[0] || y.abs() > HALF_FIELD[1] {
            return None;
        }
        (s[2 * j], s[2 * j + 1], depths[j]) = (x, y, p.z);
    }
    Some((s, depths))
}

/// A camera 0.4 m above `centre`, looking straight down at it (image x along world x).
fn looking_down_at(centre: Vector3<f64>) -> Isometry3<f64> {
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    Isometry3::from_parts(
        Translation3::from(centre + Vector3::new(0.0, 0.0, 0.4)),
        down,
    )
}

/// Teach the DMP, run 40 s of the loop, and say whether the camera reached the moved target.
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Where the demonstration was taught (the target at the origin) and where the target is.
    let taught_goal = looking_down_at(Vector3::zeros());
    let points = target(Vector3::new(0.03, -0.025, 0.0));
    let true_goal = looking_down_at(Vector3::new(0.03, -0.025, 0.0));
    // A start 45 cm to the side and higher, turned away: no point in view.
    let start = Isometry3::from_parts(
        Translation3::new(0.45, 0.3, 0.75),
        taught_goal.rotation * UnitQuaternion::from_euler_angles(0.5, -0.4, 0.6),
    );
    assert!(project(&start, &points).is_none(), "a blind start");

    // Teach the DMP once: a minimum-jerk demonstration from the start to the taught goal.
    let gains = Gains::PAPER;
    let goal_from_start = taught_goal.inverse() * start;
    let via = goal_from_start.translation.vector / 2.0 + Vector3::new(0.0, 0.0, -0.08);
    let demonstration = Demonstration::minimum_jerk(&goal_from_start, &via, gains.tau, 50.0)?;
    let weights = dmp::fit(&demonstration, gains, 30, 30)?;

    // The goal features: what the camera sees of the target from its goal pose.
    let (s_star, z_star) = project(&true_goal, &points).ok_or("the goal sees the target")?;
    // The points are given in world, so the target's frame is the world's.
    let goal = Goal {
        s_star,
        z_star,
        goal_from_target: true_goal.inverse(),
    };
    let mut controller = SwitchedController::new(Params::paper(FOCAL_PX), weights, goal)?;

    // The loop a robot runs: features (or none) in, a twist to command out.
    let dt = 1.0 / CONTROL_HZ;
    let (mut camera, mut twist_in_goal) = (start, Vector6::zeros());
    let mut switches = Vec::new();
    for k in 0..(40.0 * CONTROL_HZ) as u64 {
        let frame = match (k % FRAME_EVERY == 0, project(&camera, &points)) {
            (false, _) => Camera::NoNewFrame,
            (true, Some((s, _))) => Camera::Found(s),
            (true, None) => Camera::NotFound,
        };
        let out = controller.step(&Input {
            t: k as f64 * dt,
            dt,
            pose: CameraPose::in_goal_frame(taught_goal.inverse() * camera),
            twist: twist_in_goal,
            camera: frame,
        });
        if let Some(reason) = out.switch {
            switches.push((k as f64 * dt, reason));
        }
        // The plant: the camera moves by the commanded twist (taught-goal frame → world).
        twist_in_goal = out.twist;
        let in_world = twist::rotate_twist(&taught_goal.rotation, &twist_in_goal);
        let v = Vector3::new(in_world[0], in_world[1], in_world[2]);
        let w = Vector3::new(in_world[3], in_world[4], in_world[5]);
        camera = Isometry3::from_parts(
            Translation3::from(camera.translation.vector + v * dt),
            UnitQuaternion::from_scaled_axis(w * dt) * camera.rotation,
        );
        if k as f64 * dt > 39.0 && out.mode != Mode::Ibvs {
            return Err("IBVS should be running at the end".into());
        }
    }
    let error = true_goal.inverse() * camera;
    let (position, angle) = (error.translation.vector.norm(), error.rotation.angle());
    for (t, reason) in &switches {
        println!("switch at {t:.3} s: {reason:?} (to {:?})", reason.to());
    }
    println!("after 40 s: {position:.2e} m and {angle:.2e} rad from the goal");
    if position > 1e-3 || angle > 1e-2 {
        return Err(format!("did not converge: {position} m, {angle} rad").into());
    }
    Ok(())
}
