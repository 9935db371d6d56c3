//! Rendered frames through OpenCV's real ArUco detector, against the analytic projection.

use dmp_ibvs::camera::{Marker, Pinhole};
use dmp_ibvs::features::project;
use dmp_ibvs::vision::render::{Degradation, Renderer};
use dmp_ibvs::vision::{Detector, Surface};
use nalgebra::{Isometry3, Point2, Point3, Rotation3, UnitQuaternion, Vector3};

/// The paper's camera (the scene defaults).
fn pinhole() -> Pinhole {
    Pinhole::from(&dmp_ibvs::scene::Camera::default())
}

fn marker(id: u32) -> Marker {
    Marker {
        world_from_marker: Isometry3::identity(),
        side: 0.1,
        dictionary: "DICT_4X4_50".into(),
        id,
    }
}

fn table() -> Surface {
    let h = 2.0;
    Surface {
        corners: vec![
            Point3::new(-h, -h, -1e-4),
            Point3::new(h, -h, -1e-4),
            Point3::new(h, h, -1e-4),
            Point3::new(-h, h, -1e-4),
        ],
        shade: 120,
    }
}

/// A camera at `distance` from the marker centre, its optical axis through the centre, tilted by
/// `tilt` from the marker normal towards azimuth `azimuth`, and rolled by `roll`.
fn camera(distance: f64, tilt: f64, azimuth: f64, roll: f64) -> Isometry3<f64> {
    let direction = Vector3::new(
        tilt.sin() * azimuth.cos(),
        tilt.sin() * azimuth.sin(),
        tilt.cos(),
    );
    let position = Point3::from(direction * distance);
    let z = -direction;
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = helper.cross(&z).normalize();
    let y = z.cross(&x);
    let rotation = Rotation3::from_basis_unchecked(&[x, y, z]);
    let rolled = UnitQuaternion::from_rotation_matrix(&rotation)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll);
    Isometry3::from_parts(position.coords.into(), rolled)
}

/// Distance at which the marker's black square covers `fraction` of the frame (head-on).
fn distance_for(fraction: f64) -> f64 {
    let p = pinhole();
    let side_px = (fraction * f64::from(p.width * p.height)).sqrt();
    p.fx * 0.1 / side_px
}

/// RMS pixel distance between detected and projected corners, or None when not detected.
fn detection_error(
    world_from_camera: &Isometry3<f64>,
    degradation: Degradation,
    occluders: &[Surface],
    id: u32,
) -> Option<f64> {
    let pinhole = pinhole();
    let scene_marker = marker(7);
    let drawn = marker(id);
    let distortion = degradation.distortion;
    let detector = Detector::new(&pinhole, &scene_marker, distortion).expect("detector");
    let draw_detector = Detector::new(&pinhole, &drawn, None).expect("detector");
    let mut renderer =
        Renderer::new(&pinhole, &drawn, draw_detector.dictionary(), degradation).expect("renderer");
    let frame = renderer
        .render(world_from_camera, &table(), occluders)
        .expect("render");
    let reference = project(
        &pinhole,
        &world_from_camera.inverse(),
        &scene_marker.corners_in_world(),
    );
    let detection = detector.detect(&frame).expect("detect");
    detection.corners?;
    let measurement = detector
        .measurement(&detection, &reference)
        .expect("measurement");
    let squared: f64 = (0..4)
        .map(|j| (measurement.pixels[j] - reference.pixels[j]).norm_squared())
        .sum();
    Some((squared / 4.0).sqrt())
}

/// Poses with the whole black square at least 5 px inside the frame, filling 2 % to 55 % of it (60 % does not fit a 420 px high frame with a margin)
/// (projected area over frame area), tilted 0°, 25° or 50°, at three azimuths and rolls.
fn poses() -> Vec<(String, Isometry3<f64>)> {
    let p = pinhole();
    let inside = |pose: &Isometry3<f64>| {
        let m = project(&p, &pose.inverse(), &marker(7).corners_in_world());
        m.pixels.iter().all(|px| {
            px.x >= 5.0
                && px.y >= 5.0
                && px.x <= f64::from(p.width) - 5.0
                && px.y <= f64::from(p.height) - 5.0
        })
    };
    let mut out = Vec::new();
    for fraction in [0.02, 0.1, 0.3, 0.55] {
        for tilt_deg in [0.0, 25.0, 50.0] {
            for (k, azimuth) in [0.3, 2.0, 4.0].into_iter().enumerate() {
                // Tilted views foreshorten the marker: move closer to keep the fill fraction.
                let tilt = f64::to_radians(tilt_deg);
                let distance = distance_for(fraction) * tilt.cos().sqrt();
                let roll = 0.4 * k as f64;
                let pose = camera(distance, tilt, azimuth, roll);
                if inside(&pose) {
                    out.push((
                        format!("fill {fraction} tilt {tilt_deg}° azimuth {azimuth} roll {roll}"),
                        pose,
                    ));
                }
            }
        }
    }
    out
}

#[test]
fn the_pose_set_spans_the_fill_and_tilt_range() {
    let poses = poses();
    assert!(poses.len() >= 20, "{} poses", poses.len());
    for needle in ["fill 0.02 ", "fill 0.55 ", "tilt 50°"] {
        assert!(
            poses.iter().any(|(name, _)| name.contains(needle)),
            "no pose with {needle}"
        );
    }
}

#[test]
fn detected_corners_match_the_projection_within_half_a_pixel() {
    for (name, pose) in poses() {
        let error = detection_error(&pose, Degradation::default(), &[], 7);
        assert!(error.is_some_and(|e| e <= 0.5), "{name}: RMS {error:?} px");
    }
}

#[test]
fn with_two_gray_levels_of_noise_the_error_stays_within_a_pixel() {
    for (name, pose) in poses() {
        let degradation = Degradation {
            noise_sigma: 2.0,
            seed: 3,
            ..Degradation::default()
        };
        let error = detection_error(&pose, degradation, &[], 7);
        assert!(error.is_some_and(|e| e <= 1.0), "{name}: RMS {error:?} px");
    }
}

#[test]
fn with_lens_distortion_the_undistorted_corners_match_the_projection() {
    let degradation = Degradation {
        distortion: Some([0.01534, -0.04326, -0.00119, -0.00148, 0.00896]),
        ..Degradation::default()
    };
    for (name, pose) in poses() {
        let error = detection_error(&pose, degradation.clone(), &[], 7);
        assert!(error.is_some_and(|e| e <= 0.5), "{name}: RMS {error:?} px");
    }
}

#[test]
fn a_half_covered_marker_is_not_detected() {
    let pose = camera(distance_for(0.1), 0.0, 0.0, 0.0);
    // A sheet 2 cm above the marker covering its x > 0 half.
    let sheet = Surface {
        corners: vec![
            Point3::new(0.0, -0.2, 0.02),
            Point3::new(0.3, -0.2, 0.02),
            Point3::new(0.3, 0.2, 0.02),
            Point3::new(0.0, 0.2, 0.02),
        ],
        shade: 230,
    };
    assert!(
        detection_error(&pose, Degradation::default(), &[], 7).is_some(),
        "visible without the sheet"
    );
    assert_eq!(
        detection_error(&pose, Degradation::default(), &[sheet], 7),
        None
    );
}

#[test]
fn a_marker_outside_the_frame_is_not_detected() {
    // Looking 45° away from the marker.
    let pose = camera(0.4, 0.0, 0.0, 0.0)
        * Isometry3::rotation(Vector3::new(0.0, std::f64::consts::FRAC_PI_4, 0.0));
    assert_eq!(detection_error(&pose, Degradation::default(), &[], 7), None);
}

#[test]
fn a_marker_with_another_id_is_ignored() {
    let pose = camera(distance_for(0.1), 0.2, 1.0, 0.0);
    assert!(detection_error(&pose, Degradation::default(), &[], 7).is_some());
    assert_eq!(detection_error(&pose, Degradation::default(), &[], 3), None);
}

#[test]
fn projected_corners_are_where_the_pinhole_puts_them() {
    // Sanity of the reference itself: the marker centre head-on projects to the principal point.
    let pinhole = pinhole();
    let pose = camera(0.4, 0.0, 0.0, 0.0);
    let m = project(&pinhole, &pose.inverse(), &marker(7).corners_in_world());
    let centre = m
        .pixels
        .iter()
        .fold(Point2::origin(), |acc: Point2<f64>, p| acc + p.coords / 4.0);
    assert!((centre - Point2::new(pinhole.cx, pinhole.cy)).norm() < 1e-9);
}
