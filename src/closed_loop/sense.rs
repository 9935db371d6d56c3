//! Stage 2 of a control step, camera & features: when a frame is due, the marker corners from
//! the feature source (projection, or a rendered frame through the ArUco detector), then the
//! faults injected on purpose, the trust gates, the latency and the hold over short gaps, and,
//! for a servo law that needs it, the marker's pose from the corners. What it hands the
//! controller is the frame's news: features found (with the pose), not found, or no new frame.

use super::record::{CameraFrame, VisionTimings};
use crate::camera::{Marker, Pinhole};
use crate::faults::{Faults, Frame};
use crate::features::{self, CornerStatus, Measurement};
use crate::vision::trust::{RejectedCorners, TrustGates};
use crate::vision::{Detector, Renderer, SquarePose, Track, VisionError};
use crate::world::World;
use dmp_ibvs_control::controller::{Camera, TargetPose};
use dmp_ibvs_control::features::FeatureVector;
use nalgebra::{Isometry3, Point3};

/// The renderer, detector and trust gates of the `detected` feature source.
pub(super) struct Vision {
    pub(super) renderer: Renderer,
    pub(super) detector: Detector,
    pub(super) gates: TrustGates,
    /// Where the detector looks next (`vision.search = "track"`); `None` searches every
    /// frame whole.
    pub(super) track: Option<Track>,
    /// The frame buffer, rendered into at every camera frame: whole, or only the region the
    /// detector searches (the pixels elsewhere are an older frame's, and nothing reads them).
    pub(super) frame: opencv::core::Mat,
}

/// What the camera stage produced this step.
pub(super) struct Sensed {
    /// The features of the camera frame taken at this step, if one was due.
    pub(super) frame: Option<Measurement>,
    /// The rendered frame (`features = "detected"`).
    pub(super) camera_frame: Option<Box<CameraFrame>>,
    /// A fault injected into this frame.
    pub(super) fault: Option<crate::faults::Fault>,
    /// A detection the trust gates rejected.
    pub(super) rejection: Option<RejectedCorners>,
    /// The news for the controller.
    pub(super) camera: Camera,
    /// The corners' projection at this step without occlusion (the truth the theory compares
    /// the estimates with).
    pub(super) truth: Measurement,
}

/// What the camera stage carries from one step to the next, for a snapshot (issue 30): the
/// OpenCV objects carry nothing between frames but the renderer's noise stream, so they stay
/// in the stage.
#[derive(Clone)]
pub(super) struct SensingState {
    measurement: Measurement,
    frames_taken: u64,
    frames_missing: usize,
    faults: Faults,
    track: Option<Track>,
    noise: Option<dmp_ibvs_control::rng::Rng>,
}

/// The camera and the feature pipeline behind it.
pub(super) struct Sensing {
    pub(super) pinhole: Pinhole,
    vision: Option<Vision>,
    faults: Faults,
    camera_hz: f64,
    /// The camera frame's image goes to telemetry every this many frames
    /// (`vision.image_log_hz`); never when `None`.
    image_every: Option<u64>,
    hold_frames: usize,
    /// The marker's square, when the servo law needs its pose (`servo`).
    square_pose: Option<SquarePose>,
    /// The features held from the latest camera frame.
    measurement: Measurement,
    frames_taken: u64,
    /// Camera frames in a row without complete features.
    frames_missing: usize,
    pub(super) timings: VisionTimings,
}

impl Sensing {
    /// The camera `pinhole` with `vision` (detected features) or without (projected), and the
    /// marker's square to estimate its pose with (when the servo law needs it), holding
    /// `measurement` until the first frame.
    pub(super) fn new(
        scene: &crate::scene::Scene,
        pinhole: Pinhole,
        vision: Option<Vision>,
        square_pose: Option<SquarePose>,
        measurement: Measurement,
    ) -> Self {
        Self {
            pinhole,
            vision,
            faults: Faults::new(&scene.faults),
            camera_hz: scene.rates.camera_hz,
            image_every: image_every(scene),
            hold_frames: scene.vision.hold_frames,
            square_pose,
            measurement,
            frames_taken: 0,
            frames_missing: 0,
            timings: VisionTimings::default(),
        }
    }

    /// The detector's track of the marker (detected features with `vision.search = "track"`).
    pub(super) fn track(&self) -> Option<&Track> {
        self.vision.as_ref()?.track.as_ref()
    }

    /// Camera frames taken.
    pub(super) fn frames_taken(&self) -> u64 {
        self.frames_taken
    }

    /// Its state between steps.
    pub(super) fn state(&self) -> SensingState {
        SensingState {
            measurement: self.measurement.clone(),
            frames_taken: self.frames_taken,
            frames_missing: self.frames_missing,
            faults: self.faults.clone(),
            track: self.vision.as_ref().and_then(|v| v.track.clone()),
            noise: self
                .vision
                .as_ref()
                .map(|v| v.renderer.noise_stream().clone()),
        }
    }

    /// Put back the state a snapshot took of this stage.
    pub(super) fn restore(&mut self, state: &SensingState) {
        self.measurement = state.measurement.clone();
        self.frames_taken = state.frames_taken;
        self.frames_missing = state.frames_missing;
        self.faults = state.faults.clone();
        if let Some(vision) = &mut self.vision {
            vision.track = state.track.clone();
            if let Some(noise) = &state.noise {
                vision.renderer.restore_noise_stream(noise.clone());
            }
        }
    }

    /// The features held from the latest camera frame.
    pub(super) fn measurement(&self) -> &Measurement {
        &self.measurement
    }

    /// Take a camera frame of `marker`, at `world_from_marker` at `t`, in `world` if one is
    /// due at `t`.
    pub(super) fn sense(
        &mut self,
        t: f64,
        world: &World,
        marker: &Marker,
        world_from_marker: &Isometry3<f64>,
        world_from_camera: &Isometry3<f64>,
    ) -> Result<Sensed, VisionError> {
        let corners = marker.corners_at(world_from_marker);
        let truth = features::project(&self.pinhole, &world_from_camera.inverse(), &corners);
        let mut sensed = Sensed {
            frame: None,
            camera_frame: None,
            fault: None,
            rejection: None,
            camera: Camera::NoNewFrame,
            truth,
        };
        let due = t + 1e-9 >= self.frames_taken as f64 / self.camera_hz;
        if !due {
            return Ok(sensed);
        }
        let keep_image = self
            .image_every
            .is_some_and(|every| self.frames_taken.is_multiple_of(every));
        self.frames_taken += 1;
        self.timings.frames += 1;
        let projected = features::measure(world, &self.pinhole, &corners, world_from_camera);
        let (measurement, fault, rejection) = match &mut self.vision {
            Some(vision) => {
                let seen = vision.detect(
                    world,
                    &self.pinhole,
                    world_from_camera,
                    world_from_marker,
                    &projected,
                    keep_image,
                    &mut self.faults,
                    &mut self.timings,
                )?;
                sensed.camera_frame = Some(Box::new(seen.camera_frame));
                (seen.measurement, seen.fault, seen.rejection)
            }
            None => {
                let (measurement, fault) = self.corrupt_projection(&projected);
                (measurement, fault, None)
            }
        };
        // The fault and the rejection travel with their frame through the latency.
        let frame = self.faults.delay(Frame {
            measurement,
            fault,
            rejection,
        });
        sensed.fault = frame.fault;
        sensed.rejection = frame.rejection;
        let Some(measurement) = self.hold(frame.measurement) else {
            // A missing frame within `vision.hold_frames`: the features of the last complete
            // frame stay, as between camera frames.
            sensed.frame = Some(self.measurement.clone());
            return Ok(sensed);
        };
        sensed.camera = match measurement.is_complete() {
            true => self.found(&measurement.s)?,
            false => Camera::NotFound,
        };
        self.measurement = measurement.clone();
        sensed.frame = Some(measurement);
        Ok(sensed)
    }

    /// A frame's complete features `s`, with the marker's pose when the law needs it (none when
    /// no pose of the square has every corner in front of the camera).
    fn found(&self, s: &FeatureVector) -> Result<Camera, VisionError> {
        let Some(square) = &self.square_pose else {
            return Ok(Camera::Found(*s));
        };
        let ideal = std::array::from_fn(|j| {
            let normalized = nalgebra::Point2::new(s[2 * j], s[2 * j + 1]);
            self.pinhole.pixel_from_normalized(&normalized)
        });
        let Some((camera_from_target, _residual)) = square.fit(&ideal)? else {
            return Ok(Camera::Found(*s));
        };
        let depths = square
            .corners()
            .map(|corner| (camera_from_target * corner).z);
        let pose = TargetPose {
            camera_from_target,
            depths,
        };
        Ok(Camera::FoundWithPose(*s, pose))
    }

    /// `None` when the frame lacks the marker but fewer than `vision.hold_frames` frames in a
    /// row have, and the held features are complete; the measurement otherwise.
    fn hold(&mut self, measurement: Measurement) -> Option<Measurement> {
        if measurement.is_complete() {
            self.frames_missing = 0;
            return Some(measurement);
        }
        self.frames_missing += 1;
        if self.frames_missing <= self.hold_frames && self.measurement.is_complete() {
            return None;
        }
        Some(measurement)
    }

    /// The `projected` source: the projection's corners when all four are in view, with the
    /// faults applied to them.
    fn corrupt_projection(
        &mut self,
        projected: &Measurement,
    ) -> (Measurement, Option<crate::faults::Fault>) {
        let mut corners = projected.is_complete().then_some(projected.pixels);
        let fault = self.faults.corrupt(&mut corners);
        let measurement = match (fault, corners) {
            (None, _) => projected.clone(),
            (Some(_), None) => projected.with_visible_marked(CornerStatus::Dropped),
            (Some(_), Some(pixels)) => Measurement::found(
                &self.pinhole,
                &pixels.map(|p| self.pinhole.normalized_from_pixel(&p)),
                projected.depths,
            ),
        };
        (measurement, fault)
    }
}

/// Every how many camera frames the image goes to telemetry: `vision.image_log_hz` of
/// `rates.camera_hz`, none at 0 Hz.
fn image_every(scene: &crate::scene::Scene) -> Option<u64> {
    let hz = scene.vision.image_log_hz;
    (hz > 0.0).then(|| (scene.rates.camera_hz / hz).round().max(1.0) as u64)
}

/// What the detector made of a rendered frame.
struct Seen {
    measurement: Measurement,
    camera_frame: CameraFrame,
    fault: Option<crate::faults::Fault>,
    rejection: Option<RejectedCorners>,
}

impl Vision {
    /// The `detected` source: render the frame, run the detector, inject faults, and hand on
    /// the corners only when the trust gates pass them. With a track and no degradation, only
    /// the region the detector searches is rendered, and the rest of the frame when the
    /// detector or the gates need it, or when the image is kept (`keep_image`) for telemetry.
    #[allow(clippy::too_many_arguments)]
    fn detect(
        &mut self,
        world: &World,
        pinhole: &Pinhole,
        world_from_camera: &Isometry3<f64>,
        world_from_marker: &Isometry3<f64>,
        projected: &Measurement,
        keep_image: bool,
        faults: &mut Faults,
        timings: &mut VisionTimings,
    ) -> Result<Seen, VisionError> {
        let started = std::time::Instant::now();
        let eye = Point3::from(world_from_camera.translation.vector);
        let (table, objects) = world.surfaces(&eye);
        let region = match &self.track {
            Some(track) if !keep_image && self.renderer.renders_regions() => {
                track.region(pinhole.width, pinhole.height)
            }
            _ => None,
        };
        let mut rendering = std::time::Duration::ZERO;
        let mut render = |renderer: &mut Renderer, frame: &mut opencv::core::Mat, region| {
            let begun = std::time::Instant::now();
            let rendered = renderer.render_into(
                frame,
                region,
                world_from_camera,
                world_from_marker,
                &table,
                &objects,
            );
            rendering += begun.elapsed();
            rendered
        };
        render(&mut self.renderer, &mut self.frame, region)?;
        // The part of the frame rendered; `None` once it is whole.
        let mut partial = region;
        let detection = match (&self.track, region) {
            (Some(track), Some(region)) => {
                match self.detector.detect_region(&self.frame, region)? {
                    Some(found) => found,
                    None => {
                        render(&mut self.renderer, &mut self.frame, None)?;
                        partial = None;
                        self.detector.detect_lost(&self.frame, track, true)?
                    }
                }
            }
            (Some(track), None) => self.detector.detect_tracked(&self.frame, track)?,
            (None, _) => self.detector.detect(&self.frame)?,
        };
        let mut corners = detection.corners;
        let fault = faults.corrupt(&mut corners);
        // The gates read around the corners they are given (a spiked one included).
        if let (Some(region), Some(recorded)) = (partial, &corners) {
            let footprint = self.gates.footprint(recorded);
            if (footprint & region) != footprint {
                render(&mut self.renderer, &mut self.frame, None)?;
            }
        }
        let image = &self.frame;
        let mut rejection = None;
        if let Some(recorded) = corners {
            let ideal = self.detector.ideal_pixels(&recorded)?;
            if let Err(reason) = self.gates.check(image, &recorded, &ideal)? {
                rejection = Some((reason, ideal));
                corners = None;
            }
        }
        // The track follows accepted corners only: a dropped or rejected detection is lost.
        if let Some(track) = &mut self.track {
            track.update(corners.as_ref());
        }
        let absent = match (&rejection, fault) {
            (Some(_), _) => CornerStatus::Rejected,
            (None, Some(_)) => CornerStatus::Dropped,
            (None, None) => CornerStatus::Hidden,
        };
        let measurement = self
            .detector
            .measurement(corners.as_ref(), projected, absent)?;
        timings.render += rendering;
        timings.detect += started.elapsed().saturating_sub(rendering);
        use opencv::prelude::MatTraitConstManual as _;
        let camera_frame = CameraFrame {
            image: keep_image
                .then(|| image.data_bytes().map(<[u8]>::to_vec))
                .transpose()?,
            width: pinhole.width,
            height: pinhole.height,
            detection,
            projected: projected.clone(),
        };
        Ok(Seen {
            measurement,
            camera_frame,
            fault,
            rejection,
        })
    }
}
