//! Where the detector looks in the next frame (`vision.search = "track"`): a region around the
//! corners it found in the last frame, moved on by their last frame-to-frame motion; the whole
//! frame, scaled by `vision.find_scale`, when there is no track or the marker is not in its
//! region. Only the detector's own output feeds the track, never the scene's marker pose, and
//! only what the trust gates accepted of it.

use dmp_ibvs_control::features::POINTS;
use nalgebra::{Point2, Vector2};
use opencv::core::Rect;

/// The margin around the predicted corners, as a fraction of the marker's size in the image.
const MARGIN_FRACTION: f64 = 0.25;
/// The smallest margin, px: room for the adaptive threshold's 13 px window and the sub-pixel
/// refinement's window beyond the marker's outline.
const MARGIN_MIN_PX: f64 = 24.0;
/// A region larger than this fraction of the frame is searched as the whole frame.
const FULL_FRAME_FRACTION: f64 = 0.6;

/// The marker's corners in the last frame and their motion since the frame before.
#[derive(Debug, Clone)]
pub struct Track {
    last: Option<[Point2<f64>; POINTS]>,
    motion: Vector2<f64>,
    find_scale: f64,
}

impl Track {
    /// A track with nothing found yet, whose whole-frame searches run on the frame scaled by
    /// `find_scale` (`vision.find_scale`, in [0.1, 1], where a value outside is clamped; NaN:
    /// 1, full resolution).
    pub fn new(find_scale: f64) -> Self {
        Self {
            last: None,
            motion: Vector2::zeros(),
            find_scale: if find_scale.is_nan() {
                1.0
            } else {
                find_scale.clamp(0.1, 1.0)
            },
        }
    }

    /// Whether the last frame found the marker.
    pub fn is_following(&self) -> bool {
        self.last.is_some()
    }

    /// The scale of the frame a whole-frame search runs on.
    pub fn find_scale(&self) -> f64 {
        self.find_scale
    }

    /// The region of a `width`×`height` frame to search first, or `None` for the whole frame
    /// (no track, or a region that would cover most of the frame anyway).
    pub fn region(&self, width: u32, height: u32) -> Option<Rect> {
        let last = self.last.as_ref()?;
        let predicted = last.map(|p| p + self.motion);
        region_around(last.iter().chain(&predicted), width, height)
    }

    /// Follow the corners found in this frame (`None`: the track is lost).
    pub fn update(&mut self, found: Option<&[Point2<f64>; POINTS]>) {
        self.motion = match (&self.last, found) {
            (Some(last), Some(now)) => centroid(now) - centroid(last),
            _ => Vector2::zeros(),
        };
        self.last = found.copied();
    }
}

/// The bounding box of `points` with the track's margin, clipped to a `width`×`height` frame;
/// `None` when it is empty or covers most of the frame.
pub(crate) fn region_around<'a>(
    points: impl Iterator<Item = &'a Point2<f64>>,
    width: u32,
    height: u32,
) -> Option<Rect> {
    let (mut low, mut high) = (
        Point2::new(f64::MAX, f64::MAX),
        Point2::new(f64::MIN, f64::MIN),
    );
    for p in points {
        low = low.inf(p);
        high = high.sup(p);
    }
    let size = high - low;
    let margin = (MARGIN_FRACTION * size.max()).max(MARGIN_MIN_PX);
    let (w, h) = (f64::from(width), f64::from(height));
    let x0 = (low.x - margin).floor().clamp(0.0, w);
    let y0 = (low.y - margin).floor().clamp(0.0, h);
    let x1 = (high.x + margin).ceil().clamp(0.0, w);
    let y1 = (high.y + margin).ceil().clamp(0.0, h);
    // Also `None` for no points, whose box is inside out.
    if x1 <= x0 || y1 <= y0 || (x1 - x0) * (y1 - y0) > FULL_FRAME_FRACTION * w * h {
        return None;
    }
    Some(Rect::new(
        x0 as i32,
        y0 as i32,
        (x1 - x0) as i32,
        (y1 - y0) as i32,
    ))
}

fn centroid(points: &[Point2<f64>; POINTS]) -> Vector2<f64> {
    points.iter().map(|p| p.coords).sum::<Vector2<f64>>() / POINTS as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, side: f64) -> [Point2<f64>; POINTS] {
        [
            Point2::new(x, y),
            Point2::new(x + side, y),
            Point2::new(x + side, y + side),
            Point2::new(x, y + side),
        ]
    }

    #[test]
    fn without_a_track_the_whole_frame_is_searched() {
        assert_eq!(Track::new(1.0).region(640, 480), None);
        let mut track = Track::new(1.0);
        track.update(Some(&square(100.0, 100.0, 60.0)));
        track.update(None);
        assert_eq!(track.region(640, 480), None);
    }

    #[test]
    fn the_region_holds_the_corners_moved_on_with_a_margin() {
        let mut track = Track::new(1.0);
        track.update(Some(&square(100.0, 100.0, 120.0)));
        track.update(Some(&square(110.0, 95.0, 120.0)));
        let region = track.region(640, 480).expect("a region");
        // Last corners span 110..230 × 95..215; predicted 120..240 × 90..210; margin ¼ of 130.
        assert_eq!(region, Rect::new(77, 57, 196, 191));
        // A small marker gets the smallest margin.
        track.update(Some(&square(300.0, 200.0, 20.0)));
        track.update(Some(&square(300.0, 200.0, 20.0)));
        assert_eq!(track.region(640, 480), Some(Rect::new(276, 176, 68, 68)));
    }

    #[test]
    fn the_region_is_clipped_to_the_frame_and_a_huge_one_is_the_whole_frame() {
        let mut track = Track::new(1.0);
        track.update(Some(&square(2.0, 3.0, 40.0)));
        let region = track.region(640, 480).expect("a region");
        assert_eq!((region.x, region.y), (0, 0));
        track.update(Some(&square(50.0, 40.0, 380.0)));
        assert_eq!(track.region(640, 480), None);
    }
}
