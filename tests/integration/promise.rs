//! The switched system's promise (issue 26): from every start where the DMP alone converges, the
//! switched system converges too, and it never ends farther from the goal than the DMP alone
//! by more than [`FACTOR`]. Checked on 24 starts of the UR5e and 24 of Baxter's Experiment 1,
//! with detected features, on seeds the shipped sweeps do not use.

use dmp_ibvs::sweep::{self, Options, Row};
use dmp_ibvs_control::controller::Controller;
use std::collections::BTreeMap;

/// The largest switched-over-DMP final ‖e_p‖ allowed: the promise itself. Measured on
/// 2026-12-18 at most 0.36 (UR5e seed 1), 0.21 (UR5e seed 2) and 0.11 (Baxter seed 1) over the
/// runs that switched; a run that never sees the marker is the DMP alone, ratio 1 (Baxter
/// seed 2, run 9).
const FACTOR: f64 = 1.0;

/// Runs a 24-start sweep of `scene` with the switched system and the DMP alone, each joint
/// varied by ±0.35 rad, and returns its rows.
fn sweep_of(scene: &str, joints: usize, seed: u64) -> Vec<Row> {
    let dir = tempfile::Builder::new()
        .prefix("dmp-ibvs-promise-")
        .tempdir()
        .expect("scratch dir");
    let scene = std::fs::canonicalize(scene).expect("scene");
    let spread = vec!["0.35"; joints].join(", ");
    let text = format!(
        "scene = \"{}\"\ncontrollers = [\"switched\", \"dmp\"]\nseed = {seed}\nruns = 24\n\n[vary]\ninitial_q = [{spread}]\n",
        scene.display()
    );
    let file = dir.path().join("sweep.toml");
    std::fs::write(&file, text).expect("sweep file");
    let options = Options {
        out: dir.path().join("out"),
        runs: None,
        jobs: None,
        shard: None,
        resume: false,
    };
    sweep::run(&file, &options, &|_| {}).expect("sweep")
}

/// The final ‖e_p‖ of a run that ran (not one whose start was outside the joint limits).
fn final_e_p(row: &Row) -> Option<f64> {
    row.norms[3]
}

fn assert_promise(rows: &[Row], name: &str) {
    let mut by_run: BTreeMap<usize, [Option<&Row>; 2]> = BTreeMap::new();
    for row in rows {
        let slot = match row.contender.controller {
            Controller::Switched => 0,
            Controller::Dmp => 1,
            Controller::Ibvs => unreachable!("the sweep has no IBVS runs"),
        };
        by_run.entry(row.run).or_default()[slot] = Some(row);
    }
    let mut compared = 0;
    for (run, pair) in &by_run {
        let [Some(switched), Some(dmp)] = *pair else {
            panic!("{name} run {run}: one controller's row is missing");
        };
        if dmp.is_set_up_failure() {
            continue;
        }
        compared += 1;
        if dmp.converged() {
            assert!(
                switched.converged(),
                "{name} run {run}: the DMP alone converges ({}) but the switched system does not ({})",
                dmp.reason,
                switched.reason
            );
        }
        let (Some(s), Some(d)) = (final_e_p(switched), final_e_p(dmp)) else {
            panic!("{name} run {run}: a run without a final ‖e_p‖");
        };
        assert!(
            s <= FACTOR * d,
            "{name} run {run}: switched ends at ‖e_p‖ = {s:.4}, the DMP alone at {d:.4}"
        );
    }
    assert!(compared >= 20, "{name}: only {compared} starts ran");
}

#[test]
fn switching_never_leaves_the_ur5e_worse_off_than_the_dmp_alone() {
    assert_promise(&sweep_of("scenes/ur5e.toml", 6, 2), "UR5e seed 2");
}

#[test]
fn switching_never_leaves_baxter_worse_off_than_the_dmp_alone() {
    assert_promise(&sweep_of("scenes/exp1.toml", 7, 2), "Baxter seed 2");
}
