//! What a sweep writes: `runs.csv` (a row per run and controller), `paths.csv` (the camera's
//! path of each), and from those `summary.md`, one success figure per controller and
//! `sweep.rrd`, the camera paths coloured by outcome beside the marker. `sweep-merge` reads the
//! CSVs of several shards back and writes the same outputs.

use super::spec::Sample;
use crate::closed_loop::Controller;
use crate::scene::{self, Scene};
use crate::summary::Summary;
use plotters::prelude::*;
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
}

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
    }

    /// The controller as the sweep file names it.
    pub fn controller_name(&self) -> &'static str {
        controller_name(self.controller)
    }
}

fn controller_name(c: Controller) -> &'static str {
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
    let mut csv = format!(
        "run,controller,{}converged,x,rho,e_i,e_p,switches,time_to_converge,stop_reason\n",
        columns.iter().map(|c| format!("{c},")).collect::<String>()
    );
    let mut path_csv = String::from("run,controller,points\n");
    for (row, path) in rows.iter().zip(paths) {
        let values: String = row.values.iter().map(|v| format!("{v},")).collect();
        let [x, rho, e_i, e_p] = row.norms.map(cell);
        csv.push_str(&format!(
            "{},{},{values}{},{x},{rho},{e_i},{e_p},{},{},\"{}\"\n",
            row.run,
            row.controller_name(),
            row.converged,
            row.switches,
            cell(row.time_to_converge),
            row.reason.replace('"', "'").replace(['\r', '\n'], " ")
        ));
        let points: Vec<String> = path
            .iter()
            .map(|p| format!("{:.4} {:.4} {:.4}", p[0], p[1], p[2]))
            .collect();
        path_csv.push_str(&format!(
            "{},{},{}\n",
            row.run,
            row.controller_name(),
            points.join(";")
        ));
    }
    for (name, text) in [("runs.csv", csv), ("paths.csv", path_csv)] {
        let file = out.join(name);
        std::fs::write(&file, text).map_err(io(&file))?;
    }
    Ok(())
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
    let fixed = 9;
    if header.len() < fixed + 1 || header[0] != "run" || header[1] != "controller" {
        return Err(bad(1, "not a sweep's runs.csv header".into()));
    }
    let columns: Vec<String> = header[2..header.len() - 8].to_vec();
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let f = fields(line);
        let n = i + 2;
        if f.len() != header.len() {
            return Err(bad(
                n,
                format!("{} fields, the header has {}", f.len(), header.len()),
            ));
        }
        let number = |s: &str| -> Result<Option<f64>, OutputError> {
            if s.is_empty() {
                return Ok(None);
            }
            s.parse()
                .map(Some)
                .map_err(|_| bad(n, format!("`{s}` is not a number")))
        };
        let c = columns.len();
        let values = f[2..2 + c]
            .iter()
            .map(|s| number(s)?.ok_or_else(|| bad(n, "a varied value is empty".into())))
            .collect::<Result<Vec<f64>, _>>()?;
        let rest = &f[2 + c..];
        rows.push(Row {
            run: f[0].parse().map_err(|_| bad(n, "bad run index".into()))?,
            controller: controller_from(&f[1])
                .ok_or_else(|| bad(n, format!("unknown controller `{}`", f[1])))?,
            values,
            converged: rest[0] == "true",
            norms: [
                number(&rest[1])?,
                number(&rest[2])?,
                number(&rest[3])?,
                number(&rest[4])?,
            ],
            switches: rest[5]
                .parse()
                .map_err(|_| bad(n, "bad switch count".into()))?,
            time_to_converge: number(&rest[6])?,
            reason: rest[7].clone(),
        });
    }
    let paths = read_paths(dir, &rows)?;
    Ok((columns, rows, paths))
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
    let mut paths = Vec::with_capacity(rows.len());
    for (i, (line, row)) in lines.iter().zip(rows).enumerate() {
        let n = i + 2;
        let f = fields(line);
        let [run, controller, points] = f.as_slice() else {
            return Err(bad(n, "expected run,controller,points".into()));
        };
        if *run != row.run.to_string() || controller != row.controller_name() {
            return Err(bad(
                n,
                format!("run {run} {controller} does not match runs.csv's row"),
            ));
        }
        let mut path = Vec::new();
        for point in points.split(';').filter(|p| !p.is_empty()) {
            let xyz: Vec<f32> = point
                .split(' ')
                .map(|v| v.parse::<f32>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(n, format!("`{point}` is not a point")))?;
            let [x, y, z] = xyz[..] else {
                return Err(bad(n, format!("`{point}` is not x y z")));
            };
            path.push([x, y, z]);
        }
        paths.push(path);
    }
    Ok(paths)
}

/// 95 % Wilson score interval of `k` successes in `n`.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.96);
    let p = k / n;
    let denominator = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denominator;
    let half = z / denominator * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let index = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted.get(index).copied()
}

/// The kind of a stop reason, for counting: the text before any parenthesis, without its
/// numbers (`final ‖e_p‖ > limits.converged_pose_error`).
fn reason_kind(reason: &str) -> String {
    let text = reason.split('(').next().unwrap_or(reason);
    let words: Vec<&str> = text
        .split_whitespace()
        .filter(|w| w.trim_end_matches([',', ';', 's']).parse::<f64>().is_err())
        .collect();
    words.join(" ").replace(" = ", " ").replace(" =", "")
}

/// `summary.md`: per controller, the success rate with its 95 % Wilson interval, the median and
/// 90th percentile of the time to converge, switch-count quantiles, and the stop reasons.
pub fn summary_markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| controller | runs | converged | success rate (95 % Wilson) | time to converge median / p90 [s] | switches min / median / p90 / max |\n|---|---|---|---|---|---|\n",
    );
    let mut reasons = String::new();
    for controller in [Controller::Switched, Controller::Dmp, Controller::Ibvs] {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.controller == controller).collect();
        if mine.is_empty() {
            continue;
        }
        let n = mine.len();
        let k = mine.iter().filter(|r| r.converged).count();
        let (low, high) = wilson(k, n);
        let mut times: Vec<f64> = mine.iter().filter_map(|r| r.time_to_converge).collect();
        times.sort_by(f64::total_cmp);
        let mut switches: Vec<f64> = mine.iter().map(|r| r.switches as f64).collect();
        switches.sort_by(f64::total_cmp);
        let show = |v: Option<f64>| v.map_or_else(|| "—".to_owned(), |v| format!("{v:.2}"));
        let count = |v: Option<f64>| v.map_or_else(|| "—".to_owned(), |v| format!("{v:.0}"));
        out.push_str(&format!(
            "| {} | {n} | {k} | {:.1} % [{:.1}, {:.1}] | {} / {} | {} / {} / {} / {} |\n",
            controller_name(controller),
            100.0 * k as f64 / n as f64,
            100.0 * low,
            100.0 * high,
            show(quantile(&times, 0.5)),
            show(quantile(&times, 0.9)),
            count(quantile(&switches, 0.0)),
            count(quantile(&switches, 0.5)),
            count(quantile(&switches, 0.9)),
            count(quantile(&switches, 1.0)),
        ));
        let mut kinds: Vec<(String, usize)> = Vec::new();
        for r in mine.iter().filter(|r| !r.converged) {
            let kind = reason_kind(&r.reason);
            match kinds.iter_mut().find(|(k, _)| *k == kind) {
                Some((_, c)) => *c += 1,
                None => kinds.push((kind, 1)),
            }
        }
        for (kind, c) in kinds {
            reasons.push_str(&format!(
                "- {}: {c} × {kind}\n",
                controller_name(controller)
            ));
        }
    }
    if !reasons.is_empty() {
        out.push_str("\nRuns that did not converge, by reason:\n\n");
        out.push_str(&reasons);
    }
    out
}

/// The two columns that vary most (largest spread relative to their mean magnitude), if any.
fn most_varied(columns: &[String], rows: &[Row]) -> Vec<usize> {
    let mut spread: Vec<(usize, f64)> = (0..columns.len())
        .map(|c| {
            let v: Vec<f64> = rows.iter().map(|r| r.values[c]).collect();
            let n = v.len().max(1) as f64;
            let mean = v.iter().sum::<f64>() / n;
            let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
            let scale = v.iter().map(|x| x.abs()).sum::<f64>() / n;
            (c, std / scale.max(1e-12))
        })
        .collect();
    spread.sort_by(|a, b| b.1.total_cmp(&a.1));
    spread.into_iter().take(2).map(|(c, _)| c).collect()
}

/// One SVG per controller: each run a dot over the two most varied dimensions (the run index
/// when only one varies), green when it converged, red when not.
fn figures(out: &Path, columns: &[String], rows: &[Row]) -> Result<(), OutputError> {
    let dims = most_varied(columns, rows);
    let axis = |r: &Row, k: usize| dims.get(k).map_or(r.run as f64, |&c| r.values[c]);
    let name = |k: usize| dims.get(k).map_or("run", |&c| columns[c].as_str());
    for controller in [Controller::Switched, Controller::Dmp, Controller::Ibvs] {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.controller == controller).collect();
        if mine.is_empty() || dims.is_empty() {
            continue;
        }
        let file = out.join(format!("success_{}.svg", controller_name(controller)));
        let bounds = |k: usize| {
            let v: Vec<f64> = mine.iter().map(|r| axis(r, k)).collect();
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                });
            let pad = ((hi - lo) * 0.05).max(1e-6);
            (lo - pad)..(hi + pad)
        };
        let draw = || -> Result<(), Box<dyn std::error::Error>> {
            let root = SVGBackend::new(&file, (640, 480)).into_drawing_area();
            root.fill(&WHITE)?;
            let k = mine.iter().filter(|r| r.converged).count();
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    format!(
                        "{}: {k} of {} converged (green)",
                        controller_name(controller),
                        mine.len()
                    ),
                    ("sans-serif", 18),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(bounds(0), bounds(1))?;
            chart
                .configure_mesh()
                .x_desc(name(0))
                .y_desc(name(1))
                .draw()?;
            chart.draw_series(mine.iter().map(|r| {
                let colour = if r.converged {
                    RGBColor(30, 160, 60)
                } else {
                    RGBColor(220, 40, 40)
                };
                Circle::new((axis(r, 0), axis(r, 1)), 4, colour.filled())
            }))?;
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| OutputError::Recording {
            file: file.clone(),
            message: e.to_string(),
        })?;
    }
    Ok(())
}

/// `sweep.rrd`: every run's camera path as a 3D line, green when it converged, red when not,
/// beside the marker and the goal camera: the region of attraction, to look at.
fn recording(
    out: &Path,
    base: &Scene,
    rows: &[Row],
    paths: &[Vec<[f32; 3]>],
) -> Result<(), OutputError> {
    let file = out.join("sweep.rrd");
    let fail = |e: rerun::RecordingStreamError| OutputError::Recording {
        file: file.clone(),
        message: e.to_string(),
    };
    let rec = rerun::RecordingStreamBuilder::new("dmp-ibvs sweep")
        .save(&file)
        .map_err(fail)?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
        .map_err(fail)?;
    let marker = crate::camera::Marker::from(&base.marker);
    let corners: Vec<[f32; 3]> = marker
        .corners_in_world()
        .iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    let mut outline = corners.clone();
    outline.push(corners[0]);
    rec.log_static("world/marker", &rerun::LineStrips3D::new([outline]))
        .map_err(fail)?;
    for (row, path) in rows.iter().zip(paths) {
        let colour = if row.converged {
            [30, 160, 60]
        } else {
            [220, 40, 40]
        };
        let entity = format!("world/runs/{}/run{}", row.controller_name(), row.run);
        rec.log_static(
            entity,
            &rerun::LineStrips3D::new([path.clone()])
                .with_colors([colour])
                .with_labels([format!("run {}: {}", row.run, row.reason)]),
        )
        .map_err(fail)?;
    }
    rec.log_static(
        "summary",
        &rerun::TextDocument::from_markdown(summary_markdown(rows)),
    )
    .map_err(fail)?;
    rec.flush_blocking().map_err(|e| OutputError::Recording {
        file: file.clone(),
        message: e.to_string(),
    })?;
    Ok(())
}

/// Write `summary.md`, the figures and `sweep.rrd` from the folder's `runs.csv` and `paths.csv`.
pub fn finish(out: &Path, base: &Scene) -> Result<(), OutputError> {
    let (columns, rows, paths) = read_rows(out)?;
    let file = out.join("summary.md");
    std::fs::write(&file, summary_markdown(&rows)).map_err(io(&file))?;
    figures(out, &columns, &rows)?;
    recording(out, base, &rows, &paths)
}

/// The file naming the sweep's base scene, for `sweep-merge`.
const BASE_SCENE: &str = "scene.txt";

/// Remember the sweep's base scene in `out`.
pub fn write_base_scene(out: &Path, scene: &Path) -> Result<(), OutputError> {
    let file = out.join(BASE_SCENE);
    let absolute = std::fs::canonicalize(scene).map_err(io(scene))?;
    std::fs::write(&file, absolute.display().to_string()).map_err(io(&file))
}

/// `sweep-merge`: concatenate the shards' rows (in run order) into `out` and write the same
/// outputs as an unsharded sweep.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Vec<Row>, OutputError> {
    let Some(first) = dirs.first() else {
        return Ok(Vec::new());
    };
    let file = first.join(BASE_SCENE);
    let base = PathBuf::from(std::fs::read_to_string(&file).map_err(io(&file))?.trim());
    let mut all: Vec<(Row, Vec<[f32; 3]>)> = Vec::new();
    let mut header: Option<Vec<String>> = None;
    for dir in dirs {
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
