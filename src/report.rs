//! `dmp-ibvs report`: run the paper's three experiments and the baselines, and write a table
//! (Markdown and CSV) with the paper's numbers beside ours, one `.rrd` per run and the paper's
//! figure panels per run (SVG).

mod figures;

use crate::closed_loop::{SetupError, StepRecord};
use crate::run::{Run, Tap};
use crate::scene::{self, FeatureSource, SceneError, Search};
use crate::summary::{Outcome, Summary};
use crate::telemetry::{Sinks, Telemetry, TelemetryError};
use crate::theory::{Cell, ConditionKey};
use dmp_ibvs_control::controller::Controller;
use dmp_ibvs_control::dmp::DmpResume;
use dmp_ibvs_control::handover::HandoverSpec;
use dmp_ibvs_control::servo::ServoLaw;
use dmp_ibvs_control::supervisor::Mode;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// What the paper reports for a run.
#[derive(Debug, Clone, Copy)]
pub struct Paper {
    /// Switch instants, as printed.
    pub switches: &'static str,
    /// ‖x‖, ‖ρ‖, ‖e_i‖ of Table I.
    pub table: Option<[f64; 3]>,
    /// Final ‖e_p‖.
    pub e_p: Option<f64>,
}

/// One run of the report.
#[derive(Debug, Clone, Copy)]
pub struct RunSpec {
    /// Short id, used for file names.
    pub id: &'static str,
    /// Scene file name in the scenes folder.
    pub scene: &'static str,
    /// Controller.
    pub controller: Controller,
    /// Feature source.
    pub features: FeatureSource,
    /// The paper's numbers for it.
    pub paper: Paper,
    /// The scene as it is, or with some of what goes beyond the paper turned off.
    pub variant: Variant,
}

/// What a report run changes in its scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The scene as written.
    AsScene,
    /// `[handover]` reset to its defaults, the DMP resumed as printed (`dmp.resume`) and the
    /// detector searching every frame whole: the paper's pipeline and Algorithm 1 as printed.
    AsPrinted,
    /// The detector's trust gates off (every detection handed on).
    Untrusted,
    /// Both: the trust gates off and Algorithm 1 as printed.
    UntrustedAsPrinted,
    /// Another visual-servo law than the paper's IBVS (`servo.law`).
    Servo(ServoLaw),
}

impl Variant {
    /// Apply the variant to a scene.
    pub fn apply(self, scene: &mut scene::Scene) {
        if matches!(self, Variant::AsPrinted | Variant::UntrustedAsPrinted) {
            scene.handover = HandoverSpec::default();
            scene.dmp.resume = DmpResume::AsPrinted;
            // The tracked search is beyond the paper too. (Without the trust gates the
            // as-printed run behind the walls is chaotic, and sub-pixel differences between
            // the two searches' false corners change its outcome: `tests/walls.rs`.)
            scene.vision.search = Search::FullFrame;
        }
        if matches!(self, Variant::Untrusted | Variant::UntrustedAsPrinted) {
            scene.vision.trust.enabled = false;
        }
        if let Variant::Servo(law) = self {
            scene.servo.law = law;
        }
    }

    /// How the variant reads in a figure title.
    fn title(self) -> &'static str {
        match self {
            Variant::AsScene => "",
            Variant::AsPrinted => ", Algorithm 1 as printed",
            Variant::Untrusted => ", no trust gates",
            Variant::UntrustedAsPrinted => ", no trust gates, Algorithm 1 as printed",
            Variant::Servo(ServoLaw::Ibvs) => "",
            Variant::Servo(ServoLaw::Pbvs) => ", PBVS",
            Variant::Servo(ServoLaw::TwoHalfD) => ", 2½D",
        }
    }
}

const NOTHING: Paper = Paper {
    switches: "—",
    table: None,
    e_p: None,
};

/// The runs: each experiment with the switched system and detected features (as the paper),
/// its baselines, the switched system again with the analytic projection, and the
/// behind-the-walls scene with and without its hand-over options, and Experiment 1 with the
/// other servo laws, switched and alone.
pub const RUNS: [RunSpec; 19] = [
    RunSpec {
        id: "exp1",
        scene: "exp1.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: Paper {
            switches: "16.4",
            table: Some([0.0660, 0.0240, 0.0239]),
            e_p: Some(0.0658),
        },
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp1_dmp",
        scene: "exp1.toml",
        controller: Controller::Dmp,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp1_ibvs",
        scene: "exp1.toml",
        controller: Controller::Ibvs,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp1_pbvs",
        scene: "exp1.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::Servo(ServoLaw::Pbvs),
    },
    RunSpec {
        id: "exp1_pbvs_alone",
        scene: "exp1.toml",
        controller: Controller::Ibvs,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::Servo(ServoLaw::Pbvs),
    },
    RunSpec {
        id: "exp1_2halfd",
        scene: "exp1.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::Servo(ServoLaw::TwoHalfD),
    },
    RunSpec {
        id: "exp1_2halfd_alone",
        scene: "exp1.toml",
        controller: Controller::Ibvs,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::Servo(ServoLaw::TwoHalfD),
    },
    RunSpec {
        id: "exp2",
        scene: "exp2.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: Paper {
            switches: "15.56, 16.44, 19.12, 21.48, 57.08",
            table: Some([0.0089, 0.0078, 0.0078]),
            e_p: Some(0.0082),
        },
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp2_dmp",
        scene: "exp2.toml",
        controller: Controller::Dmp,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp3",
        scene: "exp3.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: Paper {
            switches: "9.40",
            table: None,
            e_p: Some(0.0092),
        },
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp3_dmp",
        scene: "exp3.toml",
        controller: Controller::Dmp,
        features: FeatureSource::Detected,
        paper: Paper {
            switches: "—",
            table: None,
            e_p: Some(0.1105),
        },
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp1_projected",
        scene: "exp1.toml",
        controller: Controller::Switched,
        features: FeatureSource::Projected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp2_projected",
        scene: "exp2.toml",
        controller: Controller::Switched,
        features: FeatureSource::Projected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp3_projected",
        scene: "exp3.toml",
        controller: Controller::Switched,
        features: FeatureSource::Projected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp3_walls",
        scene: "exp3_walls.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
    RunSpec {
        id: "exp3_walls_as_printed",
        scene: "exp3_walls.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::AsPrinted,
    },
    RunSpec {
        id: "exp3_walls_untrusted",
        scene: "exp3_walls.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::Untrusted,
    },
    RunSpec {
        id: "exp3_walls_untrusted_as_printed",
        scene: "exp3_walls.toml",
        controller: Controller::Switched,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::UntrustedAsPrinted,
    },
    RunSpec {
        id: "exp3_walls_dmp",
        scene: "exp3_walls.toml",
        controller: Controller::Dmp,
        features: FeatureSource::Detected,
        paper: NOTHING,
        variant: Variant::AsScene,
    },
];

/// The runs whose camera paths `exp1_laws_paths.svg` draws side by side, with their law.
const PATHS: [(&str, &str); 3] = [
    ("exp1", "IBVS (the paper)"),
    ("exp1_pbvs", "PBVS"),
    ("exp1_2halfd", "2½D"),
];

/// The report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A scene cannot be simulated.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// Telemetry failed.
    #[error(transparent)]
    Telemetry(#[from] TelemetryError),
    /// The run failed.
    #[error(transparent)]
    Run(#[from] crate::run::RunError),
    /// An output file could not be written.
    #[error("{file}: cannot write it")]
    Io {
        /// The file.
        file: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The table's CSV could not be written.
    #[error("{file}: cannot write it")]
    Csv {
        /// The file.
        file: PathBuf,
        /// The error.
        #[source]
        source: csv::Error,
    },
    /// A figure could not be drawn.
    #[error("{file}: cannot draw the figure")]
    Figure {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// The time series a figure needs, one entry per control step.
#[derive(Debug, Default)]
pub struct Trace {
    t: Vec<f64>,
    accel: Vec<[f64; 6]>,
    e_p: Vec<[f64; 6]>,
    e_i: Vec<Option<[f64; 8]>>,
    v_d: Vec<Option<f64>>,
    v_v: Vec<Option<f64>>,
    switches: Vec<f64>,
}

/// Steps kept for the figures: one in this many (keeps the SVGs small; 30 Hz at 120 Hz control).
const FIGURE_STRIDE: u64 = 4;

impl Trace {
    fn record(&mut self, r: &StepRecord) {
        let c = &r.control;
        if c.switch.is_some() {
            self.switches.push(r.t);
        }
        if !r.step.is_multiple_of(FIGURE_STRIDE) {
            return;
        }
        self.t.push(r.t);
        let six = |v: &nalgebra::Vector6<f64>| [v[0], v[1], v[2], v[3], v[4], v[5]];
        self.accel.push(six(&c.accel));
        self.e_p.push(six(&c.e_p));
        let ibvs = c.mode == Mode::Ibvs;
        self.e_i.push(c.e_i.filter(|_| ibvs).map(|e| {
            let mut out = [0.0; 8];
            out.copy_from_slice(e.as_slice());
            out
        }));
        self.v_d.push(c.v_d);
        self.v_v.push(c.v_v);
    }

    /// First time after which ‖e_p‖ stays below `tolerance` to the end (at the figures' sampling).
    pub fn time_to_converge(&self, tolerance: f64) -> Option<f64> {
        let norm = |e: &[f64; 6]| e.iter().map(|v| v * v).sum::<f64>().sqrt();
        let last_above = self.e_p.iter().rposition(|e| norm(e) >= tolerance);
        match last_above {
            None => self.t.first().copied(),
            Some(k) if k + 1 < self.t.len() => Some(self.t[k + 1]),
            Some(_) => None,
        }
    }
}

/// One row of the table.
#[derive(Debug)]
pub struct Row {
    /// Which run.
    pub spec: RunSpec,
    /// The servo law it ran (none for the DMP alone).
    pub law: Option<ServoLaw>,
    /// Its summary.
    pub summary: Summary,
    /// When ‖e_p‖ settled below the scene's `limits.converged_pose_error`.
    pub converged_at: Option<f64>,
}

/// Run every report run with scenes from `scenes`, writing into `out` (recordings only when
/// `recordings` is set). Returns the rows in [`RUNS`] order.
pub fn make(scenes: &Path, out: &Path, recordings: bool) -> Result<Vec<Row>, ReportError> {
    let io = |file: &Path| {
        let file = file.to_path_buf();
        move |source| ReportError::Io { file, source }
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut rows = Vec::new();
    let mut paths = Vec::new();
    for spec in RUNS {
        let mut scene = scene::load(&scenes.join(spec.scene))?;
        scene.features = spec.features;
        spec.variant.apply(&mut scene);
        let duration = scene.duration;
        let title = format!(
            "{} — controller: {}, features: {}{}",
            scene.name,
            spec.controller,
            spec.features,
            spec.variant.title()
        );
        let tolerance = scene.limits.converged_pose_error;
        let law = (spec.controller != Controller::Dmp).then_some(scene.servo.law);
        let run = Run::new(scene, spec.controller)?;
        let mut trace = Trace::default();
        let mut record = |r: &StepRecord| trace.record(r);
        let summary = if recordings {
            let sinks = Sinks {
                save: Some(out.join(format!("{}.rrd", spec.id))),
                ..Sinks::default()
            };
            let mut telemetry = Telemetry::open(spec.id, &sinks)?;
            let taps: &mut [&mut dyn Tap] = &mut [&mut telemetry, &mut record];
            run.run(duration, &AtomicBool::new(false), taps)?.summary
        } else {
            run.run(duration, &AtomicBool::new(false), &mut [&mut record])?
                .summary
        };
        let figure = out.join(format!("{}.svg", spec.id));
        figures::draw(&figure, &title, &trace).map_err(|source| ReportError::Figure {
            file: figure.clone(),
            source,
        })?;
        let converged_at = trace.time_to_converge(tolerance);
        if let Some(&(_, law)) = PATHS.iter().find(|(id, _)| *id == spec.id) {
            paths.push((law, trace));
        }
        rows.push(Row {
            converged_at,
            spec,
            law,
            summary,
        });
    }
    let figure = out.join("exp1_laws_paths.svg");
    let runs: Vec<(&str, &Trace)> = paths.iter().map(|(law, trace)| (*law, trace)).collect();
    let title =
        "Experiment 1: the camera's path with each servo law (dots: the switches; cross: c*)";
    figures::draw_paths(&figure, title, &runs).map_err(|source| ReportError::Figure {
        file: figure.clone(),
        source,
    })?;
    let markdown = out.join("table.md");
    let text = format!(
        "{}\n{}\n{}",
        table_markdown(&rows),
        noise_markdown(&rows),
        theory_markdown(&rows)
    );
    std::fs::write(&markdown, text).map_err(io(&markdown))?;
    let csv = out.join("table.csv");
    write_table_csv(&csv, &rows).map_err(|source| ReportError::Csv { file: csv, source })?;
    Ok(rows)
}

fn number(v: Option<f64>) -> String {
    match v {
        Some(v) if v != 0.0 && v.abs() < 1e-3 => format!("{v:.2e}"),
        Some(v) => format!("{v:.4}"),
        None => "—".to_owned(),
    }
}

fn switches(summary: &Summary) -> String {
    if summary.switches.is_empty() {
        return "—".to_owned();
    }
    summary
        .switches
        .iter()
        .map(|s| format!("{:.2}", s.t))
        .collect::<Vec<_>>()
        .join(", ")
}

fn status(summary: &Summary) -> &'static str {
    match summary.outcome {
        Outcome::Halted { .. } => "stopped: features not usable",
        Outcome::Diverged { .. } => "diverged",
        Outcome::NonFinite => "NaN",
        Outcome::Converged { .. } => "converged",
        Outcome::Far { .. } => "did not converge",
    }
}

/// RMS of ξ̇ over the last IBVS interval, `linear / angular`.
fn accel_rms(summary: &Summary) -> String {
    summary.last_ibvs_accel_rms.map_or_else(
        || "—".to_owned(),
        |[linear, angular]| format!("{linear:.4} / {angular:.4}"),
    )
}

/// The cells `linear d / p | ratio | angular d / p | ratio` of RMS ξ̇ with detected (`d`) and
/// projected (`p`) features.
pub fn noise_cells(d: [f64; 2], p: [f64; 2]) -> String {
    format!(
        "{:.4} / {:.4} | {:.1}× | {:.4} / {:.4} | {:.1}×",
        d[0],
        p[0],
        d[0] / p[0],
        d[1],
        p[1],
        d[1] / p[1]
    )
}

/// How much detector noise reaches the command: each experiment's RMS ξ̇ over its last IBVS
/// interval with detected features over the same with projected ones.
pub fn noise_markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| experiment | RMS ξ̇ linear, detected / projected | ratio | RMS ξ̇ angular, detected / projected | ratio |\n|---|---|---|---|---|\n",
    );
    let find = |id: &str| rows.iter().find(|r| r.spec.id == id);
    for (detected, projected) in [
        ("exp1", "exp1_projected"),
        ("exp2", "exp2_projected"),
        ("exp3", "exp3_projected"),
    ] {
        let (Some(d), Some(p)) = (find(detected), find(projected)) else {
            continue;
        };
        let (Some(d), Some(p)) = (d.summary.last_ibvs_accel_rms, p.summary.last_ibvs_accel_rms)
        else {
            continue;
        };
        out.push_str(&format!("| {detected} | {} |\n", noise_cells(d, p)));
    }
    out
}

/// The Markdown table: ours, with the paper's number in parentheses where it reports one.
pub fn table_markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| run | controller | law | features | switches [s] (paper) | ‖x‖ (paper) | ‖ρ‖ (paper) | ‖e_i‖ (paper) | ‖e_p‖ (paper) | ‖e_p‖ < 0.02 from [s] | RMS ξ̇ last IBVS (lin / ang) | status |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for row in rows {
        let n = &row.summary.final_norms;
        let p = row.spec.paper;
        let pair = |ours: Option<f64>, paper: Option<f64>| match paper {
            Some(paper) => format!("{} ({paper:.4})", number(ours)),
            None => number(ours),
        };
        let table = |k: usize| p.table.map(|t| t[k]);
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} | {} |",
            row.spec.id,
            row.spec.controller,
            row.law
                .map_or_else(|| "—".to_owned(), |law| law.to_string()),
            row.spec.features,
            switches(&row.summary),
            p.switches,
            pair(Some(n.x), table(0)),
            pair(n.rho, table(1)),
            pair(n.e_i, table(2)),
            pair(Some(n.e_p), p.e_p),
            row.converged_at
                .map_or_else(|| "—".to_owned(), |t| format!("{t:.2}")),
            accel_rms(&row.summary),
            status(&row.summary),
        ));
        out.push('\n');
    }
    out
}

/// Each run's verdict on each condition of the paper's theorems (the numbers are in
/// `table.csv` and in each run's summary).
pub fn theory_markdown(rows: &[Row]) -> String {
    let keys: Vec<&str> = ConditionKey::all().map(<&str>::from).collect();
    let mut out = format!(
        "| run | {} |\n|---|{}\n",
        keys.join(" | "),
        "---|".repeat(keys.len())
    );
    for row in rows {
        let cells: Vec<&str> = row
            .summary
            .theory
            .iter()
            .map(|c| c.verdict.into())
            .collect();
        out.push_str(&format!("| {} | {} |\n", row.spec.id, cells.join(" | ")));
    }
    out
}

/// One row of `table.csv`: the numbers unrounded, empty where absent.
#[derive(serde::Serialize)]
struct CsvRow<'a> {
    run: &'a str,
    controller: Controller,
    law: Option<ServoLaw>,
    features: FeatureSource,
    switches: String,
    paper_switches: &'a str,
    x: f64,
    rho: Option<f64>,
    e_i: Option<f64>,
    e_p: f64,
    paper_x: Option<f64>,
    paper_rho: Option<f64>,
    paper_e_i: Option<f64>,
    paper_e_p: Option<f64>,
    converged_at: Option<f64>,
    accel_rms_linear: Option<f64>,
    accel_rms_angular: Option<f64>,
    status: &'a str,
}

/// The names of [`CsvRow`]'s fields, in order (the header of `table.csv` before the theory's
/// columns).
const CSV_COLUMNS: [&str; 18] = [
    "run",
    "controller",
    "law",
    "features",
    "switches",
    "paper_switches",
    "x",
    "rho",
    "e_i",
    "e_p",
    "paper_x",
    "paper_rho",
    "paper_e_i",
    "paper_e_p",
    "converged_at",
    "accel_rms_linear",
    "accel_rms_angular",
    "status",
];

/// The same table as CSV (numbers unrounded, empty where absent), with a `theory_<key>`
/// column per condition: `holds:<number>`, `fails:<number>` or `n/a`.
pub fn table_csv(rows: &[Row]) -> Result<String, csv::Error> {
    let mut writer = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    let header = CSV_COLUMNS
        .iter()
        .map(|c| (*c).to_owned())
        .chain(ConditionKey::all().map(|k| format!("theory_{k}")));
    writer.write_record(header)?;
    for row in rows {
        let n = &row.summary.final_norms;
        let p = row.spec.paper;
        let table = |k: usize| p.table.map(|t| t[k]);
        let rms = row.summary.last_ibvs_accel_rms;
        let fixed = CsvRow {
            run: row.spec.id,
            controller: row.spec.controller,
            law: row.law,
            features: row.spec.features,
            switches: switches(&row.summary),
            paper_switches: p.switches,
            x: n.x,
            rho: n.rho,
            e_i: n.e_i,
            e_p: n.e_p,
            paper_x: table(0),
            paper_rho: table(1),
            paper_e_i: table(2),
            paper_e_p: p.e_p,
            converged_at: row.converged_at,
            accel_rms_linear: rms.map(|a| a[0]),
            accel_rms_angular: rms.map(|a| a[1]),
            status: status(&row.summary),
        };
        let theory: Vec<Cell> = row.summary.theory.iter().map(|c| c.cell()).collect();
        writer.serialize((fixed, theory))?;
    }
    let bytes = writer.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Write `table.csv`.
fn write_table_csv(file: &Path, rows: &[Row]) -> Result<(), csv::Error> {
    let text = table_csv(rows)?;
    std::fs::write(file, text).map_err(csv::Error::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table's first columns are [`CsvRow`]'s fields, as serde writes them.
    #[test]
    fn the_csv_columns_are_the_fields_serde_writes() {
        let row = CsvRow {
            run: "exp1",
            controller: Controller::Switched,
            law: Some(ServoLaw::Ibvs),
            features: FeatureSource::Detected,
            switches: "14.90".to_owned(),
            paper_switches: "16.4",
            x: 0.0,
            rho: None,
            e_i: None,
            e_p: 0.0,
            paper_x: None,
            paper_rho: None,
            paper_e_i: None,
            paper_e_p: None,
            converged_at: None,
            accel_rms_linear: None,
            accel_rms_angular: None,
            status: "converged",
        };
        let mut writer = csv::Writer::from_writer(Vec::new());
        writer.serialize(row).expect("serialised");
        let text = String::from_utf8(writer.into_inner().expect("flushed")).expect("UTF-8");
        assert_eq!(text.lines().next(), Some(CSV_COLUMNS.join(",").as_str()));
    }
}
