//! Rerun telemetry: taps every block of the loop and never steers it.
//!
//! Entity paths are the interface people script against; the README's "Telemetry" table is
//! their documentation and must stay in step with this file.

mod blueprint;
mod sinks;
mod static_scene;

pub use sinks::{Sinks, TelemetryError};

use crate::closed_loop::{Simulation, StepRecord};
use crate::features::CornerStatus;
use nalgebra::{Isometry3, Point2};
use rerun::RecordingStream;

/// Timeline of simulated time.
pub const SIM_TIME: &str = "sim_time";
/// Timeline of control steps.
pub const STEP: &str = "step";

/// A recording stream (or none) plus what it needs to remember between steps.
pub struct Telemetry {
    rec: RecordingStream,
    present: Vec<bool>,
}

fn transform(iso: &Isometry3<f64>) -> rerun::Transform3D {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    rerun::Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

fn scalars(values: impl IntoIterator<Item = f64>) -> rerun::Scalars {
    rerun::Scalars::new(values)
}

fn points2d(points: impl IntoIterator<Item = Point2<f64>>) -> Vec<[f32; 2]> {
    points
        .into_iter()
        .map(|p| [p.x as f32, p.y as f32])
        .collect()
}

impl Telemetry {
    /// Open the sinks and send the blueprint (nothing is sent when no sink is asked for).
    pub fn open(name: &str, sinks: &Sinks) -> Result<Self, TelemetryError> {
        Ok(Self {
            rec: sinks.open(name)?,
            present: Vec::new(),
        })
    }

    /// Log what does not change: the scene geometry, link shapes, series names.
    pub fn log_static(&mut self, sim: &Simulation) -> Result<(), TelemetryError> {
        static_scene::log(&self.rec, sim)?;
        self.present = vec![false; sim.world.fixtures.len()];
        Ok(())
    }

    /// Log one control step.
    pub fn log_step(&mut self, sim: &Simulation, r: &StepRecord) -> Result<(), TelemetryError> {
        let rec = &self.rec;
        rec.set_duration_secs(SIM_TIME, r.t);
        rec.set_time_sequence(STEP, r.step as i64);
        for link in &sim.world.arm.links {
            if let Some(pose) = sim.world.body_pose(link.body) {
                rec.log(format!("world/robot/{}", link.name), &transform(&pose))?;
            }
        }
        rec.log("world/camera", &transform(&r.arm.world_from_camera))?;
        for (index, fixture) in sim.world.fixtures.iter().enumerate() {
            let present = fixture.is_present(r.t);
            if present != self.present[index] {
                static_scene::log_fixture(rec, sim, fixture, present)?;
                self.present[index] = present;
            }
        }
        if r.frame.is_some() {
            let m = &r.measurement;
            let (found, missing): (Vec<_>, Vec<_>) = (0..m.pixels.len())
                .filter(|&j| m.status[j] != CornerStatus::Behind)
                .partition(|&j| m.status[j] == CornerStatus::Visible);
            rec.log(
                "world/camera/image/features/current",
                &rerun::Points2D::new(points2d(found.iter().map(|&j| m.pixels[j])))
                    .with_labels(found.iter().map(|j| format!("{}", j + 1)))
                    .with_colors([[40, 220, 60]])
                    .with_radii([4.0]),
            )?;
            rec.log(
                "world/camera/image/features/missing",
                &rerun::Points2D::new(points2d(missing.iter().map(|&j| m.pixels[j])))
                    .with_colors([[230, 60, 40]])
                    .with_radii([3.0]),
            )?;
        }
        let q = &r.arm.q;
        rec.log("signals/q", &scalars(q.iter().copied()))?;
        rec.log("signals/qdot", &scalars(r.arm.qdot.iter().copied()))?;
        rec.log(
            "signals/qdot_command",
            &scalars(r.qdot_command.iter().copied()),
        )?;
        rec.log("signals/e_p", &scalars(r.e_p.iter().copied()))?;
        rec.log(
            "signals/xi",
            &scalars(r.x.fixed_rows::<6>(6).iter().copied()),
        )?;
        rec.log("signals/accel", &scalars(r.accel.iter().copied()))?;
        if let Some(e_i) = r.e_i {
            rec.log("signals/e_i", &scalars(e_i.iter().copied()))?;
        }
        if let Some(v_d) = r.v_d {
            rec.log("signals/V_d", &rerun::Scalars::single(v_d))?;
        }
        if let Some(v_v) = r.v_v {
            rec.log("signals/V_v", &rerun::Scalars::single(v_v))?;
        }
        rec.log(
            "signals/mode",
            &rerun::Scalars::single(r.decision.mode.as_signal()),
        )?;
        rec.log(
            "signals/usable",
            &rerun::Scalars::single(f64::from(u8::from(r.usable))),
        )?;
        let s = &r.supervisor;
        rec.log(
            "signals/supervisor",
            &scalars([f64::from(s.n_sigma), s.t_e, s.t_c]),
        )?;
        rec.log(
            "signals/compensation_left",
            &rerun::Scalars::single(r.compensation_left),
        )?;
        rec.log("signals/sigma_min", &rerun::Scalars::single(r.sigma_min))?;
        rec.log("signals/phase", &scalars([r.phase.0, r.phase.1]))?;
        Ok(())
    }

    /// Log a switch (or a hold) with its reason on the event log and the mode lane.
    pub fn log_event(
        &self,
        r: &StepRecord,
        text: &str,
        switched: bool,
    ) -> Result<(), TelemetryError> {
        let level = if switched { "INFO" } else { "DEBUG" };
        self.rec.log(
            "events/switch",
            &rerun::TextLog::new(format!("t = {:.3} s: {text}", r.t)).with_level(level),
        )?;
        if switched || r.step == 0 {
            let state = match r.decision.mode {
                crate::supervisor::Mode::Dmp => "DMP",
                crate::supervisor::Mode::Ibvs => "IBVS",
            };
            self.rec
                .log("events/mode", &rerun::StateChange::single(state))?;
        }
        Ok(())
    }

    /// Log a free-form message (start-up checks, the final summary).
    pub fn log_text(&self, path: &str, text: &str, level: &str) -> Result<(), TelemetryError> {
        self.rec
            .log(path, &rerun::TextLog::new(text).with_level(level))?;
        Ok(())
    }

    /// Flush every sink; files get their footer when the stream is dropped.
    pub fn flush(&self) -> Result<(), TelemetryError> {
        self.rec
            .flush_blocking()
            .map_err(|e| TelemetryError::Flush(e.to_string()))
    }
}
