//! Building a [`Simulation`] from a scene: the world, the fitted DMP, the goal frames, the
//! feature source; and the shipped demonstration's recipe.

use super::Simulation;
use super::plant::Plant;
use super::sense::{Sensing, Vision};
use super::target::Target;
use crate::camera::{Marker, Pinhole};
use crate::features;
use crate::scene::{FeatureSource, Scene, Search};
use crate::vision::render::Degradation;
use crate::vision::trust::TrustGates;
use crate::vision::{Detector, Renderer, SquarePose, Track, VisionError};
use crate::world::World;
use crate::world::arm::ArmError;
use dmp_ibvs_control::check::Invalid;
use dmp_ibvs_control::controller::{Controller, Goal, Params, SwitchedController};
use dmp_ibvs_control::demonstration::{Demonstration, DemonstrationError, SamplingError};
use dmp_ibvs_control::dmp::{FitError, Weights};
use dmp_ibvs_control::pose::placed;
use nalgebra::{Isometry3, Vector3};

/// What part of a run's set-up failed: the kind of a [`SetupError`].
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum SetupFailure {
    /// The arm could not be built.
    Arm,
    /// The demonstration could not be read.
    Demonstration,
    /// No demonstration can be generated at this duration and rate.
    Sampling,
    /// The DMP could not be fitted.
    Fit,
    /// OpenCV could not build the renderer or the detector.
    Vision,
    /// A controller parameter is out of its range.
    Params,
}

impl From<&SetupError> for SetupFailure {
    fn from(error: &SetupError) -> Self {
        match error {
            SetupError::Arm(_) => SetupFailure::Arm,
            SetupError::Demonstration(_) => SetupFailure::Demonstration,
            SetupError::Sampling(_) => SetupFailure::Sampling,
            SetupError::Fit { .. } => SetupFailure::Fit,
            SetupError::Vision(_) => SetupFailure::Vision,
            SetupError::Params(_) => SetupFailure::Params,
        }
    }
}

/// A scene that cannot be simulated.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The arm could not be built.
    #[error(transparent)]
    Arm(#[from] ArmError),
    /// The demonstration could not be read.
    #[error(transparent)]
    Demonstration(#[from] DemonstrationError),
    /// A demonstration cannot be generated at this duration and rate.
    #[error(transparent)]
    Sampling(#[from] SamplingError),
    /// The DMP could not be fitted.
    #[error("{file}: cannot fit the DMP to it")]
    Fit {
        /// The demonstration file.
        file: String,
        /// Why.
        source: FitError,
    },
    /// OpenCV could not build the renderer or the detector.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// A controller parameter is out of its range (a scene file's validation refuses it first).
    #[error(transparent)]
    Params(#[from] Invalid),
}

/// T_{c*}^{marker}: the scene's goal camera frame in the marker frame.
pub fn marker_from_goal(scene: &Scene) -> Isometry3<f64> {
    placed(scene.goal.position, scene.goal.rpy)
}

/// T_{c*}^w: the scene's goal camera frame, relative to the marker at its initial pose.
pub fn world_from_goal(scene: &Scene, marker: &Marker) -> Isometry3<f64> {
    marker.world_from_marker * marker_from_goal(scene)
}

/// The DMP's goal frame: the goal relative to the marker pose the demonstration was recorded
/// with (`dmp.trained_marker_*`, default the marker's pose).
pub fn world_from_dmp_goal(scene: &Scene, marker: &Marker) -> Isometry3<f64> {
    let trained = Marker {
        world_from_marker: placed(
            scene
                .dmp
                .trained_marker_position
                .unwrap_or(scene.marker.position),
            scene.dmp.trained_marker_rpy.unwrap_or(scene.marker.rpy),
        ),
        ..marker.clone()
    };
    world_from_goal(scene, &trained)
}

/// The shipped demonstration's recipe applied to a scene: from the camera pose at
/// `robot.initial_q` (read from the simulated arm) to the goal, through `via` (goal frame;
/// default: the midpoint, 8 cm further from the marker).
pub fn demonstration_for(
    scene: &Scene,
    via: Option<Vector3<f64>>,
    duration: f64,
    rate_hz: f64,
) -> Result<Demonstration, SetupError> {
    let world = World::new(scene)?;
    let marker = Marker::from(&scene.marker);
    let goal_from_start =
        world_from_dmp_goal(scene, &marker).inverse() * world.arm_state().world_from_camera;
    let via = via.unwrap_or_else(|| {
        goal_from_start.translation.vector / 2.0 + Vector3::new(0.0, 0.0, -0.08)
    });
    Ok(Demonstration::minimum_jerk(
        &goal_from_start,
        &via,
        duration,
        rate_hz,
    )?)
}

impl Simulation {
    /// Build the world, fit the DMP to the scene's demonstration and record `s_i^*` at the goal;
    /// `controller` runs (the switched system or a baseline).
    pub fn new(scene: Scene, controller: Controller) -> Result<Self, SetupError> {
        let demonstration = Demonstration::read(&scene.dmp.demonstration)?;
        let weights = scene
            .dmp
            .fit(&demonstration)
            .map_err(|source| SetupError::Fit {
                file: scene.dmp.demonstration.display().to_string(),
                source,
            })?;
        Self::with_weights(scene, controller, weights)
    }

    /// Build with already fitted weights.
    pub fn with_weights(
        scene: Scene,
        controller: Controller,
        weights: Weights,
    ) -> Result<Self, SetupError> {
        // Checks `robot.initial_q` against the joint limits too (a sweep varies it).
        let world = World::new(&scene)?;
        let pinhole = Pinhole::from(&scene.camera);
        let marker = Marker::from(&scene.marker);
        let world_from_goal = world_from_goal(&scene, &marker);
        let at_goal = features::project(
            &pinhole,
            &world_from_goal.inverse(),
            &marker.corners_in_world(),
        );
        let params = Params {
            ibvs: scene.ibvs.clone(),
            servo: scene.servo,
            supervisor: scene.supervisor.clone(),
            handover: scene.handover.clone(),
            phase: scene.dmp.phase,
            resume: scene.dmp.resume,
            epsilon_2: scene.dmp.epsilon_2,
            focal_px: pinhole.fx,
            controller,
        };
        let goal = Goal {
            s_star: at_goal.s,
            z_star: at_goal.depths,
            goal_from_target: world_from_goal.inverse() * marker.world_from_marker,
        };
        let plant = Plant::new(&scene, world);
        let start = plant.read();
        let measurement = features::measure(
            plant.world(),
            &pinhole,
            &marker.corners_in_world(),
            &start.world_from_camera,
        );
        let square_pose = match scene.servo.needs_pose() {
            true => Some(SquarePose::new(&pinhole, &marker)?),
            false => None,
        };
        let vision = vision(&scene, &pinhole)?;
        let sensing = Sensing::new(&scene, pinhole, vision, square_pose, measurement);
        Ok(Self {
            target: Target {
                world_from_dmp_goal: world_from_dmp_goal(&scene, &marker),
                marker_from_goal: marker_from_goal(&scene),
                marker,
            },
            controller: SwitchedController::new(params, weights, goal)?,
            plant,
            sensing,
            step: 0,
            scene,
        })
    }
}

/// The renderer, detector and trust gates of the `detected` feature source (none for
/// `projected`).
fn vision(scene: &Scene, pinhole: &Pinhole) -> Result<Option<Vision>, VisionError> {
    if scene.features == FeatureSource::Projected {
        return Ok(None);
    }
    let marker = Marker::from(&scene.marker);
    let v = &scene.vision;
    let detector = Detector::new(pinhole, &marker, v.distortion, v.corner_refinement)?;
    let gates = TrustGates::new(
        &v.trust,
        pinhole,
        &marker,
        detector.dictionary(),
        v.distortion,
        detector.subpix_window(),
    )?;
    let degradation = Degradation {
        noise_sigma: v.noise_sigma,
        blur_sigma: v.blur_sigma,
        brightness: v.brightness,
        distortion: v.distortion,
        seed: v.seed,
    };
    let renderer = Renderer::new(pinhole, &marker, detector.dictionary(), degradation)?;
    Ok(Some(Vision {
        frame: renderer.blank_frame()?,
        renderer,
        detector,
        gates,
        track: (v.search == Search::Track).then(|| Track::new(v.find_scale)),
    }))
}
