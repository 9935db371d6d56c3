//! Stage 2 of a control step, the camera: when a frame is due, the marker corners from the
//! feature source (projection, or a rendered frame through the ArUco detector), then the faults
//! injected on purpose, the trust gates, the latency, the hold over short gaps; then `e_i` and
//! ė̂_i for the supervisor and IBVS.

use super::Simulation;
use super::record::{CameraFrame, Sensed};
use crate::faults::Frame;
use crate::features::{self, CornerStatus, Measurement};
use crate::ibvs;
use crate::vision::{Track, VisionError};
use nalgebra::{Isometry3, Point3, Vector6};

impl Simulation {
    /// The detector's track of the marker (detected features with `vision.search = "track"`).
    pub fn track(&self) -> Option<&Track> {
        self.vision.as_ref()?.track.as_ref()
    }

    /// Take a camera frame if one is due at `t` and update the held features and ė̂_i.
    pub(super) fn sense(
        &mut self,
        t: f64,
        world_from_camera: &Isometry3<f64>,
        xi_c: &Vector6<f64>,
    ) -> Result<Sensed, VisionError> {
        let due = t + 1e-9 >= self.frames_taken as f64 / self.scene.rates.camera_hz;
        if !due {
            return Ok(Sensed::default());
        }
        self.frames_taken += 1;
        self.timings.frames += 1;
        let marker = self.marker.at(t);
        let projected = features::measure(&self.world, &self.pinhole, &marker, world_from_camera);
        let (measurement, sensed) = if self.vision.is_some() {
            self.detect(world_from_camera, &marker.world_from_marker, &projected)?
        } else {
            self.corrupt_projection(&projected)
        };
        // The fault and the rejection travel with their frame through the latency.
        let frame = self.faults.delay(Frame {
            measurement,
            fault: sensed.fault,
            rejection: sensed.rejection,
        });
        let mut sensed = Sensed {
            fault: frame.fault,
            rejection: frame.rejection,
            ..sensed
        };
        let measurement = frame.measurement;
        let Some(measurement) = self.hold(measurement) else {
            // A missing frame within `vision.hold_frames`: the features of the last complete
            // frame stay, as between camera frames.
            sensed.frame = Some(self.measurement.clone());
            return Ok(sensed);
        };
        if measurement.is_complete() {
            let e_i = self.ibvs.error(&measurement.s);
            let model = ibvs::model_feature_rate(&self.ibvs, &measurement.s, xi_c);
            self.rate_estimator.update(t, &e_i, &model);
        } else {
            self.rate_estimator.reset();
        }
        self.measurement = measurement.clone();
        sensed.frame = Some(measurement);
        Ok(sensed)
    }

    /// `None` when the frame lacks the marker but fewer than `vision.hold_frames` frames in a
    /// row have, and the held features are complete; the measurement otherwise.
    fn hold(&mut self, measurement: Measurement) -> Option<Measurement> {
        if measurement.is_complete() {
            self.frames_missing = 0;
            return Some(measurement);
        }
        self.frames_missing += 1;
        if self.frames_missing <= self.scene.vision.hold_frames && self.measurement.is_complete() {
            return None;
        }
        Some(measurement)
    }

    /// The `projected` source: the projection's corners when all four are in view, with the
    /// faults applied to them.
    fn corrupt_projection(&mut self, projected: &Measurement) -> (Measurement, Sensed) {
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
        (
            measurement,
            Sensed {
                fault,
                ..Sensed::default()
            },
        )
    }

    /// The `detected` source: render the frame, run the detector, inject faults, and hand on
    /// the corners only when the trust gates pass them.
    fn detect(
        &mut self,
        world_from_camera: &Isometry3<f64>,
        world_from_marker: &Isometry3<f64>,
        projected: &Measurement,
    ) -> Result<(Measurement, Sensed), VisionError> {
        let Some(vision) = &mut self.vision else {
            return Ok((projected.clone(), Sensed::default()));
        };
        let started = std::time::Instant::now();
        let eye = Point3::from(world_from_camera.translation.vector);
        let (table, objects) = self.world.surfaces(&eye);
        let image =
            vision
                .renderer
                .render(world_from_camera, world_from_marker, &table, &objects)?;
        let rendered = std::time::Instant::now();
        let detection = match &vision.track {
            Some(track) => vision.detector.detect_tracked(&image, track)?,
            None => vision.detector.detect(&image)?,
        };
        let mut corners = detection.corners;
        let fault = self.faults.corrupt(&mut corners);
        let mut rejection = None;
        if let Some(recorded) = corners {
            let ideal = vision.detector.ideal_pixels(&recorded)?;
            if let Err(reason) = vision.gates.check(&image, &recorded, &ideal)? {
                rejection = Some((reason, ideal));
                corners = None;
            }
        }
        // The track follows accepted corners only: a dropped or rejected detection is lost.
        if let Some(track) = &mut vision.track {
            track.update(corners.as_ref());
        }
        let absent = match (&rejection, fault) {
            (Some(_), _) => CornerStatus::Rejected,
            (None, Some(_)) => CornerStatus::Dropped,
            (None, None) => CornerStatus::Hidden,
        };
        let measurement = vision
            .detector
            .measurement(corners.as_ref(), projected, absent)?;
        self.timings.render += rendered - started;
        self.timings.detect += rendered.elapsed();
        use opencv::prelude::MatTraitConstManual as _;
        let camera_frame = CameraFrame {
            image: image.data_bytes()?.to_vec(),
            width: self.pinhole.width,
            height: self.pinhole.height,
            detection,
            projected: projected.clone(),
        };
        Ok((
            measurement,
            Sensed {
                frame: None,
                camera_frame: Some(camera_frame),
                fault,
                rejection,
            },
        ))
    }
}
