//! The crate's example is its end-to-end test: the switched controller on a plant of its own
//! converges from a blind start, with no simulator linked.

#[path = "../examples/blind_start.rs"]
mod example;

#[test]
fn the_example_converges_from_a_blind_start() {
    example::main().expect("converges");
}
