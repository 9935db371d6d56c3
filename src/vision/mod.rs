//! Real vision in the loop: the simulated camera renders a grayscale frame of what it sees and
//! OpenCV's ArUco detector finds the marker in it. This plugs into the feature seam of
//! [`crate::features`] and returns the same [`crate::features::Measurement`].

pub mod detect;
pub mod render;
pub mod square_pose;
pub mod track;
pub mod trust;

pub use detect::{Detection, Detector};
pub use render::{REGION_GUARD_PX, Renderer};
pub use square_pose::SquarePose;
pub use track::Track;

/// OpenCV failed (a bug or a broken installation, never bad user data).
#[derive(Debug, thiserror::Error)]
#[error("OpenCV failed")]
pub struct VisionError(#[from] pub opencv::Error);
