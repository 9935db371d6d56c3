//! What a sweep writes: `runs.csv` (a row per run and controller), `paths.csv` (the camera's
//! path of each), and from those the findings ([`super::findings`]). `sweep-merge` reads the
//! CSVs of several shards back and writes the same outputs.

use super::findings::{figures, recording, summary_markdown};
use super::spec::Sample;
use crate::closed_loop::Controller;
use crate::scene::{self, Scene};
use crate::summary::Summary;
use crate::theory::{CONDITION_KEYS, Verdict, csv_cell};
use std::path::{Path, PathBuf};

/// One run with one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Run index.
    pub run: usize,
    /// Controller.
    pub controller: Controller,
    /// The varied values (columns of the sweep).
    pub values: Vec<f64>,
    /// Final ‖e_p‖ within the scene's `limits.converged_pose_error`, run to the end.
    pub converged: bool,
    /// Final ‖x‖, ‖ρ‖, ‖e_i‖, ‖e_p‖ (mean of the last 5 camera frames).
    pub norms: [Option<f64>; 4],
    /// Switches of σ.
    pub switches: usize,
    /// Time from which ‖e_p‖ stayed within the bound, s (converged runs).
    pub time_to_converge: Option<f64>,
    /// `converged`, or why not.
    pub reason: String,
    /// Each theory condition's verdict and number, in [`CONDITION_KEYS`]'s order (empty for a
    /// run that could not be set up).
    pub theory: Vec<(Verdict, Option<f64>)>,
}

/// The start of the reason of a run that could not be set up.
pub const SET_UP_PREFIX: &str = "set-up: ";

impl Row {
    /// An empty row for a run (filled by [`Row::fill`], or left with a set-up failure).
    pub fn new(sample: &Sample, controller: Controller, columns: &[String]) -> Self {
        debug_assert_eq!(sample.values.len(), columns.len());
        Self {
            run: sample.run,
            controller,
            values: sample.values.clone(),
            converged: false,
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
        self.converged = summary.converged;
        self.norms = [Some(n.x), n.rho, n.e_i, Some(n.e_p)];
        self.switches = summary.switches.len();
        self.time_to_converge = inside_since.filter(|_| summary.converged);
        self.reason = if summary.converged {
            "converged".to_owned()
        } else {
            summary.verdict()
        };
        self.theory = summary
            .theory
            .iter()
            .map(|c| (c.verdict, c.value))
            .collect();
    }

    /// Mark this row as a run that could not be set up (a start outside the joint limits, a
    /// demonstration that cannot be generated or fitted): not a controller outcome.
    pub fn set_up_failed(&mut self, error: &impl std::fmt::Display) {
        self.converged = false;
        self.reason = format!("{SET_UP_PREFIX}{error}");
    }

    /// Whether the run could not be set up (its reason starts with `SET_UP_PREFIX`, `set-up: `); such a
    /// row is counted apart from the controllers' outcomes.
    pub fn is_set_up_failure(&self) -> bool {
        self.reason.starts_with(SET_UP_PREFIX)
    }

    /// The controller as the sweep file names it.
    pub fn controller_name(&self) -> &'static str {
        controller_name(self.controller)
    }
}

pub(super) fn controller_name(c: Controller) -> &'static str {
    match c {
        Controller::Switched => "switched",
        Controller::Dmp => "dmp",
        Controller::Ibvs => "ibvs",
    }
}

fn controller_from(name: &str) -> Option<Controller> {
    [Controller::Switched, Controller::Dmp, Controller::Ibvs]
        .into_iter()
        .find(|c| controller_name(*c) == name)
}

/// An output that could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be written or read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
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
    #[error("{file}: {message}")]
    Recording {
        /// The file.
        file: PathBuf,
        /// Why.
        message: String,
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

/// Map a telemetry error on `file`.
pub fn telemetry(
    file: &Path,
) -> impl FnOnce(crate::telemetry::TelemetryError) -> OutputError + use<> {
    let file = file.to_path_buf();
    move |e| OutputError::Recording {
        file,
        message: e.to_string(),
    }
}

fn cell(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v}"))
}

/// Write `runs.csv` and `paths.csv` (and `meta.json`: the base scene, for `sweep-merge`).
pub fn write_rows(
    out: &Path,
    columns: &[String],
    rows: &[Row],
    paths: &[Vec<[f32; 3]>],
) -> Result<(), OutputError> {
    let mut csv = runs_header(columns);
    let mut path_csv = String::from("run,controller,points\n");
    for (row, path) in rows.iter().zip(paths) {
        csv.push_str(&row_line(row));
        path_csv.push_str(&path_line(row, path));
    }
    for (name, text) in [("runs.csv", csv), ("paths.csv", path_csv)] {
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

/// The header of `runs.csv` for the sweep's varied columns: the outcomes, then a
/// `theory_<key>` column per condition of [`CONDITION_KEYS`].
pub fn runs_header(columns: &[String]) -> String {
    format!(
        "run,controller,{}converged,x,rho,e_i,e_p,switches,time_to_converge,stop_reason{}\n",
        columns.iter().map(|c| format!("{c},")).collect::<String>(),
        CONDITION_KEYS
            .iter()
            .map(|k| format!(",theory_{k}"))
            .collect::<String>()
    )
}

/// A `theory_<key>` cell of `runs.csv` read back ([`csv_cell`]'s format); `None` when empty.
fn parse_theory_cell(text: &str) -> Result<Option<(Verdict, Option<f64>)>, String> {
    if text.is_empty() {
        return Ok(None);
    }
    let (verdict, value) = text.split_once(':').unwrap_or((text, ""));
    let verdict = [Verdict::Holds, Verdict::Fails, Verdict::NotApplicable]
        .into_iter()
        .find(|v| v.as_str() == verdict)
        .ok_or_else(|| format!("`{text}` is not a theory verdict"))?;
    let value = match value {
        "" => None,
        v => Some(v.parse().map_err(|_| format!("`{v}` is not a number"))?),
    };
    Ok(Some((verdict, value)))
}

/// A row's line of `runs.csv`.
pub fn row_line(row: &Row) -> String {
    let values: String = row.values.iter().map(|v| format!("{v},")).collect();
    let [x, rho, e_i, e_p] = row.norms.map(cell);
    let theory: String = (0..CONDITION_KEYS.len())
        .map(|k| {
            let cell = row.theory.get(k).map(|(v, n)| csv_cell(*v, *n));
            format!(",{}", cell.unwrap_or_default())
        })
        .collect();
    format!(
        "{},{},{values}{},{x},{rho},{e_i},{e_p},{},{},\"{}\"{theory}\n",
        row.run,
        row.controller_name(),
        row.converged,
        row.switches,
        cell(row.time_to_converge),
        row.reason.replace('"', "'").replace(['\r', '\n'], " ")
    )
}

/// A row's line of `paths.csv`: its camera path.
pub fn path_line(row: &Row, path: &[[f32; 3]]) -> String {
    let points: Vec<String> = path
        .iter()
        .map(|p| format!("{:.4} {:.4} {:.4}", p[0], p[1], p[2]))
        .collect();
    format!(
        "{},{},{}\n",
        row.run,
        row.controller_name(),
        points.join(";")
    )
}

/// The outcomes of `runs.csv` after the varied columns, before the theory's.
const OUTCOME_FIELDS: usize = 8;

/// The fields of `runs.csv` beside the varied columns: run and controller before them, the
/// eight outcomes and the theory's conditions after.
pub const FIXED_FIELDS: usize = 2 + OUTCOME_FIELDS + CONDITION_KEYS.len();

/// How many fields a CSV line has.
pub fn fields_in(line: &str) -> usize {
    fields(line.trim_end_matches('\n')).len()
}

/// Split a CSV line at commas outside double quotes.
fn fields(line: &str) -> Vec<String> {
    let (mut out, mut current, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut current)),
            _ => current.push(c),
        }
    }
    out.push(current);
    out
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
    let mut lines = text.lines();
    let header = fields(lines.next().unwrap_or_default());
    if header.len() < 2 + OUTCOME_FIELDS || header[0] != "run" || header[1] != "controller" {
        return Err(bad(1, "not a sweep's runs.csv header".into()));
    }
    // A `runs.csv` written before the theory's columns has none.
    let theory = header
        .iter()
        .rev()
        .take_while(|h| h.starts_with("theory_"))
        .count();
    if header.len() < 2 + OUTCOME_FIELDS + theory {
        return Err(bad(1, "not a sweep's runs.csv header".into()));
    }
    let columns: Vec<String> = header[2..header.len() - OUTCOME_FIELDS - theory].to_vec();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        rows.push(parse_row(line, header.len(), columns.len()).map_err(|m| bad(i + 2, m))?);
    }
    let paths = read_paths(dir, &rows)?;
    Ok((columns, rows, paths))
}

/// A line of `runs.csv` with `width` fields, `columns` of them varied values.
pub fn parse_row(line: &str, width: usize, columns: usize) -> Result<Row, String> {
    let f = fields(line);
    if f.len() != width {
        return Err(format!("{} fields, the header has {width}", f.len()));
    }
    let number = |s: &str| -> Result<Option<f64>, String> {
        if s.is_empty() {
            return Ok(None);
        }
        s.parse()
            .map(Some)
            .map_err(|_| format!("`{s}` is not a number"))
    };
    let values = f[2..2 + columns]
        .iter()
        .map(|s| number(s)?.ok_or_else(|| "a varied value is empty".to_owned()))
        .collect::<Result<Vec<f64>, _>>()?;
    let rest = &f[2 + columns..];
    Ok(Row {
        run: f[0].parse().map_err(|_| "bad run index".to_owned())?,
        controller: controller_from(&f[1])
            .ok_or_else(|| format!("unknown controller `{}`", f[1]))?,
        values,
        converged: rest[0] == "true",
        norms: [
            number(&rest[1])?,
            number(&rest[2])?,
            number(&rest[3])?,
            number(&rest[4])?,
        ],
        switches: rest[5].parse().map_err(|_| "bad switch count".to_owned())?,
        time_to_converge: number(&rest[6])?,
        reason: rest[7].clone(),
        theory: rest[OUTCOME_FIELDS..]
            .iter()
            .filter_map(|cell| parse_theory_cell(cell).transpose())
            .collect::<Result<_, _>>()?,
    })
}

/// The points of a line of `paths.csv`, checked to belong to `row`.
pub fn parse_path(line: &str, row: &Row) -> Result<Vec<[f32; 3]>, String> {
    let f = fields(line);
    let [run, controller, points] = f.as_slice() else {
        return Err("expected run,controller,points".into());
    };
    if *run != row.run.to_string() || controller != row.controller_name() {
        return Err(format!(
            "run {run} {controller} does not match runs.csv's row"
        ));
    }
    let mut path = Vec::new();
    for point in points.split(';').filter(|p| !p.is_empty()) {
        let xyz: Vec<f32> = point
            .split(' ')
            .map(|v| v.parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("`{point}` is not a point"))?;
        let [x, y, z] = xyz[..] else {
            return Err(format!("`{point}` is not x y z"));
        };
        path.push([x, y, z]);
    }
    Ok(path)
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
    let lines: Vec<&str> = text.lines().skip(1).collect();
    if lines.len() != rows.len() {
        return Err(bad(
            1,
            format!(
                "{} paths for the {} rows of runs.csv",
                lines.len(),
                rows.len()
            ),
        ));
    }
    lines
        .iter()
        .zip(rows)
        .enumerate()
        .map(|(i, (line, row))| parse_path(line, row).map_err(|m| bad(i + 2, m)))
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
