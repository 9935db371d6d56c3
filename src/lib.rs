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
pub mod twist;
pub mod vision;
pub mod workbench;
pub mod world;
