//! What is logged once (or only when it changes): geometry of the arm, table, marker, fixtures,
//! the camera models and the series names.

use super::{TelemetryError, points2d, transform};
use crate::closed_loop::Simulation;
use crate::world::{Fixture, Role};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rerun::RecordingStream;

fn quaternion(q: &UnitQuaternion<f64>) -> rerun::Quaternion {
    let q = q.quaternion();
    rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

fn center(iso: &Isometry3<f64>) -> [f32; 3] {
    let t = iso.translation.vector;
    [t.x as f32, t.y as f32, t.z as f32]
}

fn named_series(rec: &RecordingStream, path: &str, names: &[&str]) -> Result<(), TelemetryError> {
    rec.log_static(
        path,
        &rerun::SeriesLines::new().with_names(names.iter().copied()),
    )?;
    Ok(())
}

/// Log the static part of the scene.
pub fn log(rec: &RecordingStream, sim: &Simulation) -> Result<(), TelemetryError> {
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    rec.log_static("world/robot/base", &transform(&sim.world.world_from_base))?;
    for link in sim.world.arm.links.iter().filter(|_| sim.world.arm_present) {
        log_link_shapes(rec, sim, &link.name, &link.colliders)?;
    }
    let marker = &sim.marker;
    let h = (marker.side / 2.0) as f32;
    // The quiet zone is one cell wide around the black square.
    let cells = marker.cells() as f32;
    let quiet = h * (cells + 2.0) / cells;
    // The marker's geometry lives in its own frame; `world/marker` moves when the marker does.
    if !marker.moves() {
        rec.log_static("world/marker", &transform(&marker.world_from_marker))?;
    }
    rec.log_static(
        "world/marker/face",
        &rerun::Boxes3D::from_centers_and_half_sizes([[0.0, 0.0, 0.0]], [[quiet, quiet, 0.0005]])
            .with_colors([[250, 250, 250]])
            .with_fill_mode(rerun::FillMode::Solid),
    )?;
    let corners: Vec<[f32; 3]> = marker
        .corners_in_marker()
        .iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    rec.log_static(
        "world/marker/corners",
        &rerun::Points3D::new(corners)
            .with_labels(["1", "2", "3", "4"])
            .with_colors([[20, 20, 20]])
            .with_radii([0.004]),
    )?;
    let c = &sim.pinhole;
    let pinhole = rerun::Pinhole::from_focal_length_and_resolution(
        [c.fx as f32, c.fy as f32],
        [c.width as f32, c.height as f32],
    )
    .with_principal_point([c.cx as f32, c.cy as f32]);
    rec.log_static(
        "world/camera/image",
        &pinhole.clone().with_image_plane_distance(0.12),
    )?;
    if !marker.moves() {
        rec.log_static("world/goal_camera", &transform(&sim.world_from_goal))?;
    }
    if sim.world_from_dmp_goal != sim.world_from_goal {
        // Experiment 3: the goal the DMP was trained for, where the marker used to be.
        rec.log_static(
            "world/dmp_goal_camera",
            &transform(&sim.world_from_dmp_goal),
        )?;
        rec.log_static(
            "world/dmp_goal_camera/axes",
            &rerun::TransformAxes3D::new(0.05),
        )?;
    }
    rec.log_static(
        "world/goal_camera/image",
        &pinhole.with_image_plane_distance(0.06),
    )?;
    let desired: Vec<_> = (0..4)
        .map(|j| {
            sim.pinhole.pixel_from_normalized(&nalgebra::Point2::new(
                sim.ibvs.s_star[2 * j],
                sim.ibvs.s_star[2 * j + 1],
            ))
        })
        .collect();
    rec.log_static(
        "world/camera/image/features/desired",
        &rerun::Points2D::new(points2d(desired))
            .with_labels(["1*", "2*", "3*", "4*"])
            .with_colors([[60, 120, 255]])
            .with_radii([5.0]),
    )?;
    for fixture in &sim.world.fixtures {
        if !matches!(fixture.role, Role::Occluder { .. }) {
            log_fixture(rec, sim, fixture, true)?;
        }
    }
    let joints = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"];
    named_series(rec, "signals/q", &joints)?;
    named_series(rec, "signals/qdot", &joints)?;
    named_series(rec, "signals/qdot_command", &joints)?;
    let twist = ["x", "y", "z", "rx", "ry", "rz"];
    named_series(rec, "signals/e_p", &twist)?;
    named_series(rec, "signals/xi", &["vx", "vy", "vz", "wx", "wy", "wz"])?;
    named_series(
        rec,
        "signals/accel",
        &["ax", "ay", "az", "alx", "aly", "alz"],
    )?;
    named_series(
        rec,
        "signals/e_i",
        &["x1", "y1", "x2", "y2", "x3", "y3", "x4", "y4"],
    )?;
    named_series(rec, "signals/supervisor", &["N_sigma", "t_e", "t_c"])?;
    named_series(rec, "signals/phase", &["z_p", "z_o"])?;
    named_series(rec, "signals/log10_V_d", &["log10 V_d"])?;
    named_series(rec, "signals/log10_V_v", &["log10 V_v"])?;
    rec.log_static(
        "signals/log10_V_switch",
        &rerun::SeriesPoints::new()
            .with_names(["switch"])
            .with_markers([rerun::components::MarkerShape::Diamond])
            .with_marker_sizes([8.0])
            .with_colors([[255, 255, 255]]),
    )?;
    Ok(())
}

fn log_link_shapes(
    rec: &RecordingStream,
    sim: &Simulation,
    link: &str,
    colliders: &[rapier3d::prelude::ColliderHandle],
) -> Result<(), TelemetryError> {
    let mut boxes = (Vec::new(), Vec::new(), Vec::new());
    let mut cylinders = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // parry cylinders run along y, Rerun's along z.
    let z_to_y = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
    for handle in colliders {
        let (Some((shape, _)), Some(local)) = (
            sim.world.collider(*handle),
            sim.world.collider_in_body(*handle),
        ) else {
            continue;
        };
        if let Some(cuboid) = shape.as_cuboid() {
            let h = cuboid.half_extents;
            boxes.0.push(center(&local));
            boxes.1.push([h.x, h.y, h.z]);
            boxes.2.push(quaternion(&local.rotation));
        } else if let Some(cylinder) = shape.as_cylinder() {
            cylinders.0.push(center(&local));
            cylinders.1.push(2.0 * cylinder.half_height);
            cylinders.2.push(cylinder.radius);
            cylinders.3.push(quaternion(&(local.rotation * z_to_y)));
        }
    }
    if !boxes.0.is_empty() {
        rec.log_static(
            format!("world/robot/{link}/boxes"),
            &rerun::Boxes3D::from_centers_and_half_sizes(boxes.0, boxes.1)
                .with_quaternions(boxes.2)
                .with_colors([[200, 40, 40]])
                .with_fill_mode(rerun::FillMode::Solid),
        )?;
    }
    if !cylinders.0.is_empty() {
        rec.log_static(
            format!("world/robot/{link}/cylinders"),
            &rerun::Cylinders3D::from_lengths_and_radii(cylinders.1, cylinders.2)
                .with_centers(cylinders.0)
                .with_quaternions(cylinders.3)
                .with_colors([[180, 180, 190]])
                .with_fill_mode(rerun::FillMode::Solid),
        )?;
    }
    Ok(())
}

/// Log a fixture's box, or clear it when it is absent (occluders outside their windows).
pub fn log_fixture(
    rec: &RecordingStream,
    sim: &Simulation,
    fixture: &Fixture,
    present: bool,
) -> Result<(), TelemetryError> {
    let (folder, color) = match fixture.role {
        Role::Table => ("world", [150, 110, 70]),
        Role::Obstacle => ("world/obstacles", [120, 120, 120]),
        Role::Occluder { .. } => ("world/occluders", [240, 220, 120]),
    };
    let path = format!("{folder}/{}", fixture.name);
    if !present {
        rec.log(path, &rerun::Clear::flat())?;
        return Ok(());
    }
    let Some((_, pose)) = sim.world.collider(fixture.collider) else {
        return Ok(());
    };
    let half = fixture.size / 2.0;
    let boxes = rerun::Boxes3D::from_centers_and_half_sizes(
        [center(&pose)],
        [[half.x as f32, half.y as f32, half.z as f32]],
    )
    .with_quaternions([quaternion(&pose.rotation)])
    .with_colors([color])
    .with_fill_mode(rerun::FillMode::Solid);
    if matches!(fixture.role, Role::Occluder { .. }) {
        rec.log(path, &boxes)?;
    } else {
        rec.log_static(path, &boxes)?;
    }
    Ok(())
}
