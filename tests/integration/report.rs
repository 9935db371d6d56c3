//! `dmp-ibvs report`: every run, a table with the paper's numbers beside ours, figures and
//! recordings.

use dmp_ibvs::report::{self, RUNS};
use dmp_ibvs::summary::Stop;
use std::path::Path;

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
        let svg = std::fs::read_to_string(out.join(format!("{}.svg", spec.id))).expect("svg");
        assert!(
            svg.contains("(d) V_σ") && svg.contains("<polyline"),
            "{} figure",
            spec.id
        );
        let rrd = std::fs::metadata(out.join(format!("{}.rrd", spec.id))).expect("rrd");
        assert!(rrd.len() > 10_000, "{} recording", spec.id);
    }
    // The switched system converges in every experiment; the DMP alone misses Experiment 3's
    // moved goal; IBVS alone cannot start without the marker.
    let row = |id: &str| rows.iter().find(|r| r.spec.id == id).expect("row");
    for id in [
        "exp1",
        "exp2",
        "exp3",
        "exp1_projected",
        "exp2_projected",
        "exp3_projected",
    ] {
        assert!(row(id).summary.final_norms.e_p <= 0.02, "{id}");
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
        header.ends_with(",theory_decay_rates,theory_switched_bound"),
        "{header}"
    );
}
