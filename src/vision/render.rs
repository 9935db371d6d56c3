//! A grayscale frame of what the hand camera sees, rendered with OpenCV: the table top, the
//! marker with its true ArUco bit pattern and white quiet zone (a perspective warp of the
//! dictionary's own image), then every box and arm link face above the table, back to front.
//!
//! Visibility: every object stands above the table plane, so along any ray that reaches the
//! marker or the table, an object point on the ray lies nearer; objects are painted after the
//! table and marker, and among themselves by decreasing depth of their face centres.

use super::VisionError;
use crate::camera::{Marker, Pinhole};
use crate::world::Surface;
use dmp_ibvs_control::rng::Rng;
use nalgebra::{Isometry3, Point2, Point3};
use opencv::core::{self, Mat, Point, Point2f, Rect, Scalar, Size, Vector};
use opencv::prelude::*;
use opencv::{aruco, calib3d, imgproc};

/// Image degradations, from the scene's `[vision]` table.
#[derive(Debug, Clone, Default)]
pub struct Degradation {
    /// σ of additive Gaussian pixel noise, gray levels.
    pub noise_sigma: f64,
    /// σ of a Gaussian blur, pixels (0: none).
    pub blur_sigma: f64,
    /// Brightness gain (1: unchanged).
    pub brightness: f64,
    /// Plumb-bob distortion [k1, k2, p1, p2, k3] applied to the rendered frame.
    pub distortion: Option<[f64; 5]>,
    /// Seed of the noise.
    pub seed: u64,
}

/// Cells of the quiet zone around the marker's black border.
const QUIET_CELLS: i32 = 1;
/// Texture pixels per marker cell at the finest level; each coarser level halves it (a mipmap,
/// so the warp never minifies by more than 2× and edges stay where they belong).
const CELL_PX: i32 = 64;
/// Number of texture levels.
const LEVELS: u32 = 5;
/// Gray of the floor seen beside the table.
const FLOOR: u8 = 40;
/// Polygon vertices are passed to OpenCV with this many fractional bits.
const SHIFT: i32 = 4;
/// A region is drawn with this many pixels more on each side: OpenCV's anti-aliased edges
/// differ from the whole frame's where they are clipped, in the outermost pixel.
pub const REGION_GUARD_PX: i32 = 4;

/// Renders frames for one marker and camera.
pub struct Renderer {
    pinhole: Pinhole,
    /// The marker and its quiet zone, finest level first.
    textures: Vec<Mat>,
    quiet_corners_in_marker: [Point3<f64>; 4],
    degradation: Degradation,
    distort_maps: Option<(Mat, Mat)>,
    rng: Rng,
}

/// The camera matrix K.
pub fn camera_matrix(p: &Pinhole) -> Result<Mat, VisionError> {
    Ok(Mat::from_slice_2d(&[
        [p.fx, 0.0, p.cx],
        [0.0, p.fy, p.cy],
        [0.0, 0.0, 1.0],
    ])?)
}

impl Renderer {
    /// A renderer for `marker` seen through `pinhole`.
    pub fn new(
        pinhole: &Pinhole,
        marker: &Marker,
        dictionary: &core::Ptr<aruco::Dictionary>,
        degradation: Degradation,
    ) -> Result<Self, VisionError> {
        let cells = marker.cells();
        let mut textures = Vec::new();
        for level in 0..LEVELS {
            let cell = CELL_PX >> level;
            let mut bits = Mat::default();
            aruco::draw_marker(dictionary, marker.id as i32, cells * cell, &mut bits, 1)?;
            let mut texture = Mat::default();
            let pad = QUIET_CELLS * cell;
            core::copy_make_border(
                &bits,
                &mut texture,
                pad,
                pad,
                pad,
                pad,
                core::BORDER_CONSTANT,
                Scalar::all(255.0),
            )?;
            textures.push(texture);
        }
        let half = marker.side / 2.0 * f64::from(cells + 2 * QUIET_CELLS) / f64::from(cells);
        let quiet_corners_in_marker = [
            Point3::new(-half, half, 0.0),
            Point3::new(half, half, 0.0),
            Point3::new(half, -half, 0.0),
            Point3::new(-half, -half, 0.0),
        ];
        let distort_maps = match degradation.distortion {
            Some(d) => Some(distortion_maps(pinhole, &d)?),
            None => None,
        };
        Ok(Self {
            pinhole: *pinhole,
            textures,
            quiet_corners_in_marker,
            rng: Rng::new(degradation.seed),
            degradation,
            distort_maps,
        })
    }

    fn project(&self, point_in_camera: &Point3<f64>) -> Point2<f64> {
        self.pinhole
            .pixel_from_normalized(&Pinhole::normalized(point_in_camera))
    }

    /// The noise's random stream as it stands: all the renderer carries from frame to frame
    /// (a snapshot's share of it).
    pub fn noise_stream(&self) -> &Rng {
        &self.rng
    }

    /// Put the noise's random stream back where a snapshot took it.
    pub fn restore_noise_stream(&mut self, rng: Rng) {
        self.rng = rng;
    }

    /// Whether [`Renderer::render_into`] renders a region as the whole frame has it there:
    /// only without degradations (noise is drawn pixel by pixel over the whole frame, blur and
    /// distortion move pixels across the region's edge).
    pub fn renders_regions(&self) -> bool {
        let d = &self.degradation;
        let gain = d.brightness;
        d.noise_sigma <= 0.0
            && d.blur_sigma <= 0.0
            && d.distortion.is_none()
            && (gain <= 0.0 || (gain - 1.0).abs() <= f64::EPSILON)
    }

    /// Fill a polygon into `view`, the part of the frame from `origin` on.
    fn fill(
        &self,
        view: &mut impl core::ToInputOutputArray,
        origin: Point,
        polygon_in_camera: &[Point3<f64>],
        shade: u8,
    ) -> Result<(), VisionError> {
        let clipped = clip_near(polygon_in_camera, 0.01);
        if clipped.len() < 3 {
            return Ok(());
        }
        let scale = f64::from(1 << SHIFT);
        let points: Vector<Point> = clipped
            .iter()
            .map(|p| {
                let px = self.project(p);
                let (x, y) = ((px.x * scale).round(), (px.y * scale).round());
                // Far outside the image only costs precision: clamp to OpenCV's coordinate range.
                let limit = f64::from(1 << 28);
                // Whole pixels in fixed point: the same sub-pixel position in the view.
                Point::new(
                    x.clamp(-limit, limit) as i32 - (origin.x << SHIFT),
                    y.clamp(-limit, limit) as i32 - (origin.y << SHIFT),
                )
            })
            .collect();
        imgproc::fill_convex_poly(
            view,
            &points,
            Scalar::all(f64::from(shade)),
            imgproc::LINE_AA,
            SHIFT,
        )?;
        Ok(())
    }

    /// A frame of the camera's size for [`Renderer::render_into`], all floor.
    pub fn blank_frame(&self) -> Result<Mat, VisionError> {
        let p = &self.pinhole;
        let size = Size::new(p.width as i32, p.height as i32);
        Ok(Mat::new_size_with_default(
            size,
            core::CV_8UC1,
            Scalar::all(f64::from(FLOOR)),
        )?)
    }

    /// Render the frame seen from `world_from_camera`: `table` first, the marker (at
    /// `world_from_marker`) on it, then `objects` back to front.
    pub fn render(
        &mut self,
        world_from_camera: &Isometry3<f64>,
        world_from_marker: &Isometry3<f64>,
        table: &Surface,
        objects: &[Surface],
    ) -> Result<Mat, VisionError> {
        let mut frame = self.blank_frame()?;
        self.render_into(
            &mut frame,
            None,
            world_from_camera,
            world_from_marker,
            table,
            objects,
        )?;
        Ok(frame)
    }

    /// Render into `frame` (from [`Renderer::blank_frame`], reused) only `region` of the frame
    /// seen from `world_from_camera`, or all of it for `None`: the pixels there are those
    /// [`Renderer::render`] gives when [`Renderer::renders_regions`]. `frame` keeps what it
    /// had beyond [`REGION_GUARD_PX`] around the region. A region when the renderer does not
    /// render regions renders all.
    pub fn render_into(
        &mut self,
        frame: &mut Mat,
        region: Option<Rect>,
        world_from_camera: &Isometry3<f64>,
        world_from_marker: &Isometry3<f64>,
        table: &Surface,
        objects: &[Surface],
    ) -> Result<(), VisionError> {
        let p = &self.pinhole;
        let size = Size::new(p.width as i32, p.height as i32);
        let whole = Rect::new(0, 0, size.width, size.height);
        let guard = REGION_GUARD_PX;
        let region = region
            .filter(|_| self.renders_regions())
            .map_or(whole, |r| {
                Rect::new(
                    r.x - guard,
                    r.y - guard,
                    r.width + 2 * guard,
                    r.height + 2 * guard,
                ) & whole
            });
        let origin = region.tl();
        let camera_from_world = world_from_camera.inverse();
        let to_camera = |s: &Surface| {
            s.corners
                .iter()
                .map(|c| camera_from_world * c)
                .collect::<Vec<_>>()
        };
        {
            let mut view = Mat::roi_mut(frame, region)?;
            view.set_to_def(&Scalar::all(f64::from(FLOOR)))?;
            self.fill(&mut view, origin, &to_camera(table), table.shade)?;
        }
        let camera_from_marker = camera_from_world * world_from_marker;
        let quiet_in_camera = self.quiet_corners_in_marker.map(|c| camera_from_marker * c);
        if quiet_in_camera.iter().all(|c| c.z > 0.01) {
            let image_corners: Vector<Point2f> = quiet_in_camera
                .iter()
                .map(|c| {
                    let px = self.project(c);
                    Point2f::new(px.x as f32, px.y as f32)
                })
                .collect();
            let longest_edge = (0..4)
                .map(|i| {
                    let (a, b) = (image_corners.get(i), image_corners.get((i + 1) % 4));
                    match (a, b) {
                        (Ok(a), Ok(b)) => (a - b).norm(),
                        _ => 0.0,
                    }
                })
                .fold(0.0, f64::max);
            // The coarsest level still at least as wide as the marker appears.
            let texture = self
                .textures
                .iter()
                .rev()
                .find(|t| f64::from(t.cols()) >= longest_edge)
                .unwrap_or(&self.textures[0]);
            let w = texture.cols() as f32;
            // Pixel centres are at integer coordinates: the texture's outer edge is at −0.5, w − 0.5.
            let texture_corners: Vector<Point2f> = [
                Point2f::new(-0.5, -0.5),
                Point2f::new(w - 0.5, -0.5),
                Point2f::new(w - 0.5, w - 0.5),
                Point2f::new(-0.5, w - 0.5),
            ]
            .into_iter()
            .collect();
            // Warp only into the marker's bounding box (clipped to the frame): the homography is
            // shifted so the sub-image's origin is the box corner.
            let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
            for c in image_corners.iter() {
                x0 = x0.min(c.x);
                y0 = y0.min(c.y);
                x1 = x1.max(c.x);
                y1 = y1.max(c.y);
            }
            let left = (x0.floor() as i32 - 1).clamp(region.x, region.x + region.width);
            let top = (y0.floor() as i32 - 1).clamp(region.y, region.y + region.height);
            let right = (x1.ceil() as i32 + 2).clamp(region.x, region.x + region.width);
            let bottom = (y1.ceil() as i32 + 2).clamp(region.y, region.y + region.height);
            if right > left && bottom > top {
                let shifted: Vector<Point2f> = image_corners
                    .iter()
                    .map(|c| Point2f::new(c.x - left as f32, c.y - top as f32))
                    .collect();
                let homography = imgproc::get_perspective_transform(
                    &texture_corners,
                    &shifted,
                    core::DECOMP_LU,
                )?;
                let roi = Rect::new(left, top, right - left, bottom - top);
                let mut target = Mat::roi_mut(frame, roi)?;
                let mut warped = target.try_clone()?;
                imgproc::warp_perspective(
                    texture,
                    &mut warped,
                    &homography,
                    roi.size(),
                    imgproc::INTER_LINEAR,
                    core::BORDER_TRANSPARENT,
                    Scalar::default(),
                )?;
                warped.copy_to(&mut target)?;
            }
        }
        let mut faces: Vec<(f64, Vec<Point3<f64>>, u8)> = objects
            .iter()
            .map(|s| {
                let polygon = to_camera(s);
                let depth =
                    polygon.iter().map(|c| c.coords.norm()).sum::<f64>() / polygon.len() as f64;
                (depth, polygon, s.shade)
            })
            .collect();
        faces.sort_by(|a, b| b.0.total_cmp(&a.0));
        {
            let mut view = Mat::roi_mut(frame, region)?;
            for (_, polygon, shade) in &faces {
                self.fill(&mut view, origin, polygon, *shade)?;
            }
        }
        if !self.renders_regions() {
            self.degrade(frame)?;
        }
        Ok(())
    }

    /// The degradations, on the whole `frame` (distortion and blur replace its buffer).
    fn degrade(&mut self, frame: &mut Mat) -> Result<(), VisionError> {
        let d = self.degradation.clone();
        if let Some((map_x, map_y)) = &self.distort_maps {
            let mut distorted = Mat::default();
            imgproc::remap(
                &*frame,
                &mut distorted,
                map_x,
                map_y,
                imgproc::INTER_LINEAR,
                core::BORDER_CONSTANT,
                Scalar::all(f64::from(FLOOR)),
            )?;
            *frame = distorted;
        }
        if d.blur_sigma > 0.0 {
            let mut blurred = Mat::default();
            imgproc::gaussian_blur(
                &*frame,
                &mut blurred,
                Size::new(0, 0),
                d.blur_sigma,
                d.blur_sigma,
                core::BORDER_REPLICATE,
            )?;
            *frame = blurred;
        }
        let gain = if d.brightness > 0.0 {
            d.brightness
        } else {
            1.0
        };
        if d.noise_sigma > 0.0 || (gain - 1.0).abs() > f64::EPSILON {
            let bytes = frame.data_bytes_mut()?;
            for byte in bytes.iter_mut() {
                let noise = if d.noise_sigma > 0.0 {
                    d.noise_sigma * self.rng.normal()
                } else {
                    0.0
                };
                *byte = (f64::from(*byte) * gain + noise).round().clamp(0.0, 255.0) as u8;
            }
        }
        Ok(())
    }
}

/// Maps for `remap` that take an ideal (undistorted) frame to what a lens with plumb-bob
/// coefficients `d` records: for each distorted pixel, where it comes from in the ideal frame.
fn distortion_maps(p: &Pinhole, d: &[f64; 5]) -> Result<(Mat, Mat), VisionError> {
    let (w, h) = (p.width as i32, p.height as i32);
    let pixels: Vector<Point2f> = (0..h)
        .flat_map(|y| (0..w).map(move |x| Point2f::new(x as f32, y as f32)))
        .collect();
    let k = camera_matrix(p)?;
    let coefficients = Mat::from_slice(d)?;
    let mut ideal: Vector<Point2f> = Vector::new();
    // undistortPoints with P = K returns, for each recorded pixel, its ideal pixel.
    calib3d::undistort_points(
        &pixels,
        &mut ideal,
        &k,
        &coefficients,
        &core::no_array(),
        &k,
    )?;
    let mut map_x = Mat::new_rows_cols_with_default(h, w, core::CV_32FC1, Scalar::default())?;
    let mut map_y = Mat::new_rows_cols_with_default(h, w, core::CV_32FC1, Scalar::default())?;
    for (i, point) in ideal.iter().enumerate() {
        let (y, x) = ((i as i32) / w, (i as i32) % w);
        *map_x.at_2d_mut::<f32>(y, x)? = point.x;
        *map_y.at_2d_mut::<f32>(y, x)? = point.y;
    }
    Ok((map_x, map_y))
}

/// Clip a polygon (camera frame) to `z ≥ near` (Sutherland–Hodgman against one plane).
fn clip_near(polygon: &[Point3<f64>], near: f64) -> Vec<Point3<f64>> {
    let mut out = Vec::with_capacity(polygon.len() + 2);
    for (i, a) in polygon.iter().enumerate() {
        let b = &polygon[(i + 1) % polygon.len()];
        let (a_in, b_in) = (a.z >= near, b.z >= near);
        if a_in {
            out.push(*a);
        }
        if a_in != b_in {
            let s = (near - a.z) / (b.z - a.z);
            out.push(a + (b - a) * s);
        }
    }
    out
}
