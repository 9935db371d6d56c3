//! Range checks that the schema alone cannot express. The checks of the values the workbench
//! changes while the loop runs ([`positive`], [`iota_lower_below_upper`]) are public, so that a
//! gain change refuses what a scene file may not hold, in the same words.

use super::spec::{MotionSpec, Scene};

pub use dmp_ibvs_control::check::{Invalid, check, iota_lower_below_upper, positive};

/// The largest image side a scene may ask for: every camera frame is rendered and searched,
/// so an unbounded resolution allocates without bound (8192 × 8192 is 64 MB a frame).
pub const MAX_IMAGE_SIDE: u32 = 8192;

fn finite(values: &[f64], key: &str) -> Result<(), Invalid> {
    check(
        values.iter().all(|v| v.is_finite()),
        key,
        "must hold finite numbers",
    )
}

/// OpenCV's predefined ArUco dictionaries, by the names its `PREDEFINED_DICTIONARY_NAME` uses.
pub const ARUCO_DICTIONARIES: [&str; 21] = [
    "DICT_4X4_50",
    "DICT_4X4_100",
    "DICT_4X4_250",
    "DICT_4X4_1000",
    "DICT_5X5_50",
    "DICT_5X5_100",
    "DICT_5X5_250",
    "DICT_5X5_1000",
    "DICT_6X6_50",
    "DICT_6X6_100",
    "DICT_6X6_250",
    "DICT_6X6_1000",
    "DICT_7X7_50",
    "DICT_7X7_100",
    "DICT_7X7_250",
    "DICT_7X7_1000",
    "DICT_ARUCO_ORIGINAL",
    "DICT_APRILTAG_16h5",
    "DICT_APRILTAG_25h9",
    "DICT_APRILTAG_36h10",
    "DICT_APRILTAG_36h11",
];

/// Number of markers in a predefined dictionary (from its name's suffix).
fn dictionary_size(name: &str) -> u32 {
    match name {
        "DICT_ARUCO_ORIGINAL" => 1024,
        "DICT_APRILTAG_16h5" => 30,
        "DICT_APRILTAG_25h9" => 35,
        "DICT_APRILTAG_36h10" => 2320,
        "DICT_APRILTAG_36h11" => 587,
        _ => name
            .rsplit('_')
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or(0),
    }
}

fn validate_motion(m: &MotionSpec) -> Result<(), Invalid> {
    check(
        m.velocity.is_some() != m.waypoints.is_some(),
        "marker.motion",
        "give exactly one of `velocity` and `waypoints`",
    )?;
    if let Some(velocity) = &m.velocity {
        finite(velocity, "marker.motion.velocity")?;
        finite(&[m.start], "marker.motion.start")?;
        if let Some(end) = m.end {
            check(
                end.is_finite() && end > m.start,
                "marker.motion.end",
                "must be a finite time after `start`",
            )?;
        }
    }
    if let Some(waypoints) = &m.waypoints {
        check(
            !waypoints.is_empty(),
            "marker.motion.waypoints",
            "needs at least one [t, dx, dy, dz] row",
        )?;
        for (k, row) in waypoints.iter().enumerate() {
            finite(row, &format!("marker.motion.waypoints[{k}]"))?;
            if k > 0 {
                check(
                    row[0] > waypoints[k - 1][0],
                    format!("marker.motion.waypoints[{k}]"),
                    "times must increase",
                )?;
            }
        }
    }
    Ok(())
}

impl Scene {
    /// Range checks that the schema alone cannot express.
    pub fn validate(&self) -> Result<(), Invalid> {
        positive(self.duration, "duration")?;
        let r = &self.rates;
        positive(r.physics_hz, "rates.physics_hz")?;
        positive(r.control_hz, "rates.control_hz")?;
        positive(r.camera_hz, "rates.camera_hz")?;
        let ratio = r.physics_hz / r.control_hz;
        check(
            ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9,
            "rates.physics_hz",
            format!(
                "must be a whole multiple of rates.control_hz ({}), got {}",
                r.control_hz, r.physics_hz
            ),
        )?;
        check(
            r.camera_hz <= r.control_hz,
            "rates.camera_hz",
            "must not exceed rates.control_hz",
        )?;
        check(
            (1..=64).contains(&r.solver_iterations),
            "rates.solver_iterations",
            "must lie in 1..=64",
        )?;
        let v = &self.vision;
        check(
            v.noise_sigma.is_finite() && v.noise_sigma >= 0.0,
            "vision.noise_sigma",
            "must be ≥ 0",
        )?;
        check(
            v.blur_sigma.is_finite() && v.blur_sigma >= 0.0,
            "vision.blur_sigma",
            "must be ≥ 0",
        )?;
        positive(v.brightness, "vision.brightness")?;
        if let Some(d) = &v.distortion {
            finite(d, "vision.distortion")?;
        }
        check(
            v.image_log_hz.is_finite() && v.image_log_hz >= 0.0 && v.image_log_hz <= r.camera_hz,
            "vision.image_log_hz",
            "must lie in [0, rates.camera_hz]",
        )?;
        check(
            (0.1..=1.0).contains(&v.find_scale),
            "vision.find_scale",
            "must lie in [0.1, 1]",
        )?;
        if let Some(motion) = &self.marker.motion {
            validate_motion(motion)?;
        }
        let trust = &v.trust;
        for (value, key) in [
            (trust.border_margin_px, "vision.trust.border_margin_px"),
            (
                trust.refinement_tolerance_px,
                "vision.trust.refinement_tolerance_px",
            ),
            (
                trust.max_reprojection_px,
                "vision.trust.max_reprojection_px",
            ),
        ] {
            check(value.is_finite() && value >= 0.0, key, "must be ≥ 0")?;
        }
        check(
            (0.0..=1.0).contains(&trust.contrast_tolerance),
            "vision.trust.contrast_tolerance",
            "must lie in [0, 1]",
        )?;
        check(
            trust.max_side_ratio.is_finite() && trust.max_side_ratio >= 1.0,
            "vision.trust.max_side_ratio",
            "must be at least 1",
        )?;
        let robot = &self.robot;
        if let Some(height) = robot.base_height {
            positive(height, "robot.base_height")?;
            check(
                robot.base_position.is_none(),
                "robot.base_position",
                "give base_position or base_height, not both",
            )?;
        }
        finite(
            &robot.base_position.unwrap_or_default(),
            "robot.base_position",
        )?;
        finite(&robot.base_rpy, "robot.base_rpy")?;
        finite(&robot.camera_position, "robot.camera_position")?;
        finite(&robot.camera_rpy, "robot.camera_rpy")?;
        finite(&robot.initial_q, "robot.initial_q")?;
        let c = &self.camera;
        positive(c.fx, "camera.fx")?;
        positive(c.fy, "camera.fy")?;
        let pixels = |side: u32| (1..=MAX_IMAGE_SIDE).contains(&side);
        let side = format!("must lie in [1, {MAX_IMAGE_SIDE}] pixels");
        check(pixels(c.width), "camera.width", side.clone())?;
        check(pixels(c.height), "camera.height", side)?;
        check(
            (0.0..=f64::from(c.width)).contains(&c.cx),
            "camera.cx",
            format!("must lie inside the image width [0, {}]", c.width),
        )?;
        check(
            (0.0..=f64::from(c.height)).contains(&c.cy),
            "camera.cy",
            format!("must lie inside the image height [0, {}]", c.height),
        )?;
        finite(&self.table.top_center, "table.top_center")?;
        for (i, s) in self.table.size.iter().enumerate() {
            positive(*s, &format!("table.size[{i}]"))?;
        }
        let m = &self.marker;
        check(
            ARUCO_DICTIONARIES.contains(&m.dictionary.as_str()),
            "marker.dictionary",
            format!(
                "unknown dictionary `{}`; one of {}",
                m.dictionary,
                ARUCO_DICTIONARIES.join(", ")
            ),
        )?;
        check(
            m.id < dictionary_size(&m.dictionary),
            "marker.id",
            format!(
                "must be below {} for {}",
                dictionary_size(&m.dictionary),
                m.dictionary
            ),
        )?;
        positive(m.side, "marker.side")?;
        finite(&m.position, "marker.position")?;
        finite(&m.rpy, "marker.rpy")?;
        finite(&self.goal.position, "goal.position")?;
        finite(&self.goal.rpy, "goal.rpy")?;
        check(
            self.goal.position[2] > 0.0,
            "goal.position",
            "the goal camera must stand in front of the marker (z > 0 in the marker frame)",
        )?;
        for (i, b) in self.obstacles.iter().enumerate() {
            for (j, s) in b.size.iter().enumerate() {
                positive(*s, &format!("obstacles[{i}].size[{j}]"))?;
            }
        }
        for (i, o) in self.occluders.iter().enumerate() {
            for (j, s) in o.size.iter().enumerate() {
                positive(*s, &format!("occluders[{i}].size[{j}]"))?;
            }
            for w in &o.windows {
                check(
                    w[0].is_finite() && w[1].is_finite() && w[0] < w[1],
                    format!("occluders[{i}].windows"),
                    format!("each window must be [start, end] with start < end, got {w:?}"),
                )?;
            }
        }
        let d = &self.dmp;
        d.gains().check()?;
        positive(d.epsilon_2, "dmp.epsilon_2")?;
        check(
            d.basis_p >= 2,
            "dmp.basis_p",
            "needs at least 2 basis functions",
        )?;
        check(
            d.basis_o >= 2,
            "dmp.basis_o",
            "needs at least 2 basis functions",
        )?;
        self.ibvs.check()?;
        self.servo.check()?;
        self.supervisor.check()?;
        positive(self.resolved_rate.damping_max, "resolved_rate.damping_max")?;
        positive(
            self.resolved_rate.singular_threshold,
            "resolved_rate.singular_threshold",
        )?;
        positive(self.limits.max_pose_error, "limits.max_pose_error")?;
        positive(
            self.limits.converged_pose_error,
            "limits.converged_pose_error",
        )?;
        self.handover.check()?;
        let f = &self.faults;
        for (value, key) in [
            (f.dropout_probability, "faults.dropout_probability"),
            (f.spike_probability, "faults.spike_probability"),
        ] {
            check(
                (0.0..=1.0).contains(&value),
                key,
                format!("a probability must lie in [0, 1], got {value}"),
            )?;
        }
        check(
            f.spike_px.is_finite() && f.spike_px >= 0.0,
            "faults.spike_px",
            "must be ≥ 0",
        )?;
        Ok(())
    }
}
