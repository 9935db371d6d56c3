//! One run with one contender (a controller and its servo law) as `runs.csv` and `paths.csv`
//! hold it: the row, how its run ended, and its columns, read and written with the `csv` crate
//! and serde by their names.

use super::contender::Contender;
use crate::closed_loop::{SetupError, SetupFailure};
use crate::summary::{OutcomeKind, Summary};
use crate::sweep::spec::Sample;
use crate::theory::{Cell, ConditionKey};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::servo::ServoLaw;
use std::fmt;

/// How a row's run ended: its outcome, or why it did not run to one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Ending {
    /// Ran to its outcome.
    Ran(OutcomeKind),
    /// The run could not be set up (a start outside the joint limits, a demonstration that
    /// cannot be generated or fitted): not a controller outcome.
    SetUpFailed(SetupFailure),
    /// The run failed while it ran (the renderer or the detector, or the watchdog ended it).
    Failed,
}

/// One run with one contender.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Run index.
    pub run: usize,
    /// The controller and its servo law.
    pub contender: Contender,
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
    pub fn new(sample: &Sample, contender: Contender, columns: &[String]) -> Self {
        debug_assert_eq!(sample.values.len(), columns.len());
        Self {
            run: sample.run,
            contender,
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

    /// The row's key columns.
    fn key(&self) -> Key {
        Key {
            run: self.run,
            controller: self.contender.controller,
            law: self.contender.law,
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

/// The columns that name a row (`law` empty for the DMP alone).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Key {
    run: usize,
    controller: Controller,
    law: Option<ServoLaw>,
}

impl Key {
    /// The contender; a file written before the laws (no `law` column) ran the paper's IBVS.
    fn contender(&self, has_law: bool) -> Contender {
        let law = match self.controller {
            Controller::Dmp => None,
            Controller::Switched | Controller::Ibvs if !has_law => Some(ServoLaw::Ibvs),
            Controller::Switched | Controller::Ibvs => self.law,
        };
        Contender {
            controller: self.controller,
            law,
        }
    }
}

/// The key's column names, in order.
const KEY_COLUMNS: [&str; 3] = ["run", "controller", "law"];

/// The index of a `runs.csv`'s first varied column: after the key, whose `law` a file written
/// before the laws lacks.
fn first_varied(has_law: bool) -> usize {
    if has_law {
        KEY_COLUMNS.len()
    } else {
        KEY_COLUMNS.len() - 1
    }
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
    law: Option<ServoLaw>,
    points: Path3,
}

/// The header of `paths.csv`.
pub fn paths_header() -> Vec<String> {
    KEY_COLUMNS
        .iter()
        .chain(&["points"])
        .map(|c| (*c).to_owned())
        .collect()
}

/// The header of `runs.csv` for the sweep's varied columns: run, controller and law, the
/// varied values, the outcomes, then a `theory_<key>` column per condition of
/// [`ConditionKey`].
pub fn runs_header(columns: &[String]) -> Vec<String> {
    KEY_COLUMNS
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
        controller: row.contender.controller,
        law: row.contender.law,
        points: Path3(path.to_vec()),
    }
}

/// The layout of a `runs.csv` header: its varied columns and where the theory's are.
#[derive(Debug, Clone)]
pub struct Layout {
    header: csv::StringRecord,
    /// Whether the header has a `law` column (a file written before the laws has none).
    has_law: bool,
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
        let has_law = names.get(2) == Some(&"law");
        let start = first_varied(has_law);
        if !OUTCOME_COLUMNS
            .iter()
            .all(|c| names.get(end..).is_some_and(|rest| rest.contains(c)))
        {
            return Err("not a sweep's runs.csv header".into());
        }
        Ok(Self {
            has_law,
            columns: names[start..end].iter().map(|n| (*n).to_owned()).collect(),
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
        let start = first_varied(self.has_law);
        let values = (start..start + self.columns.len())
            .map(|k| {
                let text = &record[k];
                text.parse::<f64>()
                    .map_err(|_| format!("`{text}` is not a number ({})", self.columns[k - start]))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        // Every condition's cell, or none (a run that did not run; a `runs.csv` written before
        // the theory's columns): a cell missing among others would shift the rest.
        let cells: Vec<&str> = self
            .theory
            .iter()
            .map(|k| k.map_or("", |k| &record[k]))
            .collect();
        let theory = if cells.iter().all(|c| c.is_empty()) {
            Vec::new()
        } else if let Some(k) = cells.iter().position(|c| c.is_empty()) {
            return Err(format!(
                "its theory_{} cell is empty beside the others",
                ConditionKey::all()
                    .nth(k)
                    .map_or_else(String::new, |key| key.to_string())
            ));
        } else {
            cells
                .iter()
                .map(|cell| cell.parse::<Cell>().map_err(|e| e.to_string()))
                .collect::<Result<_, _>>()?
        };
        if self.has_law && key.controller == Controller::Dmp && key.law.is_some() {
            return Err("the DMP alone runs no servo law: its `law` must be empty".into());
        }
        if self.has_law && key.controller != Controller::Dmp && key.law.is_none() {
            return Err(format!(
                "`{}` runs a servo law: `law` is empty",
                key.controller
            ));
        }
        Ok(Row {
            run: key.run,
            contender: key.contender(self.has_law),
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

/// The points of a `paths.csv` record (of the columns `header` names, or [`paths_header`]'s),
/// checked to belong to `row`.
pub fn parse_path(
    record: &csv::StringRecord,
    header: Option<&csv::StringRecord>,
    row: &Row,
) -> Result<Vec<[f32; 3]>, String> {
    let default = csv::StringRecord::from(paths_header());
    let header = header.unwrap_or(&default);
    let line: PathLine = record
        .deserialize(Some(header))
        .map_err(|e| e.to_string())?;
    let key = Key {
        run: line.run,
        controller: line.controller,
        law: line.law,
    };
    let contender = key.contender(header.iter().any(|c| c == "law"));
    if key.run != row.run || contender != row.contender {
        return Err(format!(
            "run {} {contender} does not match runs.csv's row",
            key.run
        ));
    }
    Ok(line.points.0)
}

/// The 1-based line of a CSV error or record.
pub fn line_of(position: Option<&csv::Position>) -> usize {
    position.map_or(0, |p| usize::try_from(p.line()).unwrap_or(usize::MAX))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::theory::Verdict;

    use crate::sweep::outputs::csv_text;

    fn reader(text: &str) -> csv::Reader<&[u8]> {
        csv::ReaderBuilder::new().from_reader(text.as_bytes())
    }

    fn row(reason: &str) -> Row {
        Row {
            run: 3,
            contender: Contender {
                controller: Controller::Dmp,
                law: None,
            },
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

    /// A `runs.csv` written before the laws (no `law` column) reads as the paper's IBVS.
    #[test]
    fn a_runs_csv_without_the_law_column_reads_as_the_papers_ibvs() {
        let columns = vec!["dq0".to_owned(), "k_p".to_owned()];
        let mut written = row("r");
        written.contender = Contender {
            controller: Controller::Switched,
            law: Some(ServoLaw::Ibvs),
        };
        let text = csv_text(&runs_header(&columns), [row_record(&written)]).expect("csv");
        // Every record without its third field, as the files before the laws had them.
        let mut old = csv::Writer::from_writer(Vec::new());
        let mut new = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        for record in new.records() {
            let record = record.expect("parsed");
            let fields = record.iter().enumerate().filter(|(k, _)| *k != 2);
            old.write_record(fields.map(|(_, f)| f)).expect("written");
        }
        let old = String::from_utf8(old.into_inner().expect("flushed")).expect("UTF-8");
        assert!(old.starts_with("run,controller,dq0,"), "{old}");
        let mut csv = reader(&old);
        let layout = Layout::of(&csv.headers().expect("header").clone()).expect("layout");
        assert_eq!(layout.columns, columns);
        let record = csv.records().next().expect("a record").expect("parsed");
        assert_eq!(layout.row(&record), Ok(written));
    }

    /// The outcome columns' names are the struct's fields, as serde writes them.
    #[test]
    fn the_outcome_columns_are_the_fields_serde_writes() {
        let mut writer = csv::Writer::from_writer(Vec::new());
        writer.serialize(row("r").outcomes()).expect("serialised");
        let text = String::from_utf8(writer.into_inner().expect("flushed")).expect("UTF-8");
        assert_eq!(
            text.lines().next(),
            Some(OUTCOME_COLUMNS.join(",").as_str())
        );
    }

    /// A theory cell missing among the others is refused rather than shifting the rest.
    #[test]
    fn a_row_with_one_theory_cell_empty_is_refused() {
        let columns = vec!["dq0".to_owned(), "k_p".to_owned()];
        let text = csv_text(&runs_header(&columns), [row_record(&row("r"))]).expect("csv");
        let holed = text.replacen("holds:1.5", "", 1);
        let mut csv = reader(&holed);
        let layout = Layout::of(&csv.headers().expect("header").clone()).expect("layout");
        let record = csv.records().next().expect("a record").expect("parsed");
        let error = layout.row(&record).expect_err("refused");
        assert!(error.contains("theory_dmp_gain_cond"), "{error}");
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
