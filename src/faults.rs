//! Faults on purpose (`[faults]`, seeded): what an unreliable camera and detector do to the
//! features between the detector and the supervisor. Dropouts and false detections act on the
//! corners the detector found (before the trust gates, which may catch them); latency hands on
//! the features of a frame `latency_frames` old.

use crate::features::{CornerStatus, Measurement};
use crate::scene::FaultSpec;
use crate::vision::trust::RejectedCorners;
use dmp_ibvs_control::features::POINTS;
use dmp_ibvs_control::rng::Rng;
use nalgebra::{Point2, Vector2};
use std::collections::VecDeque;

/// A fault injected into one camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// The detection was dropped.
    Dropout,
    /// One corner was moved by `offset_px`.
    Spike {
        /// Corner index (0-based).
        corner: usize,
        /// Displacement, px.
        offset_px: Vector2<f64>,
    },
}

/// What the camera stage hands on from one frame: the measurement, with the fault injected into
/// it and the trust gates' rejection of it, if any, which travel with it through the latency.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The features.
    pub measurement: Measurement,
    /// The fault injected into this frame.
    pub fault: Option<Fault>,
    /// The trust gates' rejection of this frame's detection: the reason and the (ideal)
    /// pixels of the rejected corners.
    pub rejection: Option<RejectedCorners>,
}

/// The fault injector of one run.
#[derive(Debug, Clone)]
pub struct Faults {
    spec: FaultSpec,
    rng: Rng,
    delayed: VecDeque<Frame>,
}

impl Faults {
    /// The injector for a scene's `[faults]`.
    pub fn new(spec: &FaultSpec) -> Self {
        Self {
            spec: spec.clone(),
            rng: Rng::new(spec.seed),
            delayed: VecDeque::new(),
        }
    }

    /// Drop the found corners (probability `dropout_probability`) or move one of them by
    /// `spike_px` in a random direction (probability `spike_probability`). Both draws happen
    /// every frame, so the sequence of faults depends only on the seed and the frame count.
    pub fn corrupt(&mut self, corners: &mut Option<[Point2<f64>; POINTS]>) -> Option<Fault> {
        let dropout = self.rng.uniform() < self.spec.dropout_probability;
        let spike = self.rng.uniform() < self.spec.spike_probability;
        let corner = ((self.rng.uniform() * POINTS as f64) as usize).min(POINTS - 1);
        let angle = std::f64::consts::TAU * self.rng.uniform();
        let found = corners.as_mut()?;
        if dropout {
            *corners = None;
            return Some(Fault::Dropout);
        }
        if spike {
            let offset_px = self.spec.spike_px * Vector2::new(angle.cos(), angle.sin());
            found[corner] += offset_px;
            return Some(Fault::Spike { corner, offset_px });
        }
        None
    }

    /// Latency: the frame of `latency_frames` frames before this one. Until that many frames
    /// have been taken nothing has come through yet: the corners count as dropped.
    pub fn delay(&mut self, frame: Frame) -> Frame {
        let nothing_yet = Frame {
            measurement: frame.measurement.with_visible_marked(CornerStatus::Dropped),
            fault: None,
            rejection: None,
        };
        self.delayed.push_back(frame);
        if self.delayed.len() > self.spec.latency_frames {
            return self.delayed.pop_front().unwrap_or(nothing_yet);
        }
        nothing_yet
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners() -> Option<[Point2<f64>; POINTS]> {
        Some([
            Point2::new(0.0, 0.0),
            Point2::new(10.0, 0.0),
            Point2::new(10.0, 10.0),
            Point2::new(0.0, 10.0),
        ])
    }

    #[test]
    fn dropouts_and_spikes_come_at_their_rates_and_spikes_have_their_size() {
        let spec = FaultSpec {
            dropout_probability: 0.2,
            spike_probability: 0.1,
            spike_px: 15.0,
            ..FaultSpec::default()
        };
        let mut faults = Faults::new(&spec);
        let (mut dropped, mut spiked) = (0, 0);
        for _ in 0..10_000 {
            let mut found = corners();
            match faults.corrupt(&mut found) {
                Some(Fault::Dropout) => {
                    dropped += 1;
                    assert!(found.is_none());
                }
                Some(Fault::Spike { corner, offset_px }) => {
                    spiked += 1;
                    assert!((offset_px.norm() - 15.0).abs() < 1e-9);
                    let moved = found.map(|f| f[corner]);
                    let original = corners().map(|c| c[corner]);
                    let moved_by = moved.zip(original).map(|(m, o)| m - o);
                    assert!(moved_by.is_some_and(|d| (d - offset_px).norm() < 1e-9));
                }
                None => assert_eq!(found, corners()),
            }
        }
        // Dropouts: 20 %; spikes: 10 % of the remaining 80 %.
        assert!((1_850..2_150).contains(&dropped), "{dropped} dropouts");
        assert!((680..920).contains(&spiked), "{spiked} spikes");
    }
}
