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

/// One CSV row, by the header's names.
#[derive(Debug, serde::Deserialize)]
struct Row {
    t: f64,
    tx: f64,
    ty: f64,
    tz: f64,
    rx: f64,
    ry: f64,
    rz: f64,
    vx: f64,
    vy: f64,
    vz: f64,
    wx: f64,
    wy: f64,
    wz: f64,
    ax: f64,
    ay: f64,
    az: f64,
    alx: f64,
    aly: f64,
    alz: f64,
}

impl Row {
    /// The values in [`HEADER`]'s order.
    fn values(&self) -> [f64; 19] {
        [
            self.t, self.tx, self.ty, self.tz, self.rx, self.ry, self.rz, self.vx, self.vy,
            self.vz, self.wx, self.wy, self.wz, self.ax, self.ay, self.az, self.alx, self.aly,
            self.alz,
        ]
    }
}

/// The message for a field that is not a number in range.
fn not_a_number(column: Option<&&str>, record: &csv::StringRecord, field: Option<u64>) -> String {
    let text = field
        .and_then(|k| record.get(k as usize))
        .unwrap_or_default();
    format!(
        "column `{}`: `{text}` is not a number within ±{MAX_MAGNITUDE:e}",
        column.copied().unwrap_or("?")
    )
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
    #[error("{file}: cannot read or write it")]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The CSV could not be written.
    #[error("{file}: cannot write it as CSV")]
    Csv {
        /// The file.
        file: PathBuf,
        /// The CSV writer's error.
        #[source]
        source: csv::Error,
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

    /// Parse demonstration CSV text; `path` names the file in errors (with the line and the
    /// column).
    pub fn parse(text: &str, path: &Path) -> Result<Self, DemonstrationError> {
        let error = |line: usize, message: String| DemonstrationError::Format {
            file: path.to_path_buf(),
            line,
            message,
        };
        let line_of = |position: Option<&csv::Position>| {
            position.map_or(1, |p| usize::try_from(p.line()).unwrap_or(usize::MAX))
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map_err(|e| error(line_of(e.position()), e.to_string()))?
            .clone();
        if header.is_empty() || header.iter().all(str::is_empty) {
            return Err(error(1, "the file is empty; expected a header line".into()));
        }
        if header.iter().ne(HEADER) {
            return Err(error(
                1,
                format!("the header must be `{}`", HEADER.join(",")),
            ));
        }
        let mut samples: Vec<Sample> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| error(line_of(e.position()), e.to_string()))?;
            let number = line_of(record.position());
            if record.len() != HEADER.len() {
                return Err(error(
                    number,
                    format!("expected {} columns, found {}", HEADER.len(), record.len()),
                ));
            }
            let row: Row = record.deserialize(Some(&header)).map_err(|e| {
                let field = match e.kind() {
                    csv::ErrorKind::Deserialize { err, .. } => err.field(),
                    _ => None,
                };
                let column = field.and_then(|k| HEADER.get(k as usize));
                error(number, not_a_number(column, &record, field))
            })?;
            let values = row.values();
            // A value beyond ±MAX_MAGNITUDE is finite but squares past f64 in the fit.
            if let Some(k) = values
                .iter()
                .position(|v| !(v.is_finite() && v.abs() <= MAX_MAGNITUDE))
            {
                return Err(error(
                    number,
                    not_a_number(HEADER.get(k), &record, Some(k as u64)),
                ));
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
    pub fn to_csv(&self) -> Result<String, csv::Error> {
        let mut writer = csv::Writer::from_writer(Vec::new());
        let rows = std::iter::once(HEADER.map(str::to_owned).to_vec()).chain(
            self.samples.iter().map(|s| {
                std::iter::once(format!("{:.6}", s.t))
                    .chain(
                        s.e_p
                            .iter()
                            .chain(s.xi.iter())
                            .chain(s.xi_dot.iter())
                            .map(|v| format!("{v:.9e}")),
                    )
                    .collect()
            }),
        );
        for row in rows {
            writer.write_record(&row)?;
        }
        let bytes = writer.into_inner().map_err(|e| e.into_error())?;
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    }

    /// Write the CSV.
    pub fn write(&self, path: &Path) -> Result<(), DemonstrationError> {
        let text = self.to_csv().map_err(|source| DemonstrationError::Csv {
            file: path.to_path_buf(),
            source,
        })?;
        std::fs::write(path, text).map_err(|source| DemonstrationError::Io {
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

    const SHIPPED: &str = include_str!("../../../assets/exp1_demo.csv");

    /// The shipped demonstration reads, and writing it again gives the same bytes (its numbers
    /// were written by [`Demonstration::to_csv`]).
    #[test]
    fn the_shipped_demonstration_round_trips_byte_for_byte() {
        let d = Demonstration::parse(SHIPPED, Path::new("exp1_demo.csv")).expect("shipped");
        assert_eq!(d.len(), SHIPPED.lines().count() - 1);
        assert_eq!(d.to_csv().expect("CSV"), SHIPPED);
    }

    /// A bad value names its line and column; blank lines and spaces around values are fine.
    #[test]
    fn a_bad_value_names_its_line_and_column() {
        let mut lines: Vec<String> = SHIPPED.lines().map(str::to_owned).collect();
        let mut fields: Vec<&str> = lines[3].split(',').collect();
        fields[2] = "oops";
        lines[3] = fields.join(",");
        let error = Demonstration::parse(&lines.join("\n"), Path::new("d.csv")).expect_err("bad");
        assert!(
            error
                .to_string()
                .starts_with("d.csv:4: column `ty`: `oops`"),
            "{error}"
        );
        lines[3] = lines[3].replace("oops", "1e300");
        let error = Demonstration::parse(&lines.join("\n"), Path::new("d.csv")).expect_err("big");
        assert!(
            error
                .to_string()
                .starts_with("d.csv:4: column `ty`: `1e300`"),
            "{error}"
        );
        let spaced = SHIPPED.replace(',', " , ").replacen('\n', "\n\n", 3);
        let d = Demonstration::parse(&spaced, Path::new("d.csv")).expect("spaced");
        assert_eq!(d.len(), SHIPPED.lines().count() - 1);
        let short = "t,tx\n0,1\n";
        let error = Demonstration::parse(short, Path::new("d.csv")).expect_err("header");
        assert!(
            error.to_string().starts_with("d.csv:1: the header must be"),
            "{error}"
        );
    }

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
