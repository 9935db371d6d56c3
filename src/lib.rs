//! dmp-ibvs: a simulation workbench for *Stitching Dynamic Movement Primitives and Image-based
//! Visual Servo Control* (Rotithor, Salehi, Tunstel, Dani).
//!
//! The modules follow the paper's block diagram, data flowing one way each control step:
//!
//! ```text
//! scene -> world (rapier arm) -> camera & features -> supervisor (Algorithm 1)
//!       -> controller (ibvs | dmp) -> twist integrator -> resolved rate -> world
//! ```
//!
//! [`telemetry`] taps every block without steering it. Control math is done in `nalgebra`
//! (`f64`); the physics engine's math types stay inside [`world`].
//!
//! # Where to start reading
//!
//! 1. [`closed_loop::Simulation::step`]: one control step, one call per block of the diagram.
//!    Its stages live in `closed_loop/` (`sense`, `actuate`, `record`), and the blocks they call
//!    are the modules named after the paper's parts: [`world`] (the rapier multibody, the one
//!    source of truth for kinematics), [`camera`] and [`vision`] (rendered frames and the OpenCV
//!    ArUco detector), [`features`], [`supervisor`] (Algorithm 1), [`ibvs`] and [`dmp`] (the two
//!    laws), [`twist`] (integrating the commanded acceleration) and [`resolved_rate`].
//! 2. [`scene`]: what a run is made of, read from a scene file and validated before it starts.
//! 3. [`run::run`]: a whole run, the loop around `step`, with its telemetry and [`summary`].
//! 4. [`telemetry`]: the entity paths a recording holds (`docs/telemetry.md` lists them).
//! 5. The ways people use it: [`workbench`] (the interactive session behind the window),
//!    [`sweep`] (Monte-Carlo sweeps) and [`report`] (the paper's experiments and baselines).
//!
//! The user guide is in `docs/` (start at `docs/README.md`); `docs/paper.md` maps each of the
//! paper's equations to the code and lists where the code had to choose.

#![warn(missing_docs)]

pub mod camera;
pub mod closed_loop;
pub mod demonstration;
pub mod dmp;
pub mod faults;
pub mod features;
pub mod handover;
pub mod ibvs;
pub mod pose;
pub mod report;
pub mod resolved_rate;
pub mod rng;
pub mod run;
pub mod scene;
pub mod state;
pub mod summary;
pub mod supervisor;
pub mod sweep;
pub mod telemetry;
pub mod theory;
pub mod twist;
pub mod vision;
pub mod workbench;
pub mod world;
