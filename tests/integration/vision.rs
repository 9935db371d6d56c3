//! Rendered frames through OpenCV's real ArUco detector, against the analytic projection.

use dmp_ibvs::camera::{Marker, Pinhole};
use dmp_ibvs::features::{CornerStatus, Measurement, project};
use dmp_ibvs::scene::{CornerRefinement, TrustSpec};
use dmp_ibvs::vision::render::{Degradation, Renderer};
use dmp_ibvs::vision::trust::{Rejection, TrustGates};
use dmp_ibvs::vision::{Detector, Track};
use dmp_ibvs::world::Surface;
use dmp_ibvs_control::features::POINTS;
use nalgebra::{Isometry3, Point2, Point3, Rotation3, UnitQuaternion, Vector2, Vector3};

/// The paper's camera (the scene defaults).
fn pinhole() -> Pinhole {
    Pinhole::from(&dmp_ibvs::scene::Camera::default())
}

fn marker(id: u32) -> Marker {
    Marker {
        world_from_marker: Isometry3::identity(),
        motion: None,
        movable: false,
        side: 0.1,
        dictionary: "DICT_4X4_50".into(),
        id,
    }
}

/// A rectangle parallel to the marker, over `x` × `y` at height `z` (marker frame, metres).
fn rectangle(x: [f64; 2], y: [f64; 2], z: f64, shade: u8) -> Surface {
    Surface {
        corners: vec![
            Point3::new(x[0], y[0], z),
            Point3::new(x[1], y[0], z),
            Point3::new(x[1], y[1], z),
            Point3::new(x[0], y[1], z),
        ],
        shade,
    }
}

fn table() -> Surface {
    rectangle([-2.0, 2.0], [-2.0, 2.0], -1e-4, 120)
}

/// A camera at `distance` from the marker centre, its optical axis through the centre, tilted by
/// `tilt` from the marker normal towards azimuth `azimuth`, and rolled by `roll`.
pub(crate) fn camera(distance: f64, tilt: f64, azimuth: f64, roll: f64) -> Isometry3<f64> {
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
pub(crate) fn distance_for(fraction: f64) -> f64 {
    let p = pinhole();
    let side_px = (fraction * f64::from(p.width * p.height)).sqrt();
    p.fx * 0.1 / side_px
}

/// A rendered frame, what the detector found in it, and the projection of the corners.
pub(crate) struct Seen {
    pub(crate) frame: opencv::core::Mat,
    pub(crate) detector: Detector,
    pub(crate) gates: TrustGates,
    pub(crate) corners: Option<[Point2<f64>; POINTS]>,
    pub(crate) reference: Measurement,
}

pub(crate) fn see(
    world_from_camera: &Isometry3<f64>,
    degradation: Degradation,
    occluders: &[Surface],
    id: u32,
    refinement: CornerRefinement,
) -> Seen {
    let pinhole = pinhole();
    let scene_marker = marker(7);
    let drawn = marker(id);
    let distortion = degradation.distortion;
    let detector =
        Detector::new(&pinhole, &scene_marker, distortion, refinement).expect("detector");
    let draw_detector =
        Detector::new(&pinhole, &drawn, None, CornerRefinement::Subpix).expect("detector");
    let mut renderer =
        Renderer::new(&pinhole, &drawn, draw_detector.dictionary(), degradation).expect("renderer");
    let frame = renderer
        .render(
            world_from_camera,
            &drawn.world_from_marker,
            &table(),
            occluders,
        )
        .expect("render");
    let reference = project(
        &pinhole,
        &world_from_camera.inverse(),
        &scene_marker.corners_in_world(),
    );
    let corners = detector.detect(&frame).expect("detect").corners;
    let gates = TrustGates::new(
        &TrustSpec::default(),
        &pinhole,
        &scene_marker,
        detector.dictionary(),
        distortion,
        detector.subpix_window(),
    )
    .expect("gates");
    Seen {
        frame,
        detector,
        gates,
        corners,
        reference,
    }
}

impl Seen {
    /// The trust gates' verdict on `recorded` corners in this frame.
    pub(crate) fn verdict(&self, recorded: &[Point2<f64>; POINTS]) -> Result<(), Rejection> {
        let ideal = self.detector.ideal_pixels(recorded).expect("undistort");
        self.gates
            .check(&self.frame, recorded, &ideal)
            .expect("trust gates")
    }

    /// RMS pixel distance between the detected (undistorted) and projected corners, when the
    /// marker was detected and the detection is trusted.
    fn trusted_error(&self) -> Option<f64> {
        let corners = self.corners?;
        if let Err(rejection) = self.verdict(&corners) {
            panic!(
                "a clean detection was rejected: {rejection}; corners {corners:?}, projected {:?}",
                self.reference.pixels
            );
        }
        let measurement = self
            .detector
            .measurement(Some(&corners), &self.reference, CornerStatus::Hidden)
            .expect("measurement");
        let squared: f64 = (0..4)
            .map(|j| (measurement.pixels[j] - self.reference.pixels[j]).norm_squared())
            .sum();
        Some((squared / 4.0).sqrt())
    }
}

/// RMS pixel distance between detected and projected corners, or None when not detected; a
/// detection the trust gates reject fails the test.
fn detection_error(
    world_from_camera: &Isometry3<f64>,
    degradation: Degradation,
    occluders: &[Surface],
    id: u32,
) -> Option<f64> {
    see(
        world_from_camera,
        degradation,
        occluders,
        id,
        CornerRefinement::Subpix,
    )
    .trusted_error()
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

/// The marker's corners in the camera frame of `world_from_camera`, projected by hand with the
/// pinhole's fx, fy, cx, cy (independently of `features::project`).
fn pixels_by_hand(pinhole: &Pinhole, world_from_camera: &Isometry3<f64>) -> Vec<Point2<f64>> {
    marker(7)
        .corners_in_world()
        .iter()
        .map(|corner| {
            let c = world_from_camera.inverse_transform_point(corner);
            Point2::new(
                pinhole.fx * c.x / c.z + pinhole.cx,
                pinhole.fy * c.y / c.z + pinhole.cy,
            )
        })
        .collect()
}

#[test]
fn the_pose_set_spans_the_fill_and_tilt_range() {
    let p = pinhole();
    let poses = poses();
    assert!(poses.len() >= 20, "{} poses", poses.len());
    let (mut fills, mut tilts) = (Vec::new(), Vec::new());
    for (name, pose) in &poses {
        // The fill: the projected square's area (shoelace) over the frame's.
        let px = pixels_by_hand(&p, pose);
        let twice_area: f64 = (0..4)
            .map(|j| {
                let (a, b) = (px[j], px[(j + 1) % 4]);
                a.x * b.y - b.x * a.y
            })
            .sum();
        fills.push(twice_area.abs() / 2.0 / f64::from(p.width * p.height));
        // The tilt: the optical axis against the marker's normal (world z, pointing at the camera).
        let axis = pose.rotation * Vector3::z();
        tilts.push((-axis.z).clamp(-1.0, 1.0).acos().to_degrees());
        assert!(
            px.iter().all(|q| q.x >= 5.0 && q.y >= 5.0),
            "{name}: {px:?}"
        );
    }
    let range = |v: &[f64]| {
        (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(0.0, f64::max),
        )
    };
    let (fill_low, fill_high) = range(&fills);
    let (tilt_low, tilt_high) = range(&tilts);
    println!("fill {fill_low:.3}–{fill_high:.3}, tilt {tilt_low:.2}°–{tilt_high:.2}°");
    assert!(
        fill_low <= 0.025 && fill_high >= 0.45,
        "fill {fill_low}–{fill_high}"
    );
    assert!(
        tilt_low <= 0.01 && (tilt_high - 50.0).abs() <= 0.01,
        "tilt {tilt_low}–{tilt_high}"
    );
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
    let sheet = rectangle([0.0, 0.3], [-0.2, 0.2], 0.02, 230);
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
    // The reference itself, against the pinhole by hand, with fx ≠ fy and an oblique pose.
    let mut pinhole = pinhole();
    (pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy) = (407.1, 351.3, 330.2, 198.7);
    for pose in [camera(0.4, 0.6, 1.1, 0.3), camera(0.3, 0.0, 0.0, 0.0)] {
        let m = project(&pinhole, &pose.inverse(), &marker(7).corners_in_world());
        for (j, (got, want)) in m
            .pixels
            .iter()
            .zip(pixels_by_hand(&pinhole, &pose))
            .enumerate()
        {
            assert!(
                (got - want).norm() < 1e-9,
                "corner {j}: {got} against {want}"
            );
            assert_eq!(m.status[j], CornerStatus::Visible);
        }
    }
}

/// OpenCV's three corner refinements over the pose set: every pose detected and trusted, and
/// the RMS error of each (printed with `--nocapture`). `subpix` is the default because it is the
/// most accurate here.
#[test]
fn the_three_corner_refinements_compared() {
    let mut means = Vec::new();
    for refinement in [
        CornerRefinement::Subpix,
        CornerRefinement::Contour,
        CornerRefinement::Apriltag,
    ] {
        let errors: Vec<f64> = poses()
            .iter()
            .map(|(name, pose)| {
                see(pose, Degradation::default(), &[], 7, refinement)
                    .trusted_error()
                    .unwrap_or_else(|| panic!("{refinement:?}: {name}: not detected"))
            })
            .collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let worst = errors.iter().copied().fold(0.0, f64::max);
        eprintln!("{refinement:?}: RMS corner error mean {mean:.3} px, worst {worst:.3} px");
        means.push(mean);
    }
    assert!(means[0] <= means[1] && means[0] <= means[2], "{means:?}");
}

/// A pose whose detection the gates pass, for the rejection tests.
fn clean_view() -> Seen {
    let seen = see(
        &camera(distance_for(0.1), 0.3, 1.0, 0.2),
        Degradation::default(),
        &[],
        7,
        CornerRefinement::Subpix,
    );
    assert!(seen.trusted_error().is_some());
    seen
}

#[test]
fn corners_that_are_not_where_the_refinement_converges_are_rejected() {
    let seen = clean_view();
    let corners = seen.corners.expect("detected");
    // Every corner 2.5 px off, as an unrefined whole-pixel detection can be.
    let off = corners.map(|c| c + Vector2::new(2.5, -1.5));
    assert!(
        matches!(seen.verdict(&off), Err(Rejection::NotConverged { .. })),
        "{:?}",
        seen.verdict(&off)
    );
}

#[test]
fn a_spiked_corner_is_rejected() {
    let seen = clean_view();
    let mut spiked = seen.corners.expect("detected");
    spiked[2] += Vector2::new(9.0, 12.0);
    assert!(seen.verdict(&spiked).is_err());
}

#[test]
fn a_corner_at_the_image_border_is_rejected() {
    let seen = clean_view();
    let mut corners = seen.corners.expect("detected");
    corners[1] = Point2::new(f64::from(pinhole().width) - 1.5, corners[1].y);
    assert!(
        matches!(
            seen.verdict(&corners),
            Err(Rejection::NearBorder { corner: 1, .. })
        ),
        "{:?}",
        seen.verdict(&corners)
    );
}

/// A sheet 1 cm above the marker covering its top-left corner: the detector still finds a
/// marker, with that corner where the sheet's edge crosses the marker's, 11 px off. At the pose
/// those corners imply, the quiet zone and the cells are out of place: rejected, however light
/// the sheet.
#[test]
fn a_marker_with_a_corner_covered_is_rejected_even_when_the_detector_finds_it() {
    for shade in [160, 250] {
        let sheet = rectangle([-0.3, -0.04], [0.04, 0.3], 0.01, shade);
        let seen = see(
            &camera(distance_for(0.1), 0.3, 1.0, 0.2),
            Degradation::default(),
            &[sheet],
            7,
            CornerRefinement::Subpix,
        );
        let corners = seen.corners.expect("the detector finds the covered marker");
        let ideal = seen.detector.ideal_pixels(&corners).expect("ideal");
        let off = farthest_apart(&ideal, &seen.reference.pixels);
        assert!(off > 5.0, "the covered corner is {off} px off");
        assert!(
            matches!(seen.verdict(&corners), Err(Rejection::Covered { .. })),
            "shade {shade}: {:?}",
            seen.verdict(&corners)
        );
    }
}

/// The largest distance between corresponding corners of two detections, px.
pub(crate) fn farthest_apart(a: &[Point2<f64>; POINTS], b: &[Point2<f64>; POINTS]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// The detector of marker 7 with `subpix` refinement.
fn subpix_detector(pinhole: &Pinhole) -> Detector {
    Detector::new(pinhole, &marker(7), None, CornerRefinement::Subpix).expect("detector")
}

/// A rendered frame of the marker seen from `world_from_camera`, clean.
fn frame_from(world_from_camera: &Isometry3<f64>) -> opencv::core::Mat {
    let pinhole = pinhole();
    let drawn = marker(7);
    let draw_detector =
        Detector::new(&pinhole, &drawn, None, CornerRefinement::Subpix).expect("detector");
    let mut renderer = Renderer::new(
        &pinhole,
        &drawn,
        draw_detector.dictionary(),
        Degradation::default(),
    )
    .expect("renderer");
    renderer
        .render(world_from_camera, &drawn.world_from_marker, &table(), &[])
        .expect("render")
}

#[test]
fn a_tracked_detection_finds_the_corners_the_whole_frame_search_finds() {
    let pinhole = pinhole();
    let detector = subpix_detector(&pinhole);
    let poses = poses();
    let mut searched_regions = 0;
    let mut largest_difference: f64 = 0.0;
    for (name, pose) in &poses {
        // Prime the track on this pose, then look again after the camera moved 3 mm sideways.
        let mut track = Track::new(0.5);
        let primed = detector
            .detect_tracked(&frame_from(pose), &track)
            .expect("detect");
        track.update(primed.corners.as_ref());
        let moved = pose * Isometry3::translation(0.003, -0.002, 0.0);
        let frame = frame_from(&moved);
        let region = track.region(pinhole.width, pinhole.height);
        searched_regions += usize::from(region.is_some());
        let tracked = detector.detect_tracked(&frame, &track).expect("detect");
        let whole = detector.detect(&frame).expect("detect");
        let (Some(tracked), Some(whole)) = (tracked.corners, whole.corners) else {
            panic!("{name}: tracked {tracked:?}, whole frame {whole:?}");
        };
        largest_difference = largest_difference.max(farthest_apart(&tracked, &whole));
        let reference = project(&pinhole, &moved.inverse(), &marker(7).corners_in_world());
        let rms = ((0..POINTS)
            .map(|j| (tracked[j] - reference.pixels[j]).norm_squared())
            .sum::<f64>()
            / POINTS as f64)
            .sqrt();
        assert!(
            rms <= 0.5,
            "{name}: tracked RMS {rms} px from the projection"
        );
    }
    // The small and middle fills leave a region smaller than most of the frame; the largest
    // fills are searched whole.
    assert!(
        2 * searched_regions >= poses.len(),
        "{searched_regions} regions searched of {} poses",
        poses.len()
    );
    assert!(
        largest_difference <= 0.001,
        "tracked and whole-frame corners differ by up to {largest_difference} px"
    );
}

#[test]
fn a_lost_track_falls_back_to_the_whole_frame_in_the_same_frame() {
    let pinhole = pinhole();
    let detector = subpix_detector(&pinhole);
    let mut track = Track::new(0.5);
    let near = camera(distance_for(0.05), 0.0, 0.0, 0.0);
    let primed = detector
        .detect_tracked(&frame_from(&near), &track)
        .expect("detect");
    track.update(primed.corners.as_ref());
    assert!(track.region(pinhole.width, pinhole.height).is_some());
    // The camera swings so that the marker lands in another part of the frame.
    let swung = near * Isometry3::rotation(Vector3::new(0.12, 0.15, 0.0));
    let frame = frame_from(&swung);
    let found = detector.detect_tracked(&frame, &track).expect("detect");
    track.update(found.corners.as_ref());
    let reference = project(&pinhole, &swung.inverse(), &marker(7).corners_in_world());
    let corners = found.corners.expect("found by the whole-frame search");
    for (c, r) in corners.iter().zip(&reference.pixels) {
        assert!((c - r).norm() < 1.0, "corner {c} vs projection {r}");
    }
    // The track follows the marker to its new place.
    let region = track
        .region(pinhole.width, pinhole.height)
        .expect("a region");
    let inside = |p: &Point2<f64>| {
        f64::from(region.x) <= p.x
            && p.x <= f64::from(region.x + region.width)
            && f64::from(region.y) <= p.y
            && p.y <= f64::from(region.y + region.height)
    };
    assert!(corners.iter().all(inside), "{region:?} vs {corners:?}");
}

#[test]
fn a_marker_found_at_half_resolution_is_measured_at_full_resolution() {
    let pinhole = pinhole();
    let detector = subpix_detector(&pinhole);
    let poses = poses();
    let mut largest_difference: f64 = 0.0;
    let mut looked_in_a_region = 0;
    for (name, pose) in &poses {
        let frame = frame_from(pose);
        let found = detector
            .detect_tracked(&frame, &Track::new(0.5))
            .expect("detect");
        let whole = detector.detect(&frame).expect("detect");
        let (Some(found), Some(whole)) = (found.corners, whole.corners) else {
            panic!("{name}: found at half resolution {found:?}, whole frame {whole:?}");
        };
        largest_difference = largest_difference.max(farthest_apart(&found, &whole));
        // Where the region around the corners is smaller than most of the frame, the corners
        // came from the full-resolution look in it, not from a whole-frame search.
        let mut around = Track::new(1.0);
        around.update(Some(&whole));
        looked_in_a_region += usize::from(around.region(pinhole.width, pinhole.height).is_some());
    }
    assert!(
        2 * looked_in_a_region >= poses.len(),
        "{looked_in_a_region} of {} poses measured in a region",
        poses.len()
    );
    assert!(
        largest_difference <= 0.001,
        "corners found at half resolution differ from the whole-frame ones by up to {largest_difference} px"
    );
}

#[test]
fn the_half_resolution_search_finds_markers_down_to_32_pixels() {
    let pinhole = pinhole();
    let detector = subpix_detector(&pinhole);
    // Measured: every side from 31 px up to 52° (from 24 px head-on, from 37 px at 60°),
    // where the whole frame at full resolution finds 20 px.
    for tilt_deg in [0.0, 30.0, 52.0] {
        for side in 32..=80 {
            // Head-on, the marker's side spans `side` pixels at this distance; tilted, its
            // near edge a little more and its far edge less.
            let distance = pinhole.fx * 0.1 / f64::from(side);
            let pose = camera(distance, f64::to_radians(tilt_deg), 0.3, 0.2);
            let frame = frame_from(&pose);
            let whole = detector.detect(&frame).expect("detect").corners;
            let found = detector
                .detect_tracked(&frame, &Track::new(0.5))
                .expect("detect")
                .corners;
            assert!(
                whole.is_some(),
                "side {side} px, tilt {tilt_deg}°: whole frame"
            );
            assert!(
                found.is_some(),
                "side {side} px, tilt {tilt_deg}°: half resolution"
            );
        }
    }
}

/// A region rendered alone is the whole frame there, as the detector sees it: the corners
/// found in the region are those found in the same region of the whole frame (at every pose of
/// the set, with a sheet over part of the table, in regions around the marker and cutting
/// through it); the pixels agree but for a few gray levels on anti-aliased edges that OpenCV
/// clips at the region's side (not the marker's, which is warped, not drawn), and beyond the
/// region's guard band the frame keeps what it had.
#[test]
fn a_region_renders_as_the_whole_frame_does_there() {
    use opencv::core::{Point, Rect, Scalar};
    use opencv::prelude::*;
    let pinhole = pinhole();
    let drawn = marker(7);
    let detector = subpix_detector(&pinhole);
    let mut renderer = Renderer::new(
        &pinhole,
        &drawn,
        detector.dictionary(),
        Degradation::default(),
    )
    .expect("renderer");
    // A sheet over the table beside the marker (past its quiet zone), so an object is drawn too.
    let sheet = rectangle([0.09, 0.3], [-0.2, 0.2], 0.02, 230);
    let (w, h) = (pinhole.width as i32, pinhole.height as i32);
    let g = dmp_ibvs::vision::REGION_GUARD_PX;
    let (mut compared, mut differing, mut largest, mut corners_apart) =
        (0usize, 0usize, 0u8, 0.0f64);
    let mut found = 0;
    for (name, pose) in poses() {
        let objects = [sheet.clone()];
        let whole = renderer
            .render(&pose, &drawn.world_from_marker, &table(), &objects)
            .expect("render");
        let Some(corners) = detector.detect(&whole).expect("detect").corners else {
            continue;
        };
        let (x0, y0) = corners
            .iter()
            .fold((f64::MAX, f64::MAX), |(x, y), p| (x.min(p.x), y.min(p.y)));
        let (x1, y1) = corners
            .iter()
            .fold((f64::MIN, f64::MIN), |(x, y), p| (x.max(p.x), y.max(p.y)));
        let around = Rect::new(
            x0 as i32 - 24,
            y0 as i32 - 24,
            (x1 - x0) as i32 + 48,
            (y1 - y0) as i32 + 48,
        );
        let regions = [
            around,
            Rect::new(
                around.x + around.width / 2,
                around.y,
                around.width,
                around.height / 2,
            ),
            Rect::new(0, 0, 97, 61),
            Rect::new(w - 130, h - 77, 130, 77),
        ];
        for (k, region) in regions.into_iter().enumerate() {
            let region = region & Rect::new(0, 0, w, h);
            let mut frame = renderer.blank_frame().expect("frame");
            frame.set_to_def(&Scalar::all(123.0)).expect("garbage");
            renderer
                .render_into(
                    &mut frame,
                    Some(region),
                    &pose,
                    &drawn.world_from_marker,
                    &table(),
                    &objects,
                )
                .expect("render a region");
            let guarded = Rect::new(
                region.x - g,
                region.y - g,
                region.width + 2 * g,
                region.height + 2 * g,
            );
            for y in 0..h {
                for x in 0..w {
                    let got = *frame.at_2d::<u8>(y, x).expect("pixel");
                    if region.contains(Point::new(x, y)) {
                        let want = *whole.at_2d::<u8>(y, x).expect("pixel");
                        compared += 1;
                        differing += usize::from(got != want);
                        largest = largest.max(got.abs_diff(want));
                    } else if !guarded.contains(Point::new(x, y)) {
                        assert_eq!(got, 123, "{name}: pixel ({x}, {y}) outside {guarded:?}");
                    }
                }
            }
            if k == 0 {
                let alone = detector.detect_region(&frame, region).expect("detect");
                let within = detector.detect_region(&whole, region).expect("detect");
                let (Some(alone), Some(within)) = (alone, within) else {
                    panic!(
                        "{name}: the marker in {region:?} of the region alone or of the whole frame not found"
                    );
                };
                let (Some(a), Some(b)) = (alone.corners, within.corners) else {
                    unreachable!()
                };
                corners_apart = corners_apart.max(farthest_apart(&a, &b));
                found += 1;
            }
        }
    }
    println!(
        "{compared} pixels compared, {differing} differ, by at most {largest}; corners of {found} poses at most {corners_apart:.2e} px apart"
    );
    assert!(found >= 10, "{found} poses with the marker found");
    assert!(corners_apart <= 1e-3, "corners {corners_apart} px apart");
    assert!(largest <= 8, "a pixel {largest} gray levels off");
    assert!(
        differing * 200 <= compared,
        "{differing} of {compared} pixels differ"
    );
}
