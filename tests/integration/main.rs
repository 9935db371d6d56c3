//! The integration tests, one binary: each module is one area of the workbench, run against the
//! real physics, detector, Rerun SDK and (with the `gui` feature) window. One binary links the
//! rerun + OpenCV stack once instead of once per file.

mod common;
mod corrected;

mod branch;
mod cli;
mod command_noise;
mod connect;
mod dmp_reproduction;
mod docs;
mod estimator;
mod experiment1;
mod experiments_2_3;
mod faults;
mod free_camera;
mod fuzz;
mod gain_condition;
mod gui;
mod kinematics;
mod live;
mod moving_marker;
mod promise;
mod report;
mod resume;
mod scheduling;
mod second_arm;
mod servo_laws;
mod slurm;
mod sweep;
mod theory;
mod timings;
mod trust;
mod urdf;
mod vision;
mod walls;
mod web;
mod workbench;
