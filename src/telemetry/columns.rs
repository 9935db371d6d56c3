//! Per-step signals buffered as columns and sent with `send_columns`: one chunk per entity per
//! flush instead of one log call per entity per step (the row-by-row SDK path cost ~400 µs per
//! control step, most of a run's time).

use super::{SIM_TIME, STEP, TelemetryError};
use rerun::RecordingStream;
use std::collections::BTreeMap;

/// Control steps buffered before the columns are sent when nobody watches live (2 s of
/// simulated time at 120 Hz): a file-only run.
pub const FLUSH_ROWS: usize = 240;

#[derive(Default)]
struct Index {
    times: Vec<f64>,
    steps: Vec<i64>,
}

impl Index {
    fn push(&mut self, t: f64, step: i64) {
        self.times.push(t);
        self.steps.push(step);
    }

    fn take(&mut self) -> [rerun::TimeColumn; 2] {
        [
            rerun::TimeColumn::new_duration_secs(SIM_TIME, std::mem::take(&mut self.times)),
            rerun::TimeColumn::new_sequence(STEP, std::mem::take(&mut self.steps)),
        ]
    }
}

#[derive(Default)]
struct ScalarSeries {
    index: Index,
    width: usize,
    values: Vec<f64>,
}

#[derive(Default)]
struct TransformSeries {
    index: Index,
    translations: Vec<[f32; 3]>,
    quaternions: Vec<rerun::Quaternion>,
}

/// Buffered columns, keyed by entity path.
#[derive(Default)]
pub struct Columns {
    scalars: BTreeMap<String, ScalarSeries>,
    transforms: BTreeMap<String, TransformSeries>,
    rows: usize,
    /// The branch whose scalars these are, sent at its paths (none: the original's).
    branch: Option<u32>,
}

impl Columns {
    /// Append one row of scalars (all rows of an entity must have the same width).
    pub fn scalars(
        &mut self,
        path: &str,
        t: f64,
        step: i64,
        values: impl IntoIterator<Item = f64>,
    ) {
        let series = match self.scalars.get_mut(path) {
            Some(series) => series,
            None => self.scalars.entry(path.to_owned()).or_default(),
        };
        let before = series.values.len();
        series.values.extend(values);
        let width = series.values.len() - before;
        // A row of no values (the free camera's joints) is no row: nothing goes out for it.
        if width > 0 {
            series.width = width;
            series.index.push(t, step);
        }
    }

    /// Append one row of a pose.
    pub fn transform(
        &mut self,
        path: &str,
        t: f64,
        step: i64,
        translation: [f32; 3],
        rotation: rerun::Quaternion,
    ) {
        let series = match self.transforms.get_mut(path) {
            Some(series) => series,
            None => self.transforms.entry(path.to_owned()).or_default(),
        };
        series.translations.push(translation);
        series.quaternions.push(rotation);
        series.index.push(t, step);
    }

    /// Send the scalars at branch `n`'s paths from now on (flush first what went before).
    pub fn set_branch(&mut self, n: u32) {
        self.branch = Some(n);
    }

    /// Count a finished step; true when [`FLUSH_ROWS`] steps are buffered.
    pub fn end_row(&mut self) -> bool {
        self.rows += 1;
        self.rows >= FLUSH_ROWS
    }

    /// Send everything buffered.
    pub fn flush(&mut self, rec: &RecordingStream) -> Result<(), TelemetryError> {
        self.rows = 0;
        for (path, series) in &mut self.scalars {
            if series.values.is_empty() {
                continue;
            }
            let rows = series.index.times.len();
            let values = std::mem::take(&mut series.values);
            let columns = rerun::Scalars::new(values)
                .columns(std::iter::repeat_n(series.width, rows))
                .map_err(|e| TelemetryError::Columns(Box::new(e)))?;
            let path = match self.branch {
                Some(n) => super::branch_path(path, n),
                None => path.clone(),
            };
            rec.send_columns(path, series.index.take(), columns)?;
        }
        for (path, series) in &mut self.transforms {
            if series.translations.is_empty() {
                continue;
            }
            let columns = rerun::Transform3D::update_fields()
                .with_many_translation(std::mem::take(&mut series.translations))
                .with_many_quaternion(std::mem::take(&mut series.quaternions))
                .columns_of_unit_batches()
                .map_err(|e| TelemetryError::Columns(Box::new(e)))?;
            rec.send_columns(path.as_str(), series.index.take(), columns)?;
        }
        Ok(())
    }
}
