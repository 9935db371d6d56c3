//! What is logged once (or only when it changes): geometry of the arm, table, marker, fixtures,
//! the camera models and the series names.

use super::{TelemetryError, points2d, transform};
use crate::closed_loop::Simulation;
use crate::world::{Fixture, Role};
use nalgebra::{Isometry3, UnitQuaternion};
use rerun::RecordingStream;

pub(super) fn quaternion(q: &UnitQuaternion<f64>) -> rerun::Quaternion {
    let q = q.quaternion();
    rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

pub(super) fn center(iso: &Isometry3<f64>) -> [f32; 3] {
    let t = iso.translation.vector;
    [t.x as f32, t.y as f32, t.z as f32]
}

/// Where one future's series go and how their legends name them (issue 30): the original's
/// where they are, branch n's at `<path>/branches/<n>` with " · branch <n>" after each name.
pub(super) struct Future<'a> {
    pub(super) rec: &'a RecordingStream,
    /// The branch (none: the original).
    pub(super) branch: Option<u32>,
}

impl Future<'_> {
    fn path(&self, path: &str) -> String {
        match self.branch {
            Some(n) => super::branch_path(path, n),
            None => path.to_owned(),
        }
    }

    fn name(&self, name: &str) -> String {
        match self.branch {
            Some(n) => format!("{name} · branch {n}"),
            None => name.to_owned(),
        }
    }

    fn lines(
        &self,
        path: &str,
        names: &[&str],
        colors: Option<&[[u8; 3]]>,
    ) -> Result<(), TelemetryError> {
        let mut lines = rerun::SeriesLines::new().with_names(names.iter().map(|n| self.name(n)));
        // A branch is one colour throughout, its camera path's: the other future at a glance.
        let colors = match self.branch {
            Some(n) => Some(vec![super::future_colour(n); names.len()]),
            None => colors.map(<[[u8; 3]]>::to_vec),
        };
        if let Some(colors) = colors {
            lines = lines.with_colors(colors);
        }
        self.rec.log_static(self.path(path), &lines)?;
        Ok(())
    }
}

/// The joints' URDF names without the prefix they all share up to an underscore (Baxter's
/// `right_s0` … `right_w2` read `s0` … `w2`).
fn series_names(joints: &[crate::world::arm::Joint]) -> Vec<String> {
    let first = joints.first().map_or("", |j| j.name.as_str());
    let shared = first
        .match_indices('_')
        .map(|(i, _)| i + 1)
        .rfind(|&end| joints.iter().all(|j| j.name.starts_with(&first[..end])))
        .unwrap_or(0);
    joints.iter().map(|j| j.name[shared..].to_owned()).collect()
}

/// Log the static part of the scene.
pub fn log(rec: &RecordingStream, sim: &Simulation) -> Result<(), TelemetryError> {
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    // The URDF's root link is fixed at the base pose: its transform goes out once.
    let world = sim.world();
    if let Some(root) = world.arm.links.first() {
        rec.log_static(
            format!("world/robot/{}", root.name),
            &transform(&world.world_from_base),
        )?;
    }
    if world.arm_present {
        super::robot::log(rec, world)?;
    }
    let marker = sim.marker();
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
        // Labelled, the labels hidden: from any distance but close they piled up on each
        // other over the marker (hovering a corner shows its number).
        &rerun::Points3D::new(corners)
            .with_labels(["1", "2", "3", "4"])
            .with_show_labels(false)
            .with_colors([[20, 20, 20]])
            .with_radii([0.004]),
    )?;
    let c = sim.pinhole();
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
        rec.log_static("world/goal_camera", &transform(&sim.world_from_goal()))?;
    }
    if sim.world_from_dmp_goal() != sim.world_from_goal() {
        // Experiment 3: the goal the DMP was trained for, where the marker used to be.
        rec.log_static(
            "world/dmp_goal_camera",
            &transform(&sim.world_from_dmp_goal()),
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
            c.pixel_from_normalized(&nalgebra::Point2::new(
                sim.controller().ibvs().s_star[2 * j],
                sim.controller().ibvs().s_star[2 * j + 1],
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
    for fixture in &world.fixtures {
        if !matches!(fixture.role, Role::Occluder { .. }) {
            let pose = world.collider(fixture.collider).map(|(_, pose)| pose);
            log_fixture(rec, fixture, pose.as_ref(), true)?;
        }
    }
    log_series(&Future { rec, branch: None }, sim.joints())
}

/// The names and colours of one future's series, for `joints`.
pub(super) fn log_series(
    future: &Future<'_>,
    joints: &[crate::world::arm::Joint],
) -> Result<(), TelemetryError> {
    let names = series_names(joints);
    let joints: Vec<&str> = names.iter().map(String::as_str).collect();
    // The free camera has no joints, and so no joint series.
    if !joints.is_empty() {
        future.lines("signals/q", &joints, None)?;
        future.lines("signals/qdot", &joints, None)?;
        future.lines("signals/qdot_command", &joints, None)?;
    }
    let twist = ["x", "y", "z", "rx", "ry", "rz"];
    future.lines("signals/e_p", &twist, None)?;
    future.lines("signals/xi", &["vx", "vy", "vz", "wx", "wy", "wz"], None)?;
    future.lines(
        "signals/accel",
        &["ax", "ay", "az", "alx", "aly", "alz"],
        None,
    )?;
    future.lines(
        "signals/e_i",
        &["x1", "y1", "x2", "y2", "x3", "y3", "x4", "y4"],
        None,
    )?;
    future.lines("signals/supervisor", &["N_sigma", "t_e", "t_c"], None)?;
    future.lines("signals/phase", &["z_p", "z_o"], None)?;
    future.lines("signals/log10_V_d", &["log10 V_d"], None)?;
    future.lines("signals/log10_V_v", &["log10 V_v"], None)?;
    log_theory_series(future)?;
    future.rec.log_static(
        future.path("signals/log10_V_switch"),
        &rerun::SeriesPoints::new()
            .with_names([future.name("switch")])
            .with_markers([rerun::components::MarkerShape::Diamond])
            .with_marker_sizes([8.0])
            .with_colors([[255, 255, 255]]),
    )?;
    Ok(())
}

/// Names and colours of the theory's series: each bound in a paler shade of its value.
fn log_theory_series(future: &Future<'_>) -> Result<(), TelemetryError> {
    let bound: [u8; 3] = [170, 170, 170];
    let corrected: [u8; 3] = [90, 210, 200];
    let lines: [(&str, &str, [u8; 3]); 22] = [
        ("signals/theory/V_d", "V_d(x)", [80, 160, 255]),
        ("signals/theory/V_v", "V_v(x) of the true ρ", [255, 140, 60]),
        (
            "signals/theory/V_d_bound",
            "V_d envelope (eq:Vd_soln)",
            bound,
        ),
        (
            "signals/theory/log10_V_d_bound",
            "log10 V_d envelope (eq:Vd_soln)",
            bound,
        ),
        (
            "signals/theory/V_v_bound",
            "V_v envelope (eq:IBVS_error_bound)",
            bound,
        ),
        (
            "signals/theory/log10_V_v_bound",
            "log10 V_v envelope",
            bound,
        ),
        ("signals/theory/chi", "‖χ‖ = ‖ė_i − ė̂_i‖", [255, 200, 60]),
        ("signals/theory/chi_bar", "χ̄ (running sup)", bound),
        (
            "signals/theory/lambda_v",
            "λ_v (eq:IBVS_gain_cond)",
            [230, 80, 60],
        ),
        ("signals/theory/mu", "μ measured", [120, 220, 120]),
        ("signals/theory/mu_bound", "Algorithm 1's μ", bound),
        ("signals/theory/N_sigma", "N_σ(t, 0)", [120, 220, 120]),
        ("signals/theory/N_sigma_bound", "N_0 + t/τ_a", bound),
        (
            "signals/theory/V_c",
            "V_c(x), corrected Theorem 1",
            corrected,
        ),
        (
            "signals/theory/log10_V_c",
            "log10 V_c (corrected)",
            corrected,
        ),
        (
            "signals/theory/V_c_bound",
            "V_c envelope (eq:Vc_error_bound)",
            bound,
        ),
        (
            "signals/theory/log10_V_c_bound",
            "log10 V_c envelope (eq:Vc_error_bound)",
            bound,
        ),
        (
            "signals/theory/V_c_dot",
            "V̇_c measured over a control step",
            corrected,
        ),
        (
            "signals/theory/V_c_dot_bound",
            "its bound (eq:Vc_dot_ub)",
            bound,
        ),
        (
            "signals/theory/lambda_c",
            "λ_c (eq:Vc_gain_cond)",
            corrected,
        ),
        (
            "signals/theory/V_c_tail_bound",
            "V_c envelope on the run's tail (at the end)",
            bound,
        ),
        (
            "signals/theory/log10_V_c_tail_bound",
            "log10 V_c envelope on the run's tail (at the end)",
            bound,
        ),
    ];
    for (path, name, color) in lines {
        future.lines(path, &[name], Some(&[color]))?;
    }
    future.lines(
        "signals/theory/forcing",
        &["‖ΘᵀΨ‖", "Θ̄Ψ̄e^(−α̲(t−t₀)) (Assumption 4)"],
        Some(&[[200, 120, 255], bound]),
    )
}

/// Log a fixture's box, or clear it when it is absent (occluders outside their windows).
pub fn log_fixture(
    rec: &RecordingStream,
    fixture: &Fixture,
    world_from_fixture: Option<&Isometry3<f64>>,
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
    let Some(pose) = world_from_fixture else {
        return Ok(());
    };
    let half = fixture.size / 2.0;
    let boxes = rerun::Boxes3D::from_centers_and_half_sizes(
        [center(pose)],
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
