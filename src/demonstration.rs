//! Demonstrations for the DMP fit: samples `{e_p(t_k), ξ_{c*}(t_k), ξ̇_{c*}(t_k)}` as the paper's
//! (eq:Optimization) takes them, their CSV form, and the generator of the shipped demonstration
//! (the paper's recipe: minimum-jerk position through a via point, minimum-jerk quaternion).
//!
//! CSV columns (header required, in this order; SI units, everything in the goal frame c*):
//! `t, tx, ty, tz, rx, ry, rz, vx, vy, vz, wx, wy, wz, ax, ay, az, alx, aly, alz`
//! — time; `e_p = [t_c^{c*}; r]` with `r = 2 log q_c^{c*}`; `ξ_{c*} = [v; ω]`; `ξ̇_{c*}`.

use crate::pose::{quaternion_exp2, quaternion_log2};
use nalgebra::{Isometry3, Vector3, Vector6};
use std::path::{Path, PathBuf};

/// The CSV header.
pub const HEADER: [&str; 19] = [
    "t", "tx", "ty", "tz", "rx", "ry", "rz", "vx", "vy", "vz", "wx", "wy", "wz", "ax", "ay", "az",
    "alx", "aly", "alz",
];

/// One demonstration sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time, seconds.
    pub t: f64,
    /// Pose error `e_p`.
    pub e_p: Vector6<f64>,
    /// Twist `ξ_{c*}`.
    pub xi: Vector6<f64>,
    /// Its derivative `ξ̇_{c*}`.
    pub xi_dot: Vector6<f64>,
}

/// A demonstration: samples in increasing time.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// The samples.
    pub samples: Vec<Sample>,
}

/// A demonstration file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum DemonstrationError {
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A line is malformed.
    #[error("{file}:{line}: {message}")]
    Format {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong, naming the column.
        message: String,
    },
}

/// At most this many samples in a generated demonstration: 1 kHz over 100 s, 15 MB of samples
/// (the shipped ones are 50 Hz over 10 s, 501 samples). A cap so that a typo in a rate cannot
/// allocate without bound.
pub const MAX_SAMPLES: usize = 100_000;

/// The largest magnitude a demonstration value may have (SI units: metres, radians, per
/// second, per second squared): a value like 1e308 is finite but made the fit's weights NaN
/// (found by the parsers' fuzz, `tests/integration/fuzz.rs`).
pub const MAX_MAGNITUDE: f64 = 1e6;

/// Sampling parameters from which no usable demonstration can be generated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SamplingError {
    /// The rate is not a positive finite number.
    #[error("the sampling rate must be a positive number of Hz, got {0}")]
    Rate(f64),
    /// The duration is not a positive finite number.
    #[error("the duration must be a positive number of seconds, got {0}")]
    Duration(f64),
    /// `duration · rate` gives fewer than 2 or more than [`MAX_SAMPLES`] samples.
    #[error(
        "{duration} s at {rate} Hz gives {samples} samples; a demonstration needs at least 2 and \
         at most {MAX_SAMPLES}"
    )]
    Count {
        /// The duration, s.
        duration: f64,
        /// The rate, Hz.
        rate: f64,
        /// `round(duration · rate) + 1`.
        samples: f64,
    },
}

/// The number of sampling intervals `round(duration · rate)` of a generated demonstration, or
/// why the pair cannot give one (non-finite, non-positive, fewer than 2 or more than
/// [`MAX_SAMPLES`] samples).
pub fn sample_intervals(duration: f64, rate_hz: f64) -> Result<usize, SamplingError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(SamplingError::Rate(rate_hz));
    }
    if !(duration.is_finite() && duration > 0.0) {
        return Err(SamplingError::Duration(duration));
    }
    let intervals = (duration * rate_hz).round();
    if !(1.0..MAX_SAMPLES as f64).contains(&intervals) {
        return Err(SamplingError::Count {
            duration,
            rate: rate_hz,
            samples: intervals + 1.0,
        });
    }
    Ok(intervals as usize)
}

impl Demonstration {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Read a demonstration CSV.
    pub fn read(path: &Path) -> Result<Self, DemonstrationError> {
        let text = std::fs::read_to_string(path).map_err(|source| DemonstrationError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parse demonstration CSV text; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, DemonstrationError> {
        let error = |line: usize, message: String| DemonstrationError::Format {
            file: path.to_path_buf(),
            line,
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(error(1, "the file is empty; expected a header line".into()));
        };
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        if names != HEADER {
            return Err(error(
                1,
                format!("the header must be `{}`", HEADER.join(",")),
            ));
        }
        let mut samples: Vec<Sample> = Vec::new();
        for (index, line) in lines {
            let number = index + 1;
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != HEADER.len() {
                return Err(error(
                    number,
                    format!("expected {} columns, found {}", HEADER.len(), fields.len()),
                ));
            }
            let mut values = [0.0; 19];
            // A value beyond ±MAX_MAGNITUDE is finite but squares past f64 in the fit.
            for (column, (field, value)) in fields.iter().zip(values.iter_mut()).enumerate() {
                *value = field
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && v.abs() <= MAX_MAGNITUDE)
                    .ok_or_else(|| {
                        error(
                            number,
                            format!(
                                "column `{}`: `{field}` is not a number within ±{MAX_MAGNITUDE:e}",
                                HEADER[column]
                            ),
                        )
                    })?;
            }
            let sample = Sample {
                t: values[0],
                e_p: Vector6::from_column_slice(&values[1..7]),
                xi: Vector6::from_column_slice(&values[7..13]),
                xi_dot: Vector6::from_column_slice(&values[13..19]),
            };
            if let Some(previous) = samples.last()
                && sample.t <= previous.t
            {
                return Err(error(number, "column `t`: times must increase".into()));
            }
            samples.push(sample);
        }
        if samples.len() < 2 {
            return Err(error(
                1,
                "a demonstration needs at least two samples".into(),
            ));
        }
        Ok(Self { samples })
    }

    /// The CSV text of this demonstration.
    pub fn to_csv(&self) -> String {
        let mut out = HEADER.join(",");
        out.push('\n');
        for s in &self.samples {
            out.push_str(&format!("{:.6}", s.t));
            for v in s.e_p.iter().chain(s.xi.iter()).chain(s.xi_dot.iter()) {
                out.push_str(&format!(",{v:.9e}"));
            }
            out.push('\n');
        }
        out
    }

    /// Write the CSV.
    pub fn write(&self, path: &Path) -> Result<(), DemonstrationError> {
        std::fs::write(path, self.to_csv()).map_err(|source| DemonstrationError::Io {
            file: path.to_path_buf(),
            source,
        })
    }

    /// The paper's recipe for a demonstration from `goal_from_start` (T_c^{c*} at the start) to
    /// the goal, over `duration` seconds sampled at `rate_hz`:
    /// - position: the minimum-jerk time law `s(u) = 10u³ − 15u⁴ + 6u⁵` along the quadratic path
    ///   through the start, `via_in_goal` (reached at `s = ½`) and the goal origin;
    /// - orientation: the minimum-jerk time law along the geodesic from the start orientation to
    ///   the goal (`q(s) = q₀ exp(s log(q₀⁻¹))`).
    ///
    /// Velocities and accelerations are the exact derivatives, so the samples are consistent.
    /// Refuses what [`sample_intervals`] refuses.
    pub fn minimum_jerk(
        goal_from_start: &Isometry3<f64>,
        via_in_goal: &Vector3<f64>,
        duration: f64,
        rate_hz: f64,
    ) -> Result<Self, SamplingError> {
        let count = sample_intervals(duration, rate_hz)?;
        let p0 = goal_from_start.translation.vector;
        let p1 = *via_in_goal;
        let q0 = goal_from_start.rotation;
        // Quadratic through p0 (σ=0), p1 (σ=½), origin (σ=1): p(σ) = a + bσ + cσ².
        let a = p0;
        let b = 4.0 * p1 - 3.0 * p0;
        let c = 2.0 * p0 - 4.0 * p1;
        // Rotation axis-angle from q0 to identity, expressed in c*: q(s) = exp(−s r0 / 2) q0.
        let r0 = quaternion_log2(&q0);
        let samples = (0..=count)
            .map(|k| {
                let t = k as f64 / rate_hz;
                let u = (t / duration).clamp(0.0, 1.0);
                let s = u.powi(3) * (10.0 - 15.0 * u + 6.0 * u * u);
                let s_dot = 30.0 * u * u * (1.0 - u).powi(2) / duration;
                let s_ddot = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (duration * duration);
                let position = a + b * s + c * s * s;
                let d_position = b + 2.0 * c * s;
                let velocity = d_position * s_dot;
                let acceleration = 2.0 * c * s_dot * s_dot + d_position * s_ddot;
                let rotation = quaternion_exp2(&(-s * r0)) * q0;
                let r = quaternion_log2(&rotation);
                let omega = -s_dot * r0;
                let alpha = -s_ddot * r0;
                Sample {
                    t,
                    e_p: stack(&position, &r),
                    xi: stack(&velocity, &omega),
                    xi_dot: stack(&acceleration, &alpha),
                }
            })
            .collect();
        Ok(Self { samples })
    }
}

fn stack(top: &Vector3<f64>, bottom: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(top.x, top.y, top.z, bottom.x, bottom.y, bottom.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The issue's `--rate 0` and `--duration 0` wrote a CSV of NaN; a huge rate allocated
    /// without bound. Each is refused, and a usable pair gives finite samples.
    #[test]
    fn minimum_jerk_refuses_sampling_that_cannot_give_a_demonstration() {
        let start = Isometry3::translation(0.1, 0.0, 0.3);
        let via = Vector3::new(0.05, 0.0, 0.1);
        for (duration, rate) in [(10.0, 0.0), (0.0, 50.0), (10.0, f64::NAN), (-1.0, 50.0)] {
            assert!(Demonstration::minimum_jerk(&start, &via, duration, rate).is_err());
        }
        assert!(matches!(
            Demonstration::minimum_jerk(&start, &via, 10.0, 1e12),
            Err(SamplingError::Count { .. })
        ));
        assert!(matches!(
            Demonstration::minimum_jerk(&start, &via, 0.01, 1.0),
            Err(SamplingError::Count { .. })
        ));
        let d = Demonstration::minimum_jerk(&start, &via, 10.0, 50.0).expect("usable");
        assert_eq!(d.len(), 501);
        assert!(
            d.samples
                .iter()
                .all(|s| s.e_p.iter().chain(&s.xi).all(|v| v.is_finite()))
        );
    }
}
