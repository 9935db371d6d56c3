//! The camera's path in the 3D view, one line per future (the original, each branch), so two
//! futures' paths overlay. It goes out in pieces of [`PIECE`] camera frames, each its own
//! entity joined to the last: a piece costs its own points once, and at any time cursor the
//! view shows the path up to there.

use super::TelemetryError;
use rerun::RecordingStream;

/// Camera frames per piece of the path (1 s at Experiment 1's 30 Hz).
const PIECE: usize = 30;

/// One future's path so far.
#[derive(Default)]
pub struct CameraPath {
    /// `world/paths/<future>`.
    entity: String,
    colour: [u8; 3],
    /// The piece not yet sent; its first point is the last of the piece before.
    points: Vec<[f32; 3]>,
    pieces: usize,
}

impl CameraPath {
    /// The path of the future named `future` (`original`, `branch_1`), drawn in `colour`.
    pub fn new(future: &str, colour: [u8; 3]) -> Self {
        Self {
            entity: format!("world/paths/{future}"),
            colour,
            ..Self::default()
        }
    }

    /// The camera at a frame; a full piece is sent.
    pub fn push(&mut self, rec: &RecordingStream, point: [f32; 3]) -> Result<(), TelemetryError> {
        self.points.push(point);
        if self.points.len() > PIECE {
            self.send(rec)?;
        }
        Ok(())
    }

    /// Send the piece so far (at the end, or when another future begins).
    pub fn send(&mut self, rec: &RecordingStream) -> Result<(), TelemetryError> {
        if self.points.len() < 2 {
            return Ok(());
        }
        let piece = std::mem::take(&mut self.points);
        let last = piece[piece.len() - 1];
        rec.log(
            format!("{}/{}", self.entity, self.pieces),
            &rerun::LineStrips3D::new([piece])
                .with_colors([self.colour])
                .with_radii([rerun::Radius::new_ui_points(1.5)]),
        )?;
        self.pieces += 1;
        self.points.push(last);
        Ok(())
    }
}
