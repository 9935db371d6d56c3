//! What a sweep found, from its rows: `summary.md` (success rates with 95 % Wilson intervals,
//! times to converge, switch counts, stop reasons, per controller and servo law) and
//! `sweep.rrd`, the camera paths coloured by outcome beside the marker.

use super::contender::Contender;
use super::outputs::{OutputError, recording_error};
use super::rows::{Ending, Row};
use crate::closed_loop::SetupFailure;
use crate::scene::Scene;
use crate::theory::{ConditionKey, Verdict};
use plotters::style::RGBColor;
use std::collections::BTreeMap;
use std::path::Path;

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

/// `summary.md`: per contender (a controller and its servo law), the success rate with its
/// 95 % Wilson interval, the median and 90th percentile of the time to converge, switch-count
/// quantiles, and the stop reasons. Runs
/// that could not be set up ([`Row::is_set_up_failure`]) are counted in their own column with
/// their reasons, and are not in the rate's n: they say nothing about the controller.
pub fn summary_markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| controller | law | runs | set-up failures | converged | success rate (95 % Wilson) | time to converge median / p90 [s] | switches min / median / p90 / max |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut reasons = String::new();
    let mut set_up = String::new();
    for contender in contenders_of(rows) {
        let all: Vec<&Row> = rows.iter().filter(|r| r.contender == contender).collect();
        let (failed, mine): (Vec<&Row>, Vec<&Row>) =
            all.iter().partition(|r| r.is_set_up_failure());
        for line in ending_lines(&failed) {
            set_up.push_str(&format!("- {contender}: {line}\n"));
        }
        let n = mine.len();
        let k = mine.iter().filter(|r| r.converged()).count();
        let (low, high) = wilson(k, n);
        let mut times: Vec<f64> = mine.iter().filter_map(|r| r.time_to_converge).collect();
        times.sort_by(f64::total_cmp);
        let mut switches: Vec<f64> = mine.iter().map(|r| r.switches as f64).collect();
        switches.sort_by(f64::total_cmp);
        let show = |v: Option<f64>| v.map_or_else(|| "—".to_owned(), |v| format!("{v:.2}"));
        let count = |v: Option<f64>| v.map_or_else(|| "—".to_owned(), |v| format!("{v:.0}"));
        out.push_str(&format!(
            "| {} | {} | {n} | {} | {k} | {:.1} % [{:.1}, {:.1}] | {} / {} | {} / {} / {} / {} |\n",
            contender.controller,
            contender
                .law
                .map_or_else(|| "—".to_owned(), |law| law.to_string()),
            failed.len(),
            100.0 * k as f64 / n.max(1) as f64,
            100.0 * low,
            100.0 * high,
            show(quantile(&times, 0.5)),
            show(quantile(&times, 0.9)),
            count(quantile(&switches, 0.0)),
            count(quantile(&switches, 0.5)),
            count(quantile(&switches, 0.9)),
            count(quantile(&switches, 1.0)),
        ));
        let unconverged: Vec<&Row> = mine.iter().copied().filter(|r| !r.converged()).collect();
        for line in ending_lines(&unconverged) {
            reasons.push_str(&format!("- {contender}: {line}\n"));
        }
    }
    if !reasons.is_empty() {
        out.push_str("\nRuns that did not converge, by reason:\n\n");
        out.push_str(&reasons);
    }
    if !set_up.is_empty() {
        out.push_str("\nRuns that could not be set up (not in the rates), by reason:\n\n");
        out.push_str(&set_up);
    }
    out.push_str(&theory_markdown(rows));
    out
}

/// The contenders the rows hold, in the order of their first row (the sweep file's).
pub(super) fn contenders_of(rows: &[Row]) -> Vec<Contender> {
    let mut out: Vec<Contender> = Vec::new();
    for row in rows {
        if !out.contains(&row.contender) {
            out.push(row.contender);
        }
    }
    out
}

/// Per condition of the paper's theorems and per contender: in how many runs it failed, and
/// how many of those converged all the same. A contender for which every condition is n/a in
/// every run (a servo law the theorems are not derived for) is named in a line, not a column.
fn theory_markdown(rows: &[Row]) -> String {
    let checked: Vec<Contender> = contenders_of(rows)
        .into_iter()
        .filter(|c| {
            rows.iter()
                .any(|r| r.contender == *c && !r.theory.is_empty())
        })
        .collect();
    if checked.is_empty() {
        return String::new();
    }
    let (contenders, never): (Vec<Contender>, Vec<Contender>) =
        checked.into_iter().partition(|c| {
            rows.iter()
                .filter(|r| r.contender == *c)
                .flat_map(|r| &r.theory)
                .any(|cell| cell.verdict != Verdict::NotApplicable)
        });
    let mut out = String::from(
        "\nThe paper's conditions: runs in which each failed (of them, how many converged); n/a = its premise was false or it never applied.\n",
    );
    if !never.is_empty() {
        let names: Vec<String> = never.iter().map(ToString::to_string).collect();
        out.push_str(&format!(
            "\nEvery condition is n/a in every run of {}.\n",
            names.join(", ")
        ));
    }
    if contenders.is_empty() {
        return out;
    }
    out.push_str("\n| condition |");
    for c in &contenders {
        out.push_str(&format!(" {c} |"));
    }
    out.push_str(&format!("\n|---|{}\n", "---|".repeat(contenders.len())));
    for (k, key) in ConditionKey::all().enumerate() {
        out.push_str(&format!("| `{key}` |"));
        for c in &contenders {
            let runs: Vec<&Row> = rows
                .iter()
                .filter(|r| r.contender == *c && r.theory.len() > k)
                .collect();
            let verdict = |v: Verdict| runs.iter().filter(move |r| r.theory[k].verdict == v);
            let failed = verdict(Verdict::Fails).count();
            let converged = verdict(Verdict::Fails).filter(|r| r.converged()).count();
            let absent = verdict(Verdict::NotApplicable).count();
            out.push_str(&format!(
                " {failed} of {} ({converged} converged); n/a {absent} |",
                runs.len()
            ));
        }
        out.push('\n');
    }
    out
}

/// What a set-up failure of this kind is, for counts of runs.
fn set_up_failure(kind: SetupFailure) -> &'static str {
    match kind {
        SetupFailure::Arm => "the arm could not be built",
        SetupFailure::Demonstration => "the demonstration could not be read",
        SetupFailure::Sampling => "no demonstration could be generated",
        SetupFailure::Fit => "the DMP could not be fitted",
        SetupFailure::Vision => "OpenCV could not build the renderer or the detector",
        SetupFailure::Params => "a controller parameter is out of its range",
    }
}

/// The rows counted by how they ended, in order of first appearance, each kind with the range
/// of its number (the time of a stop, the final ‖e_p‖), or the first row's reason where the
/// kind has no number.
fn ending_lines(rows: &[&Row]) -> Vec<String> {
    let mut kinds: BTreeMap<Ending, (usize, Vec<&Row>)> = BTreeMap::new();
    for (order, row) in rows.iter().enumerate() {
        kinds
            .entry(row.ending)
            .or_insert((order, Vec::new()))
            .1
            .push(row);
    }
    let mut kinds: Vec<(Ending, (usize, Vec<&Row>))> = kinds.into_iter().collect();
    kinds.sort_by_key(|(_, (first, _))| *first);
    kinds
        .into_iter()
        .map(|(ending, (_, rows))| {
            let count = rows.len();
            let first = rows.first().map_or("", |r| r.reason.as_str());
            let values: Vec<f64> = rows.iter().filter_map(|r| r.value).collect();
            match ending {
                Ending::Ran(kind) => format!("{count} × {}", kind.summarize(&values)),
                Ending::SetUpFailed(kind) => format!(
                    "{count} × set-up failed, {}: {first}{}",
                    set_up_failure(kind),
                    others(count)
                ),
                Ending::Failed => {
                    format!("{count} × failed while running: {first}{}", others(count))
                }
            }
        })
        .collect()
}

/// ` (and n more)` after the first of `count` reasons.
fn others(count: usize) -> String {
    match count {
        0 | 1 => String::new(),
        n => format!(" (and {} more)", n - 1),
    }
}

/// `sweep.rrd`: every run's camera path as a 3D line, green when it converged, red when not,
/// beside the marker and the goal camera: the region of attraction, to look at.
pub(super) fn recording(
    out: &Path,
    base: &Scene,
    rows: &[Row],
    paths: &[Vec<[f32; 3]>],
) -> Result<(), OutputError> {
    let file = out.join("sweep.rrd");
    let fail = |e: rerun::RecordingStreamError| recording_error(&file)(e);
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
        let RGBColor(r, g, b) = super::figures::outcome_colour(row);
        let colour = [r, g, b];
        let entity = format!("world/runs/{}/run{}", row.contender.slug(), row.run);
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
    rec.flush_blocking().map_err(recording_error(&file))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::summary::OutcomeKind;
    use crate::sweep::Sample;
    use crate::theory::Cell;
    use dmp_ibvs_control::controller::Controller;
    use dmp_ibvs_control::servo::ServoLaw;

    fn row(run: usize, kind: OutcomeKind, value: f64) -> Row {
        let mut row = Row::new(
            &Sample {
                run,
                values: Vec::new(),
            },
            Contender {
                controller: Controller::Switched,
                law: Some(ServoLaw::Ibvs),
            },
            &[],
        );
        row.ending = Ending::Ran(kind);
        row.value = Some(value);
        row
    }

    fn set_up_failure(run: usize, reason: &str) -> Row {
        let mut row = row(run, OutcomeKind::Far, 0.0);
        row.ending = Ending::SetUpFailed(SetupFailure::Arm);
        row.value = None;
        row.reason = reason.to_owned();
        row
    }

    /// A start outside the joint limits is a set-up failure: its own count and reason, not a
    /// failure of the controller in the rate (it used to give 1 of 3, 33.3 %).
    #[test]
    fn set_up_failures_are_counted_apart_from_the_rate() {
        let rows = [
            row(0, OutcomeKind::Converged, 0.001),
            row(1, OutcomeKind::Diverged, 3.25),
            set_up_failure(
                2,
                "key `robot.initial_q`: joint right_e1 lies outside its limits",
            ),
        ];
        let summary = summary_markdown(&rows);
        assert!(
            summary.contains("| switched | ibvs | 2 | 1 | 1 | 50.0 % ["),
            "{summary}"
        );
        assert!(summary.contains("could not be set up"), "{summary}");
        assert!(
            summary
                .contains("1 × set-up failed, the arm could not be built: key `robot.initial_q`"),
            "{summary}"
        );
    }

    /// The runs that did not converge are counted by their outcome's kind, and the line says
    /// the range of their numbers again (their reasons are never read for it).
    #[test]
    fn unconverged_runs_are_counted_by_kind_with_their_numbers() {
        let rows = [
            row(0, OutcomeKind::Halted, 14.93),
            row(1, OutcomeKind::Far, 0.0213),
            row(2, OutcomeKind::Halted, 0.0),
            row(3, OutcomeKind::Far, 0.347),
        ];
        let summary = summary_markdown(&rows);
        assert!(
            summary.contains("- switched (ibvs): 2 × stopped: the servo law alone: the features are not usable at t = 0.000–14.930 s;"),
            "{summary}"
        );
        assert!(
            summary.contains(
                "- switched (ibvs): 2 × final ‖e_p‖ = 0.0213–0.3470 > limits.converged_pose_error"
            ),
            "{summary}"
        );
    }

    /// The theory table counts, per condition, the runs in which it failed and how many of
    /// those converged; a set-up failure has no verdicts and is not counted.
    #[test]
    fn the_summary_counts_the_runs_in_which_each_condition_failed() {
        let verdicts = |fails: &[usize]| {
            (0..ConditionKey::COUNT)
                .map(|k| Cell {
                    verdict: if fails.contains(&k) {
                        Verdict::Fails
                    } else {
                        Verdict::Holds
                    },
                    value: Some(1.0),
                })
                .collect::<Vec<_>>()
        };
        let mut a = row(0, OutcomeKind::Converged, 0.001);
        a.theory = verdicts(&[3]);
        let mut b = row(1, OutcomeKind::Diverged, 3.0);
        b.theory = verdicts(&[3, 8]);
        let c = set_up_failure(2, "outside");
        let summary = summary_markdown(&[a, b, c]);
        assert!(
            summary.contains("| `ibvs_gain_cond` | 2 of 2 (1 converged); n/a 0 |"),
            "{summary}"
        );
        assert!(
            summary.contains("| `dwell_time_condition` | 1 of 2 (0 converged); n/a 0 |"),
            "{summary}"
        );
        assert!(
            summary.contains("| `vd_soln` | 0 of 2 (0 converged); n/a 0 |"),
            "{summary}"
        );
    }

    /// A contender whose every condition is n/a in every run (a law the theorems are not
    /// derived for) is named in a line instead of a column of n/a cells.
    #[test]
    fn a_contender_the_theorems_never_apply_to_is_named_not_tabulated() {
        let mut paper = row(0, OutcomeKind::Converged, 0.001);
        paper.theory = vec![
            Cell {
                verdict: Verdict::Holds,
                value: Some(1.0)
            };
            ConditionKey::COUNT
        ];
        let mut pbvs = paper.clone();
        pbvs.contender.law = Some(ServoLaw::Pbvs);
        pbvs.theory = vec![
            Cell {
                verdict: Verdict::NotApplicable,
                value: None
            };
            ConditionKey::COUNT
        ];
        let summary = summary_markdown(&[paper, pbvs]);
        assert!(
            summary.contains("Every condition is n/a in every run of switched (pbvs).")
                && summary.contains("| condition | switched (ibvs) |\n"),
            "{summary}"
        );
    }
}
