//! What a sweep writes: `runs.csv` (a row per run and controller), `paths.csv` (the camera's
//! path of each), and from those the findings ([`super::findings`]). `sweep-merge` reads the
//! CSVs of several shards back and writes the same outputs. Both files are read and written
//! with the `csv` crate and serde, by their header's column names.

use super::findings::{figures, recording, summary_markdown};
use super::spec::Sample;
use crate::closed_loop::{SetupError, SetupFailure};
use crate::scene::{self, Scene};
use crate::summary::{OutcomeKind, Summary};
use crate::theory::{Cell, ConditionKey};
use dmp_ibvs_control::controller::Controller;
use std::fmt;
use std::path::{Path, PathBuf};

/// How a row's run ended: its outcome, or why it did not run to one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Ending {
    /// Ran to its outcome.
    Ran(OutcomeKind),
    /// The run could not be set up (a start outside the joint limits, a demonstration that
    /// cannot be generated or fitted): not a controller outcome.
    SetUpFailed(SetupFailure),
    /// The run failed while it ran (the renderer or the detector).
    Failed,
}

/// One run with one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Run index.
    pub run: usize,
    /// Controller.
    pub controller: Controller,
    /// The varied values (columns of the sweep).
    pub values: Vec<f64>,
    /// How it ended.
    pub ending: Ending,
    /// The number the ending turns on (the final ‖e_p‖, or the time of a stop).
    pub value: Option<f64>,
    /// Final ‖x‖, ‖ρ‖, ‖e_i‖, ‖e_p‖ (mean of the last 5 camera frames).
    pub norms: [Option<f64>; 4],
    /// Switches of σ.
    pub switches: usize,
    /// Time from which ‖e_p‖ stayed within the bound, s (converged runs).
    pub time_to_converge: Option<f64>,
    /// What the ending says, with its numbers, for a person (never read back for meaning).
    pub reason: String,
    /// Each theory condition's verdict and number, in [`ConditionKey`]'s order (empty for a
    /// run that did not run).
    pub theory: Vec<Cell>,
}

impl Row {
    /// An empty row for a run (filled by [`Row::fill`], or left with a set-up failure).
    pub fn new(sample: &Sample, controller: Controller, columns: &[String]) -> Self {
        debug_assert_eq!(sample.values.len(), columns.len());
        Self {
            run: sample.run,
            controller,
            values: sample.values.clone(),
            ending: Ending::Failed,
            value: None,
            norms: [None; 4],
            switches: 0,
            time_to_converge: None,
            reason: String::new(),
            theory: Vec::new(),
        }
    }

    /// Take a finished run's summary; `inside_since` is the first step's time from which
    /// ‖e_p‖ stayed within the bound to the end, if it did.
    pub fn fill(&mut self, summary: &Summary, inside_since: Option<f64>) {
        let n = &summary.final_norms;
        self.ending = Ending::Ran(summary.outcome.into());
        self.value = summary.outcome.value();
        self.norms = [Some(n.x), n.rho, n.e_i, Some(n.e_p)];
        self.switches = summary.switches.len();
        self.time_to_converge = inside_since.filter(|_| summary.converged);
        self.reason = summary.outcome.to_string();
        self.theory = summary.theory.iter().map(|c| c.cell()).collect();
    }

    /// Mark this row as a run that could not be set up: not a controller outcome.
    pub fn set_up_failed(&mut self, error: &SetupError) {
        self.ending = Ending::SetUpFailed(error.into());
        self.reason = error.to_string();
    }

    /// Mark this row as a run that failed while it ran.
    pub fn failed(&mut self, error: &impl fmt::Display) {
        self.ending = Ending::Failed;
        self.reason = error.to_string();
    }

    /// Whether the run converged.
    pub fn converged(&self) -> bool {
        self.ending == Ending::Ran(OutcomeKind::Converged)
    }

    /// Whether the run could not be set up; such a row is counted apart from the controllers'
    /// outcomes.
    pub fn is_set_up_failure(&self) -> bool {
        matches!(self.ending, Ending::SetUpFailed(_))
    }

    /// The controller as the sweep file names it.
    pub fn controller_name(&self) -> &'static str {
        self.controller.into()
    }

    /// The row's key columns.
    fn key(&self) -> Key {
        Key {
            run: self.run,
            controller: self.controller,
        }
    }

    /// The row's outcome columns.
    fn outcomes(&self) -> Outcomes {
        let [x, rho, e_i, e_p] = self.norms;
        let (outcome, setup_failure) = match self.ending {
            Ending::Ran(kind) => (kind.into(), None),
            Ending::SetUpFailed(failure) => ("set_up_failed", Some(failure)),
            Ending::Failed => ("failed", None),
        };
        Outcomes {
            outcome: outcome.to_owned(),
            setup_failure,
            value: self.value,
            x,
            rho,
            e_i,
            e_p,
            switches: self.switches,
            time_to_converge: self.time_to_converge,
            reason: self.reason.clone(),
        }
    }
}

/// The columns that name a row.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Key {
    run: usize,
    controller: Controller,
}

/// The columns after the varied ones.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Outcomes {
    /// An [`OutcomeKind`], `set_up_failed` or `failed`.
    outcome: String,
    setup_failure: Option<SetupFailure>,
    value: Option<f64>,
    x: Option<f64>,
    rho: Option<f64>,
    e_i: Option<f64>,
    e_p: Option<f64>,
    switches: usize,
    time_to_converge: Option<f64>,
    reason: String,
}

/// [`Outcomes`]' column names, in order.
const OUTCOME_COLUMNS: [&str; 10] = [
    "outcome",
    "setup_failure",
    "value",
    "x",
    "rho",
    "e_i",
    "e_p",
    "switches",
    "time_to_converge",
    "reason",
];

impl Outcomes {
    fn ending(&self) -> Result<Ending, String> {
        match (self.outcome.as_str(), self.setup_failure) {
            ("set_up_failed", Some(failure)) => Ok(Ending::SetUpFailed(failure)),
            ("set_up_failed", None) => Err("a set-up failure without its `setup_failure`".into()),
            ("failed", _) => Ok(Ending::Failed),
            (kind, _) => kind
                .parse::<OutcomeKind>()
                .map(Ending::Ran)
                .map_err(|_| format!("`{kind}` is not an outcome")),
        }
    }
}

/// A camera path: the points of `paths.csv`'s `points` column, `x y z;x y z;…`, metres.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Path3(pub Vec<[f32; 3]>);

impl fmt::Display for Path3 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, p) in self.0.iter().enumerate() {
            let separator = if k == 0 { "" } else { ";" };
            write!(f, "{separator}{:.4} {:.4} {:.4}", p[0], p[1], p[2])?;
        }
        Ok(())
    }
}

impl std::str::FromStr for Path3 {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let mut path = Vec::new();
        for point in text.split(';').filter(|p| !p.is_empty()) {
            let xyz: Vec<f32> = point
                .split(' ')
                .map(str::parse::<f32>)
                .collect::<Result<_, _>>()
                .map_err(|_| format!("`{point}` is not a point"))?;
            let [x, y, z] = xyz[..] else {
                return Err(format!("`{point}` is not x y z"));
            };
            path.push([x, y, z]);
        }
        Ok(Path3(path))
    }
}

impl serde::Serialize for Path3 {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Path3 {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// A line of `paths.csv`.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct PathLine {
    run: usize,
    controller: Controller,
    points: Path3,
}

/// An output that could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be written or read.
    #[error("{file}: cannot write or read it")]
    Io {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A CSV could not be written or read as CSV.
    #[error("{file}: not CSV")]
    Csv {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: csv::Error,
    },
    /// A CSV of a shard is not what a sweep writes.
    #[error("{file}:{line}: {message}")]
    Format {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A recording could not be written.
    #[error("{file}: cannot write the recording")]
    Recording {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The base scene named in `meta.json` cannot be loaded.
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
}

/// Map an I/O error on `file`.
pub fn io(file: &Path) -> impl FnOnce(std::io::Error) -> OutputError + use<> {
    let file = file.to_path_buf();
    move |source| OutputError::Io { file, source }
}

/// Map an error writing the recording `file`.
pub fn recording_error<E: std::error::Error + Send + Sync + 'static>(
    file: &Path,
) -> impl FnOnce(E) -> OutputError + use<E> {
    let file = file.to_path_buf();
    move |e| OutputError::Recording {
        file,
        source: Box::new(e),
    }
}

/// The header of `runs.csv` for the sweep's varied columns: run and controller, the varied
/// values, the outcomes, then a `theory_<key>` column per condition of [`ConditionKey`].
pub fn runs_header(columns: &[String]) -> Vec<String> {
    ["run", "controller"]
        .iter()
        .map(|c| (*c).to_owned())
        .chain(columns.iter().cloned())
        .chain(OUTCOME_COLUMNS.iter().map(|c| (*c).to_owned()))
        .chain(ConditionKey::all().map(|k| format!("theory_{k}")))
        .collect()
}

/// A row as `runs.csv` holds it, for a CSV writer's `serialize`: the key, the varied values,
/// the outcomes and the theory's cells (empty for a run that did not run).
pub fn row_record(row: &Row) -> impl serde::Serialize + use<> {
    let theory: Vec<String> = (0..ConditionKey::COUNT)
        .map(|k| row.theory.get(k).map(Cell::to_string).unwrap_or_default())
        .collect();
    (row.key(), row.values.clone(), row.outcomes(), theory)
}

/// A row's path as `paths.csv` holds it.
pub fn path_record(row: &Row, path: &[[f32; 3]]) -> impl serde::Serialize + use<> {
    PathLine {
        run: row.run,
        controller: row.controller,
        points: Path3(path.to_vec()),
    }
}

/// The layout of a `runs.csv` header: its varied columns and where the theory's are.
#[derive(Debug, Clone)]
pub struct Layout {
    header: csv::StringRecord,
    /// The varied columns' names.
    pub columns: Vec<String>,
    theory: Vec<Option<usize>>,
}

impl Layout {
    /// The layout of `header`, or what is wrong with it.
    pub fn of(header: &csv::StringRecord) -> Result<Self, String> {
        let names: Vec<&str> = header.iter().collect();
        let first_outcome = names.iter().position(|n| *n == OUTCOME_COLUMNS[0]);
        let (Some(["run", "controller"]), Some(end)) = (names.get(..2), first_outcome) else {
            return Err("not a sweep's runs.csv header".into());
        };
        if !OUTCOME_COLUMNS
            .iter()
            .all(|c| names.get(end..).is_some_and(|rest| rest.contains(c)))
        {
            return Err("not a sweep's runs.csv header".into());
        }
        Ok(Self {
            columns: names[2..end].iter().map(|n| (*n).to_owned()).collect(),
            // A `runs.csv` written before the theory's columns has none.
            theory: ConditionKey::all()
                .map(|k| {
                    let name = format!("theory_{k}");
                    names.iter().position(|n| *n == name)
                })
                .collect(),
            header: header.clone(),
        })
    }

    /// A record of this layout as a row.
    pub fn row(&self, record: &csv::StringRecord) -> Result<Row, String> {
        if record.len() != self.header.len() {
            return Err(format!(
                "{} fields, the header has {}",
                record.len(),
                self.header.len()
            ));
        }
        let key: Key = record
            .deserialize(Some(&self.header))
            .map_err(|e| e.to_string())?;
        let outcomes: Outcomes = record
            .deserialize(Some(&self.header))
            .map_err(|e| e.to_string())?;
        let values = (2..2 + self.columns.len())
            .map(|k| {
                let text = &record[k];
                text.parse::<f64>()
                    .map_err(|_| format!("`{text}` is not a number ({})", self.columns[k - 2]))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let theory = self
            .theory
            .iter()
            .filter_map(|k| k.map(|k| &record[k]))
            .filter(|cell| !cell.is_empty())
            .map(|cell| cell.parse::<Cell>().map_err(|e| e.to_string()))
            .collect::<Result<_, _>>()?;
        Ok(Row {
            run: key.run,
            controller: key.controller,
            values,
            ending: outcomes.ending()?,
            value: outcomes.value,
            norms: [outcomes.x, outcomes.rho, outcomes.e_i, outcomes.e_p],
            switches: outcomes.switches,
            time_to_converge: outcomes.time_to_converge,
            reason: outcomes.reason,
            theory,
        })
    }
}

/// The points of a `paths.csv` record, checked to belong to `row`.
pub fn parse_path(record: &csv::StringRecord, row: &Row) -> Result<Vec<[f32; 3]>, String> {
    let line: PathLine = record.deserialize(None).map_err(|e| e.to_string())?;
    if line.run != row.run || line.controller != row.controller {
        return Err(format!(
            "run {} {} does not match runs.csv's row",
            line.run, line.controller
        ));
    }
    Ok(line.points.0)
}

/// The 1-based line of a CSV error or record.
pub fn line_of(position: Option<&csv::Position>) -> usize {
    position.map_or(0, |p| usize::try_from(p.line()).unwrap_or(usize::MAX))
}

/// CSV text of `records` after `header` (none when empty).
pub fn csv_text<T: serde::Serialize>(
    header: &[String],
    records: impl IntoIterator<Item = T>,
) -> Result<String, csv::Error> {
    let mut writer = csv::WriterBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_writer(Vec::new());
    if !header.is_empty() {
        writer.write_record(header)?;
    }
    for record in records {
        writer.serialize(record)?;
    }
    let bytes = writer.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Write `runs.csv` and `paths.csv`.
pub fn write_rows(
    out: &Path,
    columns: &[String],
    rows: &[Row],
    paths: &[Vec<[f32; 3]>],
) -> Result<(), OutputError> {
    let csv_error = |name: &str| {
        let file = out.join(name);
        move |source| OutputError::Csv { file, source }
    };
    let runs = csv_text(&runs_header(columns), rows.iter().map(row_record))
        .map_err(csv_error("runs.csv"))?;
    let path_header = ["run", "controller", "points"].map(str::to_owned);
    let path_text = csv_text(
        &path_header,
        rows.iter()
            .zip(paths)
            .map(|(row, path)| path_record(row, path)),
    )
    .map_err(csv_error("paths.csv"))?;
    for (name, text) in [("runs.csv", runs), ("paths.csv", path_text)] {
        write_whole(&out.join(name), &text)?;
    }
    Ok(())
}

/// Write `file` so that a kill leaves either the old file or the whole new one: the text goes
/// to a temporary file beside it, which is then renamed over it.
pub fn write_whole(file: &Path, text: &str) -> Result<(), OutputError> {
    let mut temporary = file.as_os_str().to_owned();
    temporary.push(".partial");
    let temporary = PathBuf::from(temporary);
    std::fs::write(&temporary, text).map_err(io(&temporary))?;
    std::fs::rename(&temporary, file).map_err(io(file))
}

/// A CSV reader of `file`'s text.
fn reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes())
}

/// Read `runs.csv` and `paths.csv` back from a sweep's (or a shard's) folder: the column names,
/// the rows and their paths.
#[allow(clippy::type_complexity)]
pub fn read_rows(dir: &Path) -> Result<(Vec<String>, Vec<Row>, Vec<Vec<[f32; 3]>>), OutputError> {
    let file = dir.join("runs.csv");
    let text = std::fs::read_to_string(&file).map_err(io(&file))?;
    let bad = |line: usize, message: String| OutputError::Format {
        file: file.clone(),
        line,
        message,
    };
    let mut csv = reader(&text);
    let header = csv
        .headers()
        .map_err(|e| bad(line_of(e.position()), e.to_string()))?
        .clone();
    let layout = Layout::of(&header).map_err(|m| bad(1, m))?;
    let mut rows = Vec::new();
    for record in csv.records() {
        let record = record.map_err(|e| bad(line_of(e.position()), e.to_string()))?;
        let line = line_of(record.position());
        rows.push(layout.row(&record).map_err(|m| bad(line, m))?);
    }
    let paths = read_paths(dir, &rows)?;
    Ok((layout.columns, rows, paths))
}

/// `paths.csv`: one line per row of `runs.csv`, in the same order.
fn read_paths(dir: &Path, rows: &[Row]) -> Result<Vec<Vec<[f32; 3]>>, OutputError> {
    let file = dir.join("paths.csv");
    let text = std::fs::read_to_string(&file).map_err(io(&file))?;
    let bad = |line: usize, message: String| OutputError::Format {
        file: file.clone(),
        line,
        message,
    };
    let records = reader(&text)
        .into_records()
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| bad(line_of(e.position()), e.to_string()))?;
    if records.len() != rows.len() {
        return Err(bad(
            1,
            format!(
                "{} paths for the {} rows of runs.csv",
                records.len(),
                rows.len()
            ),
        ));
    }
    records
        .iter()
        .zip(rows)
        .map(|(record, row)| {
            parse_path(record, row).map_err(|m| bad(line_of(record.position()), m))
        })
        .collect()
}

/// Write `summary.md`, the figures and `sweep.rrd` from the folder's `runs.csv` and `paths.csv`.
pub fn finish(out: &Path, base: &Scene) -> Result<(), OutputError> {
    let (columns, rows, paths) = read_rows(out)?;
    write_whole(&out.join("summary.md"), &summary_markdown(&rows))?;
    figures(out, &columns, &rows)?;
    recording(out, base, &rows, &paths)
}

/// The file naming the sweep's base scene, for `sweep-merge`.
const BASE_SCENE: &str = "scene.txt";

/// Remember the sweep's base scene in `out`.
pub fn write_base_scene(out: &Path, scene: &Path) -> Result<(), OutputError> {
    let absolute = std::fs::canonicalize(scene).map_err(io(scene))?;
    write_whole(&out.join(BASE_SCENE), &absolute.display().to_string())
}

/// `sweep-merge`: concatenate the shards' rows (in run order) into `out` and write the same
/// outputs as an unsharded sweep.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Vec<Row>, OutputError> {
    let Some(first) = dirs.first() else {
        return Ok(Vec::new());
    };
    let file = first.join(BASE_SCENE);
    let base = PathBuf::from(std::fs::read_to_string(&file).map_err(io(&file))?.trim());
    let identity = super::journal::Identity::read(first)?;
    let mut all: Vec<(Row, Vec<[f32; 3]>)> = Vec::new();
    let mut header: Option<Vec<String>> = None;
    for dir in dirs {
        let other = super::journal::Identity::read(dir)?;
        if let Some(difference) = identity.difference(&other, true) {
            return Err(OutputError::Format {
                file: dir.join("sweep.json"),
                line: 1,
                message: format!(
                    "a shard of another sweep than {}'s ({difference})",
                    first.display()
                ),
            });
        }
        let (columns, rows, paths) = read_rows(dir)?;
        if header.as_ref().is_some_and(|h| *h != columns) {
            return Err(OutputError::Format {
                file: dir.join("runs.csv"),
                line: 1,
                message: "its columns differ from the first shard's".into(),
            });
        }
        header = Some(columns);
        all.extend(rows.into_iter().zip(paths));
        let failures = dir.join("failures");
        if let Ok(entries) = std::fs::read_dir(&failures) {
            let target = out.join("failures");
            std::fs::create_dir_all(&target).map_err(io(&target))?;
            for entry in entries.flatten() {
                let to = target.join(entry.file_name());
                std::fs::copy(entry.path(), &to).map_err(io(&to))?;
            }
        }
    }
    // Stable: a run's rows stay in the sweep file's controller order.
    all.sort_by_key(|(r, _)| r.run);
    let (rows, paths): (Vec<Row>, Vec<Vec<[f32; 3]>>) = all.into_iter().unzip();
    std::fs::create_dir_all(out).map_err(io(out))?;
    write_rows(out, &header.unwrap_or_default(), &rows, &paths)?;
    write_base_scene(out, &base)?;
    let scene = scene::load(&base)?;
    finish(out, &scene)?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::Verdict;

    fn row(reason: &str) -> Row {
        Row {
            run: 3,
            controller: Controller::Dmp,
            values: vec![0.25, -1e-3],
            ending: Ending::Ran(OutcomeKind::Far),
            value: Some(0.3),
            norms: [Some(1.0), None, Some(0.5), Some(0.3)],
            switches: 2,
            time_to_converge: None,
            reason: reason.to_owned(),
            theory: vec![
                Cell {
                    verdict: Verdict::Holds,
                    value: Some(1.5)
                };
                ConditionKey::COUNT
            ],
        }
    }

    /// A row, quotes, commas and line breaks in its reason included, reads back as written.
    #[test]
    fn a_row_round_trips_through_runs_csv() {
        let columns = vec!["dq0".to_owned(), "k_p".to_owned()];
        let written = row("final ‖e_p‖ = 0.3, \"far\"\nsee run 3");
        let text = csv_text(&runs_header(&columns), [row_record(&written)]).expect("csv");
        let mut csv = reader(&text);
        let layout = Layout::of(&csv.headers().expect("header").clone()).expect("layout");
        assert_eq!(layout.columns, columns);
        let record = csv.records().next().expect("a record").expect("parsed");
        assert_eq!(layout.row(&record), Ok(written));
    }

    /// A set-up failure keeps its kind, and a bad outcome is refused with its text.
    #[test]
    fn endings_read_back_and_bad_ones_are_named() {
        let mut failed = row("outside");
        failed.ending = Ending::SetUpFailed(SetupFailure::Arm);
        failed.values.clear();
        failed.theory.clear();
        let text = csv_text(&runs_header(&[]), [row_record(&failed)]).expect("csv");
        let mut csv = reader(&text);
        let layout = Layout::of(&csv.headers().expect("header").clone()).expect("layout");
        let record = csv.records().next().expect("a record").expect("parsed");
        assert_eq!(layout.row(&record).map(|r| r.ending), Ok(failed.ending));
        let bad = text.replace("set_up_failed", "exploded");
        let mut csv = reader(&bad);
        let record = csv.records().next().expect("a record").expect("parsed");
        let error = layout.row(&record).expect_err("refused");
        assert!(error.contains("`exploded` is not an outcome"), "{error}");
    }
}
