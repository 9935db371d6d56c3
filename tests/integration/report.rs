//! `dmp-ibvs report`: every run, a table with the paper's numbers beside ours, figures and
//! recordings.

use dmp_ibvs::report::{self, RUNS};
use dmp_ibvs::summary::{Stop, Summary};
use dmp_ibvs_control::supervisor::Mode;
use std::path::Path;

/// An SVG polyline: stroke colour, width and points.
type Polyline = (String, u32, Vec<(f64, f64)>);

/// The polylines of an SVG.
fn polylines(svg: &str) -> Vec<Polyline> {
    svg.split("<polyline ")
        .skip(1)
        .filter_map(|element| {
            let attribute = |name: &str| {
                let start = element.find(&format!("{name}=\""))? + name.len() + 2;
                let end = element[start..].find('"')? + start;
                Some(element[start..end].to_owned())
            };
            let points = attribute("points")?
                .split_whitespace()
                .filter_map(|p| {
                    let (x, y) = p.split_once(',')?;
                    Some((x.parse().ok()?, y.parse().ok()?))
                })
                .collect();
            Some((
                attribute("stroke")?,
                attribute("stroke-width")?.parse().ok()?,
                points,
            ))
        })
        .collect()
}

/// The figure draws this run: its four panels, a grey marker per switch in each of the three
/// time-series panels, and the data series (6 accelerations, 6 pose errors, 2 Lyapunov
/// functions, and e_i's 8 coordinates when IBVS ran), each a curve whose time runs forward.
fn assert_figure_draws_the_run(svg: &str, summary: &Summary, id: &str) {
    for caption in [
        "(a) camera acceleration",
        "(b) pose error e_p",
        "(c) ",
        "(d) V_σ",
    ] {
        assert!(svg.contains(caption), "{id}: no panel {caption}");
    }
    let lines = polylines(svg);
    let markers = lines
        .iter()
        .filter(|(stroke, _, points)| {
            stroke == "#787878" && points.len() == 2 && points[0].0 == points[1].0
        })
        .count();
    assert_eq!(markers, 3 * summary.switches.len(), "{id}: switch markers");
    let curves: Vec<_> = lines
        .iter()
        .filter(|(_, width, points)| *width == 2 && points.len() >= 3)
        .collect();
    // A run stopped at its first step (IBVS alone without the marker) has no curve to draw.
    let ibvs_ran = summary.intervals.iter().any(|i| i.mode == Mode::Ibvs);
    let series = match summary.steps {
        0..3 => 0,
        _ => 6 + 6 + if ibvs_ran { 8 } else { 0 },
    };
    assert!(
        curves.len() >= series,
        "{id}: {} curves, {series} series at least",
        curves.len()
    );
    for (_, _, points) in curves {
        assert!(
            points.windows(2).all(|w| w[1].0 >= w[0].0),
            "{id}: a curve runs back in time"
        );
    }
}

#[test]
fn the_report_writes_a_row_a_figure_and_a_recording_per_run() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path();
    let rows = report::make(Path::new("scenes"), out, true).expect("report");
    assert_eq!(rows.len(), RUNS.len());
    let markdown = std::fs::read_to_string(out.join("table.md")).expect("table.md");
    let csv = std::fs::read_to_string(out.join("table.csv")).expect("table.csv");
    assert_eq!(
        csv.lines().count(),
        RUNS.len() + 1,
        "header + one line per run"
    );
    // The paper's numbers stand beside ours.
    for paper in ["(0.0658)", "(0.0082)", "(0.0092)", "(0.1105)", "57.08"] {
        assert!(markdown.contains(paper), "{paper} missing from\n{markdown}");
    }
    for spec in RUNS {
        let row = rows.iter().find(|r| r.spec.id == spec.id).expect("row");
        let svg = std::fs::read_to_string(out.join(format!("{}.svg", spec.id))).expect("svg");
        assert_figure_draws_the_run(&svg, &row.summary, spec.id);
        // The recording holds every step's e_p, camera pose and joint angles.
        let entities = crate::common::step_rows_per_entity(&out.join(format!("{}.rrd", spec.id)));
        for entity in ["signals/e_p", "signals/q", "world/camera"] {
            assert_eq!(
                entities.get(entity).copied(),
                Some(row.summary.steps as usize),
                "{}: rows of {entity} against {} steps",
                spec.id,
                row.summary.steps
            );
        }
    }
    // The switched system converges in every experiment; the DMP alone misses Experiment 3's
    // moved goal; IBVS alone cannot start without the marker.
    let row = |id: &str| rows.iter().find(|r| r.spec.id == id).expect("row");
    // Final ‖e_p‖ measured on 2026-12-18 (`dmp-ibvs report`, docs/report/table.md); 3× allowed.
    for (id, measured) in [
        ("exp1", 8.95e-4),
        ("exp2", 1.6e-3),
        ("exp3", 1.9e-3),
        ("exp1_projected", 2.83e-5),
        ("exp2_projected", 1.22e-6),
        ("exp3_projected", 1.05e-5),
    ] {
        let e_p = row(id).summary.final_norms.e_p;
        assert!(
            e_p <= 3.0 * measured,
            "{id}: final ‖e_p‖ {e_p}, measured {measured}"
        );
        assert!(row(id).converged_at.is_some(), "{id}");
    }
    assert!(row("exp3_dmp").summary.final_norms.e_p > 0.02);
    assert!(matches!(
        row("exp1_ibvs").summary.stop,
        Some(Stop::Halted { .. })
    ));
    // Behind the walls: the trust gates or the hand-over bound each rescue the switched system.
    // Without both the outcome depends on the start to within 1 mrad (`tests/walls.rs` sweeps
    // it); the table has the row either way.
    for id in [
        "exp3_walls",
        "exp3_walls_as_printed",
        "exp3_walls_untrusted",
    ] {
        assert!(
            row(id).summary.converged,
            "{id}: {}",
            row(id).summary.outcome
        );
    }
    assert!(markdown.contains("| exp3_walls_untrusted_as_printed |"));
    assert!(markdown.contains("| exp1_dmp |") && markdown.contains("did not converge"));
    // How much detector noise reaches the command, beside the projected runs; and each run's
    // verdict on each of the paper's conditions.
    for experiment in ["| exp1 | ", "| exp2 | "] {
        assert!(
            markdown.matches(experiment).count() == 3,
            "{experiment} in the run table, the noise table and the theory table:\n{markdown}"
        );
    }
    assert!(markdown.contains("| run | dmp_gain_cond | assumption_4 | vd_soln |"));
    let header = csv.lines().next().unwrap_or_default();
    assert!(
        header.contains(",theory_decay_rates,theory_switched_bound,theory_time_cond_kappa,")
            && header.ends_with(",theory_corrected_condition_2,theory_corrected_switched_bound"),
        "{header}"
    );
}
