//! dmp-ibvs: a simulation workbench for *Stitching Dynamic Movement Primitives and Image-based
//! Visual Servo Control* (Rotithor, Salehi, Tunstel, Dani).
//!
//! The paper's control laws are the crate [`dmp_ibvs_control`] (nalgebra and small crates only:
//! what a real robot's loop links). This crate is the workbench around it: the simulated arm,
//! the camera and its feature pipeline, telemetry, the window, sweeps and the report. One
//! control step runs the blocks of the paper's diagram, data flowing one way:
//!
//! ```text
//! simulated arm (closed_loop::plant, world) -> camera & features (closed_loop::sense, vision)
//!   -> [supervisor -> controller (DMP | IBVS) -> integrate]  (dmp_ibvs_control::controller)
//!   -> resolved rate -> arm (closed_loop::plant, resolved_rate)
//! ```
//!
//! Each stage owns its state; a step's [`closed_loop::StepRecord`] holds what each produced, and
//! the taps ([`telemetry`], the [`theory`] monitor, the [`summary`]) receive it and never reach
//! into the simulation. Control math is done in `nalgebra` (`f64`); the physics engine's math
//! types stay inside [`world`].
//!
//! # Where to start reading
//!
//! 1. [`closed_loop::Simulation::step`]: one control step, one call per stage. The stages live
//!    in `closed_loop/` (`plant`, `target`, `sense`); the controller is the control crate's
//!    [`SwitchedController`](dmp_ibvs_control::controller::SwitchedController). What a person
//!    changes mid-run goes through [`closed_loop::Simulation::apply`].
//! 2. [`scene`]: what a run is made of, read from a scene file and validated before it starts.
//! 3. [`run::Run`]: the one recipe for a run of a scene, stepping the simulation and handing
//!    every step to the taps ([`run::Tap`]); it ends in a [`summary::Summary`] whose outcome,
//!    switches and stop are types.
//! 4. [`telemetry`]: the entity paths a recording holds (`docs/telemetry.md` lists them).
//! 5. The ways people use it: [`workbench`] (the interactive session behind the window),
//!    [`sweep`] (Monte-Carlo sweeps) and [`report`] (the paper's experiments and baselines).
//!
//! The user guide is in `docs/` (start at `docs/README.md`); `docs/paper.md` maps each of the
//! paper's equations to the code and lists where the code had to choose.

#![warn(missing_docs)]

pub mod camera;
pub mod closed_loop;
pub mod faults;
pub mod features;
pub mod report;
pub mod resolved_rate;
pub mod run;
pub mod scene;
pub mod summary;
pub mod sweep;
pub mod telemetry;
pub mod theory;
pub mod vision;
pub mod workbench;
pub mod world;
