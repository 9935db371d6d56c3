//! OpenCV's ArUco detector (contrib `aruco`, OpenCV 4.6) with sub-pixel corner refinement: the
//! paper's "features match" is the scene's marker id found in the frame.

use super::VisionError;
use super::render::camera_matrix;
use super::track::{Track, region_around};
use crate::camera::{Marker, Pinhole};
use crate::features::{CornerStatus, Measurement};
use crate::scene::CornerRefinement;
use dmp_ibvs_control::features::POINTS;
use nalgebra::Point2;
use opencv::core::{self, Mat, Point2f, Ptr, Rect, Vector};
use opencv::prelude::*;
use opencv::{aruco, calib3d, imgproc};

/// What the detector found in one frame.
#[derive(Debug, Clone, Default)]
pub struct Detection {
    /// The scene's marker corners (paper's order), in recorded pixels, when found.
    pub corners: Option<[Point2<f64>; POINTS]>,
    /// Other markers found (ids not the scene's) in the area searched last, their corners in
    /// pixels.
    pub other_markers: Vec<(i32, [Point2<f64>; POINTS])>,
    /// Candidates the detector rejected in the area searched last, in pixels.
    pub rejected: Vec<Vec<Point2<f64>>>,
}

/// The detector for one marker and camera.
pub struct Detector {
    dictionary: Ptr<aruco::Dictionary>,
    parameters: Ptr<aruco::DetectorParameters>,
    /// The scaled whole-frame search's: no corner refinement (its corners only place the
    /// full-resolution look), and candidates allowed nearer the border, which is nearer in
    /// scaled pixels.
    coarse_parameters: Ptr<aruco::DetectorParameters>,
    id: i32,
    refinement: CornerRefinement,
    pinhole: Pinhole,
    camera_matrix: Mat,
    distortion: Option<Mat>,
}

/// OpenCV's predefined dictionary of that name.
pub fn dictionary(name: &str) -> Result<Ptr<aruco::Dictionary>, VisionError> {
    use aruco::PREDEFINED_DICTIONARY_NAME as D;
    let id = match name {
        "DICT_4X4_50" => D::DICT_4X4_50,
        "DICT_4X4_100" => D::DICT_4X4_100,
        "DICT_4X4_250" => D::DICT_4X4_250,
        "DICT_4X4_1000" => D::DICT_4X4_1000,
        "DICT_5X5_50" => D::DICT_5X5_50,
        "DICT_5X5_100" => D::DICT_5X5_100,
        "DICT_5X5_250" => D::DICT_5X5_250,
        "DICT_5X5_1000" => D::DICT_5X5_1000,
        "DICT_6X6_50" => D::DICT_6X6_50,
        "DICT_6X6_100" => D::DICT_6X6_100,
        "DICT_6X6_250" => D::DICT_6X6_250,
        "DICT_6X6_1000" => D::DICT_6X6_1000,
        "DICT_7X7_50" => D::DICT_7X7_50,
        "DICT_7X7_100" => D::DICT_7X7_100,
        "DICT_7X7_250" => D::DICT_7X7_250,
        "DICT_7X7_1000" => D::DICT_7X7_1000,
        "DICT_ARUCO_ORIGINAL" => D::DICT_ARUCO_ORIGINAL,
        "DICT_APRILTAG_16h5" => D::DICT_APRILTAG_16h5,
        "DICT_APRILTAG_25h9" => D::DICT_APRILTAG_25h9,
        "DICT_APRILTAG_36h10" => D::DICT_APRILTAG_36h10,
        // The scene validation admits only the names above and this one.
        _ => D::DICT_APRILTAG_36h11,
    };
    Ok(aruco::get_predefined_dictionary(id)?)
}

/// One thresholding scale (a 13 px window) instead of OpenCV's three (3, 13, 23): rendered
/// frames are evenly lit, and thresholding is the largest cost per frame.
fn one_threshold_scale(parameters: &mut Ptr<aruco::DetectorParameters>) {
    parameters.set_adaptive_thresh_win_size_min(13);
    parameters.set_adaptive_thresh_win_size_max(13);
}

fn corners_of(points: &Vector<Point2f>) -> Vec<Point2<f64>> {
    points
        .iter()
        .map(|p| Point2::new(f64::from(p.x), f64::from(p.y)))
        .collect()
}

impl Detector {
    /// A detector for `marker`; `distortion` are the lens' plumb-bob coefficients, if any, used
    /// to undistort the detected corners.
    pub fn new(
        pinhole: &Pinhole,
        marker: &Marker,
        distortion: Option<[f64; 5]>,
        refinement: CornerRefinement,
    ) -> Result<Self, VisionError> {
        let mut parameters = aruco::DetectorParameters::create()?;
        parameters.set_corner_refinement_method(match refinement {
            CornerRefinement::Subpix => aruco::CORNER_REFINE_SUBPIX,
            CornerRefinement::Contour => aruco::CORNER_REFINE_CONTOUR,
            CornerRefinement::Apriltag => aruco::CORNER_REFINE_APRILTAG,
        });
        // OpenCV stops refining at 0.1 px by default; the features deserve better.
        parameters.set_corner_refinement_min_accuracy(0.001);
        parameters.set_corner_refinement_max_iterations(100);
        one_threshold_scale(&mut parameters);
        let mut coarse_parameters = aruco::DetectorParameters::create()?;
        coarse_parameters.set_corner_refinement_method(aruco::CORNER_REFINE_NONE);
        one_threshold_scale(&mut coarse_parameters);
        coarse_parameters.set_min_distance_to_border(1);
        Ok(Self {
            dictionary: dictionary(&marker.dictionary)?,
            parameters,
            coarse_parameters,
            id: marker.id as i32,
            refinement,
            pinhole: *pinhole,
            camera_matrix: camera_matrix(pinhole)?,
            distortion: distortion
                .map(|d| Mat::from_slice(&d).map(|m| m.clone_pointee()))
                .transpose()?,
        })
    }

    /// The half-size of the `cornerSubPix` window when the detector refines that way, px.
    pub fn subpix_window(&self) -> Option<i32> {
        (self.refinement == CornerRefinement::Subpix)
            .then(|| self.parameters.corner_refinement_win_size())
    }

    /// The dictionary (the renderer draws its marker from it).
    pub fn dictionary(&self) -> &Ptr<aruco::Dictionary> {
        &self.dictionary
    }

    /// Run the detector on the whole frame.
    pub fn detect(&self, frame: &Mat) -> Result<Detection, VisionError> {
        self.detect_in(frame, None, &self.parameters)
    }

    /// Run the detector in the region `track` predicts, then on the whole frame (as
    /// `find` does) when the marker is not found there. A marker followed so close that its
    /// region would cover most of the frame is looked for in the whole frame at full resolution.
    /// Candidates and other markers are those of the area searched last. The track is not
    /// moved: the caller follows the corners it accepts ([`Track::update`]), so that a
    /// detection the trust gates reject does not steer the next search.
    pub fn detect_tracked(&self, frame: &Mat, track: &Track) -> Result<Detection, VisionError> {
        let size = frame.size()?;
        let region = track.region(size.width.unsigned_abs(), size.height.unsigned_abs());
        if let Some(region) = region
            && let Some(found) = self.detect_region(frame, region)?
        {
            return Ok(found);
        }
        self.detect_lost(frame, track, region.is_some())
    }

    /// The first half of [`Detector::detect_tracked`]: the detector in `region` alone, the
    /// detection when it found the marker there.
    pub fn detect_region(
        &self,
        frame: &Mat,
        region: Rect,
    ) -> Result<Option<Detection>, VisionError> {
        let found = self.detect_in(frame, Some(region), &self.parameters)?;
        Ok(found.corners.is_some().then_some(found))
    }

    /// The second half of [`Detector::detect_tracked`], when the region (`searched`: there was
    /// one) did not hold the marker: the whole frame at full resolution for a marker followed
    /// too close for a region, a search of the whole frame otherwise.
    pub fn detect_lost(
        &self,
        frame: &Mat,
        track: &Track,
        searched: bool,
    ) -> Result<Detection, VisionError> {
        if !searched && track.is_following() {
            self.detect_in(frame, None, &self.parameters)
        } else {
            self.find(frame, track.find_scale())
        }
    }

    /// Search the whole frame for the marker: on the frame scaled down by `scale` (area
    /// averaging), then, where it was found, at full resolution in a region around it, so
    /// the corners are measured as a tracked detection measures them; candidates and other
    /// markers are then those of that region. Those of a search that finds nothing come from
    /// the scaled frame, in full-frame pixels. At `scale` 1, when the region would cover most
    /// of the frame, or when the full-resolution look misses: the whole frame at full
    /// resolution.
    fn find(&self, frame: &Mat, scale: f64) -> Result<Detection, VisionError> {
        if scale >= 1.0 {
            return self.detect_in(frame, None, &self.parameters);
        }
        let mut scaled = Mat::default();
        imgproc::resize(
            frame,
            &mut scaled,
            core::Size::default(),
            scale,
            scale,
            imgproc::INTER_AREA,
        )?;
        // Pixel centres: scaled pixel i covers full pixels [i, i + 1) / scale.
        let full =
            |p: &Point2<f64>| Point2::new((p.x + 0.5) / scale - 0.5, (p.y + 0.5) / scale - 0.5);
        let coarse = self.detect_in(&scaled, None, &self.coarse_parameters)?;
        let Some(corners) = coarse.corners else {
            return Ok(Detection {
                corners: None,
                other_markers: coarse
                    .other_markers
                    .iter()
                    .map(|(id, c)| (*id, c.map(|p| full(&p))))
                    .collect(),
                rejected: coarse
                    .rejected
                    .iter()
                    .map(|r| r.iter().map(full).collect())
                    .collect(),
            });
        };
        let size = frame.size()?;
        let corners = corners.map(|p| full(&p));
        if let Some(region) = region_around(
            corners.iter(),
            size.width.unsigned_abs(),
            size.height.unsigned_abs(),
        ) {
            let measured = self.detect_in(frame, Some(region), &self.parameters)?;
            if measured.corners.is_some() {
                return Ok(measured);
            }
        }
        self.detect_in(frame, None, &self.parameters)
    }

    /// Run the detector with `parameters` on `region` of the frame (the whole frame for
    /// `None`); pixels are those of the whole frame either way.
    fn detect_in(
        &self,
        frame: &Mat,
        region: Option<Rect>,
        parameters: &Ptr<aruco::DetectorParameters>,
    ) -> Result<Detection, VisionError> {
        let (view, offset) = match region {
            Some(r) => (Mat::roi(frame, r)?, (f64::from(r.x), f64::from(r.y))),
            None => (
                Mat::roi(frame, Rect::new(0, 0, frame.cols(), frame.rows()))?,
                (0.0, 0.0),
            ),
        };
        let shift = |points: &Vector<Point2f>| {
            corners_of(points)
                .into_iter()
                .map(|p| Point2::new(p.x + offset.0, p.y + offset.1))
                .collect::<Vec<_>>()
        };
        let mut corners: Vector<Vector<Point2f>> = Vector::new();
        let mut ids: Vector<i32> = Vector::new();
        let mut rejected: Vector<Vector<Point2f>> = Vector::new();
        aruco::detect_markers(
            &view,
            &self.dictionary,
            &mut corners,
            &mut ids,
            parameters,
            &mut rejected,
        )?;
        let mut detection = Detection {
            rejected: rejected.iter().map(|r| shift(&r)).collect(),
            ..Detection::default()
        };
        for (id, points) in ids.iter().zip(corners.iter()) {
            let points = shift(&points);
            let Ok(four) = <[Point2<f64>; POINTS]>::try_from(points) else {
                continue;
            };
            if id == self.id && detection.corners.is_none() {
                detection.corners = Some(four);
            } else {
                detection.other_markers.push((id, four));
            }
        }
        Ok(detection)
    }

    /// Normalised coordinates of recorded pixels: undistorted when the lens distorts.
    pub fn normalized(
        &self,
        pixels: &[Point2<f64>; POINTS],
    ) -> Result<[Point2<f64>; POINTS], VisionError> {
        match &self.distortion {
            None => Ok(pixels.map(|p| self.pinhole.normalized_from_pixel(&p))),
            Some(coefficients) => {
                let recorded: Vector<Point2f> = pixels
                    .iter()
                    .map(|p| Point2f::new(p.x as f32, p.y as f32))
                    .collect();
                let mut ideal: Vector<Point2f> = Vector::new();
                calib3d::undistort_points(
                    &recorded,
                    &mut ideal,
                    &self.camera_matrix,
                    coefficients,
                    &core::no_array(),
                    &core::no_array(),
                )?;
                let mut out = [Point2::origin(); POINTS];
                for (o, p) in out.iter_mut().zip(ideal.iter()) {
                    *o = Point2::new(f64::from(p.x), f64::from(p.y));
                }
                Ok(out)
            }
        }
    }

    /// Ideal (undistorted) pixels of recorded pixels.
    pub fn ideal_pixels(
        &self,
        pixels: &[Point2<f64>; POINTS],
    ) -> Result<[Point2<f64>; POINTS], VisionError> {
        Ok(self
            .normalized(pixels)?
            .map(|n| self.pinhole.pixel_from_normalized(&n)))
    }

    /// The [`Measurement`] of the scene's marker corners (recorded pixels) when they were found
    /// and trusted; otherwise the corners the projection has in view get `absent`.
    /// `reference` is the analytic projection, kept for the depths.
    pub fn measurement(
        &self,
        corners: Option<&[Point2<f64>; POINTS]>,
        reference: &Measurement,
        absent: CornerStatus,
    ) -> Result<Measurement, VisionError> {
        let Some(pixels) = corners else {
            return Ok(reference.with_visible_marked(absent));
        };
        let normalized = self.normalized(pixels)?;
        Ok(Measurement::found(
            &self.pinhole,
            &normalized,
            reference.depths,
        ))
    }
}
