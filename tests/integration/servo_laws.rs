//! Issue 29: Experiment 1 with each visual-servo law stitched to the DMP (PBVS, 2½D, IBVS with
//! its other interaction matrices, an adaptive gain), the scene's keys set as `run --set` sets
//! them: each converges after a blind start and one switch, and the theorems, derived for the
//! paper's law, are n/a with the reason.

use crate::common;
use dmp_ibvs::scene::{self, KeyOverride};
use dmp_ibvs::theory::Verdict;
use std::path::Path;

const ADAPTIVE: &str = "servo.adaptive_gain={at_zero=20.0,at_infinity=5.0,slope_at_zero=300.0}";

/// Each case's keys and its bound on the final ‖e_p‖, m: about twice the value measured on
/// 2026-12-18 (in the comment), as `experiment1.rs` bounds the paper's law.
const CASES: [(&[&str], f64); 7] = [
    (&["servo.law=pbvs"], 5e-3),            // 2.4e-3
    (&["servo.law=2.5d"], 3e-3),            // 1.5e-3
    (&["servo.interaction=desired"], 6e-3), // 2.8e-3
    (&["servo.interaction=mean"], 2e-3),    // 8.5e-4
    (&["servo.depth=estimated"], 2.5e-3),   // 1.1e-3
    (&[ADAPTIVE], 7e-3),                    // 3.3e-3
    (&["servo.law=2.5d", ADAPTIVE], 3e-3),  // 1.3e-3
];

#[test]
fn experiment_1_converges_with_every_servo_law_after_a_blind_start_and_one_switch() {
    for (keys, bound) in CASES {
        let set: Vec<KeyOverride> = keys.iter().map(|k| k.parse().expect("KEY=VALUE")).collect();
        let scene = scene::load_with(Path::new("scenes/exp1.toml"), &set).expect("exp1 with keys");
        let summary = common::run(scene);
        common::assert_blind_start_and_one_switch(&summary);
        let e_p = summary.final_norms.e_p;
        println!(
            "{keys:?}: switch at {:.3} s, final ‖e_p‖ = {e_p:.2e}",
            summary.switches[0].t
        );
        assert!(e_p <= bound, "{keys:?}: final ‖e_p‖ = {e_p} > {bound}");
        let key = keys[0].split('=').next().expect("a key");
        assert!(
            summary
                .theory
                .iter()
                .all(|c| c.verdict == Verdict::NotApplicable && c.detail.contains(key)),
            "{keys:?}: every condition n/a, naming {key}: {:#?}",
            summary.theory
        );
    }
}

/// A law that is not one is refused with the `--set` named and the laws listed.
#[test]
fn a_bad_servo_law_names_the_key_and_the_good_ones() {
    let set = ["servo.law=ibvs2".parse().expect("KEY=VALUE")];
    let error = scene::load_with(Path::new("scenes/exp1.toml"), &set).expect_err("no such law");
    let message = error.to_string();
    assert!(
        [
            "--set servo.law=\"ibvs2\"",
            "ibvs2",
            "`ibvs`",
            "`pbvs`",
            "`2.5d`"
        ]
        .iter()
        .all(|needle| message.contains(needle)),
        "{message}"
    );
}
