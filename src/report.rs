//! `dmp-ibvs report`: run the paper's three experiments and the baselines, and write a table
//! (Markdown and CSV) with the paper's numbers beside ours, one `.rrd` per run and the paper's
//! figure panels per run (SVG).

mod figures;

use crate::closed_loop::{Controller, SetupError, Simulation, StepRecord};
use crate::scene::{self, FeatureSource, HandoverSpec, SceneError, Search};
use crate::summary::Summary;
use crate::telemetry::{Sinks, Telemetry, TelemetryError};
use crate::theory::{CONDITION_KEYS, csv_cell};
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
    /// `[handover]` reset to its defaults and the detector searching every frame whole: the
    /// paper's pipeline and Algorithm 1 as printed.
    AsPrinted,
    /// The detector's trust gates off (every detection handed on).
    Untrusted,
    /// Both: the trust gates off and Algorithm 1 as printed.
    UntrustedAsPrinted,
}

impl Variant {
    /// Apply the variant to a scene.
    pub fn apply(self, scene: &mut scene::Scene) {
        if matches!(self, Variant::AsPrinted | Variant::UntrustedAsPrinted) {
            scene.handover = HandoverSpec::default();
            // The tracked search is beyond the paper too. (Without the trust gates the
            // as-printed run behind the walls is chaotic, and sub-pixel differences between
            // the two searches' false corners change its outcome: `tests/walls.rs`.)
            scene.vision.search = Search::FullFrame;
        }
        if matches!(self, Variant::Untrusted | Variant::UntrustedAsPrinted) {
            scene.vision.trust.enabled = false;
        }
    }

    /// How the variant reads in a figure title.
    fn title(self) -> &'static str {
        match self {
            Variant::AsScene => "",
            Variant::AsPrinted => ", Algorithm 1 as printed",
            Variant::Untrusted => ", no trust gates",
            Variant::UntrustedAsPrinted => ", no trust gates, Algorithm 1 as printed",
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
/// behind-the-walls scene with and without its hand-over options.
pub const RUNS: [RunSpec; 15] = [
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
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error("{file}: cannot draw the figure: {message}")]
    Figure {
        /// The file.
        file: PathBuf,
        /// Why.
        message: String,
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
        if r.decision.switched {
            self.switches.push(r.t);
        }
        if !r.step.is_multiple_of(FIGURE_STRIDE) {
            return;
        }
        self.t.push(r.t);
        let six = |v: &nalgebra::Vector6<f64>| [v[0], v[1], v[2], v[3], v[4], v[5]];
        self.accel.push(six(&r.accel));
        self.e_p.push(six(&r.e_p));
        let ibvs = r.decision.mode == crate::supervisor::Mode::Ibvs;
        self.e_i.push(r.e_i.filter(|_| ibvs).map(|e| {
            let mut out = [0.0; 8];
            out.copy_from_slice(e.as_slice());
            out
        }));
        self.v_d.push(r.v_d);
        self.v_v.push(r.v_v);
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
    for spec in RUNS {
        let mut scene = scene::load(&scenes.join(spec.scene))?;
        scene.features = spec.features;
        spec.variant.apply(&mut scene);
        let duration = scene.duration;
        let title = format!(
            "{} — controller: {:?}, features: {:?}{}",
            scene.name,
            spec.controller,
            spec.features,
            spec.variant.title()
        );
        let mut sim = Simulation::new(scene)?;
        sim.controller = spec.controller;
        let sinks = Sinks {
            save: recordings.then(|| out.join(format!("{}.rrd", spec.id))),
            ..Sinks::default()
        };
        let mut telemetry = Telemetry::open(spec.id, &sinks)?;
        let mut trace = Trace::default();
        let summary = crate::run::run_observed(
            &mut sim,
            duration,
            &mut telemetry,
            &AtomicBool::new(false),
            &mut |r| trace.record(r),
        )?;
        drop(telemetry);
        let figure = out.join(format!("{}.svg", spec.id));
        figures::draw(&figure, &title, &trace).map_err(|e| ReportError::Figure {
            file: figure.clone(),
            message: e.to_string(),
        })?;
        rows.push(Row {
            converged_at: trace.time_to_converge(sim.scene.limits.converged_pose_error),
            spec,
            summary,
        });
    }
    let markdown = out.join("table.md");
    let text = format!(
        "{}\n{}\n{}",
        table_markdown(&rows),
        noise_markdown(&rows),
        theory_markdown(&rows)
    );
    std::fs::write(&markdown, text).map_err(io(&markdown))?;
    let csv = out.join("table.csv");
    std::fs::write(&csv, table_csv(&rows)).map_err(io(&csv))?;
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

fn status(summary: &Summary) -> String {
    match &summary.stopped {
        Some(_) => "stopped: features not usable".to_owned(),
        None if summary.diverged => "diverged".to_owned(),
        None if summary.nan => "NaN".to_owned(),
        None if summary.converged => "converged".to_owned(),
        None => "did not converge".to_owned(),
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
        "| run | controller | features | switches [s] (paper) | ‖x‖ (paper) | ‖ρ‖ (paper) | ‖e_i‖ (paper) | ‖e_p‖ (paper) | ‖e_p‖ < 0.02 from [s] | RMS ξ̇ last IBVS (lin / ang) | status |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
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
            "| {} | {:?} | {:?} | {} ({}) | {} | {} | {} | {} | {} | {} | {} |",
            row.spec.id,
            row.spec.controller,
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
    let mut out = format!(
        "| run | {} |\n|---|{}\n",
        CONDITION_KEYS.join(" | "),
        "---|".repeat(CONDITION_KEYS.len())
    );
    for row in rows {
        let cells: Vec<&str> = row
            .summary
            .theory
            .iter()
            .map(|c| c.verdict.as_str())
            .collect();
        out.push_str(&format!("| {} | {} |\n", row.spec.id, cells.join(" | ")));
    }
    out
}

/// The same table as CSV (numbers unrounded, empty where absent), with a `theory_<key>`
/// column per condition: `holds:<number>`, `fails:<number>` or `n/a`.
pub fn table_csv(rows: &[Row]) -> String {
    let mut out = String::from(
        "run,controller,features,switches,paper_switches,x,rho,e_i,e_p,paper_x,paper_rho,paper_e_i,paper_e_p,converged_at,accel_rms_linear,accel_rms_angular,status",
    );
    for key in CONDITION_KEYS {
        out.push_str(&format!(",theory_{key}"));
    }
    out.push('\n');
    let cell = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v}"));
    for row in rows {
        let n = &row.summary.final_norms;
        let p = row.spec.paper;
        let table = |k: usize| p.table.map(|t| t[k]);
        out.push_str(&format!(
            "{},{:?},{:?},\"{}\",\"{}\",{},{},{},{},{},{},{},{},{},{},{},{}",
            row.spec.id,
            row.spec.controller,
            row.spec.features,
            switches(&row.summary),
            p.switches,
            n.x,
            cell(n.rho),
            cell(n.e_i),
            n.e_p,
            cell(table(0)),
            cell(table(1)),
            cell(table(2)),
            cell(p.e_p),
            cell(row.converged_at),
            cell(row.summary.last_ibvs_accel_rms.map(|a| a[0])),
            cell(row.summary.last_ibvs_accel_rms.map(|a| a[1])),
            status(&row.summary),
        ));
        for c in &row.summary.theory {
            out.push(',');
            out.push_str(&csv_cell(c.verdict, c.value));
        }
        out.push('\n');
    }
    out
}
