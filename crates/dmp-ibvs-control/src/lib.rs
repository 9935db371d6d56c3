//! The control laws of *Stitching Dynamic Movement Primitives and Image-based Visual Servo
//! Control* (Rotithor, Salehi, Tunstel, Dani), for a robot's control loop: nalgebra and small
//! crates only, no simulator, no viewer.
//!
//! While the target's feature points are not usable, a Cartesian DMP ([`dmp`]) drives the
//! camera; once they are, the acceleration IBVS law of (eq:IBVS_control) ([`ibvs`]) does;
//! Algorithm 1's average-dwell-time supervisor ([`supervisor`]) decides.
//! [`controller::SwitchedController`] is the one type a control loop calls, once per step:
//!
//! ```no_run
//! use dmp_ibvs_control::controller::{Camera, CameraPose, Input, SwitchedController};
//! # fn robot(controller: &mut SwitchedController) {
//! # let (dt, goal_from_camera, s) = (1.0 / 120.0, nalgebra::Isometry3::identity(),
//! #     dmp_ibvs_control::features::FeatureVector::zeros());
//! # let (frame_arrived, all_points_found) = (true, true);
//! let mut twist = nalgebra::Vector6::zeros(); // ξ_{c*}: the camera's twist in the goal frame
//! for k in 0.. {
//!     let camera = match (frame_arrived, all_points_found) {
//!         (false, _) => Camera::NoNewFrame,
//!         (true, true) => Camera::Found(s), // the points' normalised image coordinates
//!         (true, false) => Camera::NotFound,
//!     };
//!     let pose = CameraPose::in_goal_frame(goal_from_camera); // T_c^{c*}, from the arm
//!     let out = controller.step(&Input { t: k as f64 * dt, dt, pose, twist, camera });
//!     twist = out.twist; // command it for dt (through the arm's resolved rate)
//!     println!("σ = {:?}, ξ̇ = {}, switched: {:?}", out.mode, out.accel, out.switch);
//! }
//! # }
//! ```
//!
//! `examples/blind_start.rs` runs that loop against a plant of its own (a camera integrated
//! from the commanded twist, a pinhole, four points out of view at the start) and converges:
//! `cargo run -p dmp-ibvs-control --example blind_start`.
//!
//! # Where each block lives
//!
//! - [`controller`]: one step, the blocks of the paper's diagram between the camera and the
//!   resolved rate: the held features and ė̂_i's filter, Algorithm 1 with the hand-over
//!   ([`handover`]), the active law, the twist integrator ([`twist`]); what goes in and out,
//!   with their frames and units.
//! - [`dmp`]: the DMP of (eq:Combined_DMP_dynamics), its fit (eq:Optimization) to a
//!   [`demonstration`], the canonical systems' phase.
//! - [`ibvs`]: (eq:Li), (eq:IBVS_control), (eq:IBVS_Lyapunov), the gain condition
//!   (eq:IBVS_gain_cond) and ė̂_i's estimators.
//! - [`servo`]: the visual-servo laws beside the paper's IBVS (PBVS, 2½D), the interaction
//!   matrix choices and ViSP's adaptive gain.
//! - [`supervisor`]: Algorithm 1 and the typed reason of each switch.
//! - [`state`]: the common state x of (eq:State), V_d of (eq:DMP_Lyapunov) and
//!   (eq:DMP_gain_cond).
//! - [`theory`]: the constants and bounds of Theorems 1–3 from a run's own quantities.
//! - [`check`]: the parameters' range checks, by the keys a scene file names them with.

#![warn(missing_docs)]

pub mod check;
pub mod controller;
pub mod demonstration;
pub mod dmp;
pub mod features;
pub mod handover;
pub mod ibvs;
pub mod pose;
pub mod rng;
pub mod servo;
pub mod state;
pub mod supervisor;
pub mod theory;
pub mod twist;
