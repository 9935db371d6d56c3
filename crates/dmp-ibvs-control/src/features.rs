//! The image features `s_i` of (eq:Feature-Dyn): the normalised coordinates of m = 4 points
//! (the paper's ArUco marker corners).

use nalgebra::SVector;

/// Number of feature points m (the marker's corners).
pub const POINTS: usize = 4;

/// A feature vector `s_i = [y_1 … y_2m]`: each point's normalised image coordinates
/// `(x, y) = (X/Z, Y/Z)` in the camera frame (+z along the optical axis, +x right, +y down),
/// dimensionless, point after point.
pub type FeatureVector = SVector<f64, { 2 * POINTS }>;
