//! The simulated world: rapier physics holding the arm, the table, obstacles and occluders.
//!
//! This is the only module that touches the physics engine's math types; everything it hands
//! out is nalgebra `f64` (see [`convert`]).

pub mod arm;
pub mod convert;
pub mod free_camera;
mod surfaces;
pub mod visual;

pub use surfaces::Surface;

use crate::scene::Scene;
use arm::{Arm, ArmError, JointVector};
use convert::{glam_from_vector, isometry_from_pose, pose_from_isometry};
use dmp_ibvs_control::pose::placed;
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use parry3d::query::Ray;
use rapier3d::prelude::*;

/// What an environment collider stands for.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// The table top the marker lies on.
    Table,
    /// A static obstacle box.
    Obstacle,
    /// An occluder, present only during its time windows.
    Occluder {
        /// `[start, end)` windows, seconds.
        windows: Vec<[f64; 2]>,
    },
}

/// A named collider that is not part of the arm.
#[derive(Debug, Clone)]
pub struct Fixture {
    /// Scene name, used for the entity path.
    pub name: String,
    /// What it is.
    pub role: Role,
    /// Its collider.
    pub collider: ColliderHandle,
    /// Full extents, metres.
    pub size: Vector3<f64>,
}

impl Fixture {
    /// Whether it is an occluder.
    pub fn is_occluder(&self) -> bool {
        matches!(self.role, Role::Occluder { .. })
    }

    /// Whether the fixture exists at time `t` (occluders come and go).
    pub fn is_present(&self, t: f64) -> bool {
        match &self.role {
            Role::Occluder { windows } => windows.iter().any(|w| (w[0]..w[1]).contains(&t)),
            Role::Table | Role::Obstacle => true,
        }
    }
}

/// The physics world and the arm in it.
pub struct World {
    physics: PhysicsWorld,
    /// The arm.
    pub arm: Arm,
    /// Whether the arm is in the scene (the free camera plant has none: its colliders neither
    /// hide nor appear in frames, and it is not drawn).
    pub arm_present: bool,
    /// Table, obstacles and occluders.
    pub fixtures: Vec<Fixture>,
    /// Simulated time, seconds (`physics_steps / physics_hz`, free of accumulated rounding).
    pub time: f64,
    physics_steps: u64,
    /// The robot `base` frame in world.
    pub world_from_base: Isometry3<f64>,
    physics_hz: f64,
}

/// The physics' state copied whole (a snapshot of the world, issue 30): the bodies, colliders,
/// joints, islands and both collision phases with their contact caches; the pipelines and the
/// CCD solver, rapier's workspaces that hold no state between steps, start fresh (a fresh
/// pipeline also drops the joint set's selection memo, which points into the old one's buffer).
impl Clone for World {
    fn clone(&self) -> Self {
        let p = &self.physics;
        Self {
            physics: PhysicsWorld {
                gravity: p.gravity,
                integration_parameters: p.integration_parameters,
                islands: p.islands.clone(),
                broad_phase: p.broad_phase.clone(),
                narrow_phase: p.narrow_phase.clone(),
                bodies: p.bodies.clone(),
                colliders: p.colliders.clone(),
                impulse_joints: p.impulse_joints.clone(),
                multibody_joints: p.multibody_joints.clone(),
                soft_bodies: p.soft_bodies.clone(),
                ..PhysicsWorld::default()
            },
            arm: self.arm.clone(),
            arm_present: self.arm_present,
            fixtures: self.fixtures.clone(),
            time: self.time,
            physics_steps: self.physics_steps,
            world_from_base: self.world_from_base,
            physics_hz: self.physics_hz,
        }
    }
}

/// Where the arm stands in a configuration: read from the multibody.
#[derive(Debug, Clone)]
pub struct ArmState {
    /// q, rad.
    pub q: JointVector,
    /// q̇, rad/s.
    pub qdot: JointVector,
    /// T_c^w.
    pub world_from_camera: Isometry3<f64>,
    /// 6×n Jacobian, world axes, camera origin (n actuated joints).
    pub jacobian: nalgebra::Matrix6xX<f64>,
}

impl World {
    /// Build the world of a scene with the arm at its initial configuration.
    pub fn new(scene: &Scene) -> Result<Self, ArmError> {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = (1.0 / scene.rates.physics_hz) as f32;
        physics.integration_parameters.num_solver_iterations = scene.rates.solver_iterations;
        let world_from_base = scene.robot.world_from_base();
        let chain = crate::scene::chain::read(&scene.robot)?;
        let arm = Arm::load(
            &chain,
            &scene.robot.urdf,
            pose_from_isometry(&world_from_base),
            scene.robot.link_from_camera(),
            &mut physics,
        )?;
        let mut fixtures = Vec::new();
        let table_center = Vector3::from(scene.table.top_center)
            - Vector3::new(0.0, 0.0, scene.table.size[2] / 2.0);
        fixtures.push(add_box(
            &mut physics,
            "table",
            Role::Table,
            &Isometry3::from_parts(Translation3::from(table_center), Default::default()),
            Vector3::from(scene.table.size),
            false,
        ));
        for b in &scene.obstacles {
            fixtures.push(add_box(
                &mut physics,
                &b.name,
                Role::Obstacle,
                &placed(b.center, b.rpy),
                Vector3::from(b.size),
                false,
            ));
        }
        for o in &scene.occluders {
            fixtures.push(add_box(
                &mut physics,
                &o.name,
                Role::Occluder {
                    windows: o.windows.clone(),
                },
                &placed(o.center, o.rpy),
                Vector3::from(o.size),
                true,
            ));
        }
        let mut world = Self {
            physics,
            arm,
            arm_present: true,
            fixtures,
            time: 0.0,
            physics_steps: 0,
            world_from_base,
            physics_hz: scene.rates.physics_hz,
        };
        world.set_configuration(&JointVector::from_column_slice(&scene.robot.initial_q));
        Ok(world)
    }

    /// Put the arm at rest in configuration `q` (its kinematics updated).
    pub fn set_configuration(&mut self, q: &JointVector) {
        self.arm.set_configuration(&mut self.physics, q);
    }

    /// Read the arm: joints, camera pose and Jacobian. The multibody's kinematics are current:
    /// [`Self::set_configuration`] updates them, and each physics step ends with them.
    pub fn arm_state(&self) -> ArmState {
        ArmState {
            q: self.arm.joint_positions(&self.physics),
            qdot: self.arm.joint_velocities(&self.physics),
            world_from_camera: self.arm.world_from_camera(&self.physics),
            jacobian: self.arm.camera_jacobian(&self.physics),
        }
    }

    /// Command joint velocities and advance the physics `steps` steps.
    pub fn step(&mut self, qdot: &JointVector, steps: usize) {
        self.arm.command_velocities(&mut self.physics, qdot);
        for _ in 0..steps {
            self.physics.step();
            self.physics_steps += 1;
        }
        self.time = self.physics_steps as f64 / self.physics_hz;
    }

    /// Advance time by `steps` physics steps without stepping the physics (the free camera
    /// moves by itself; the fixtures only come and go).
    pub fn advance_time(&mut self, steps: usize) {
        self.physics_steps += steps as u64;
        self.time = self.physics_steps as f64 / self.physics_hz;
    }

    /// Whether the world has an occluder of that name.
    pub fn has_occluder(&self, name: &str) -> bool {
        self.fixtures
            .iter()
            .any(|f| f.name == name && matches!(f.role, Role::Occluder { .. }))
    }

    /// From now on, an occluder held at `world_from_box` (`present`), or taken away: a sheet
    /// held over the marker by hand. Returns whether the scene has an occluder of that name.
    pub fn hold_occluder(
        &mut self,
        name: &str,
        world_from_box: &Isometry3<f64>,
        present: bool,
    ) -> bool {
        let now = self.time;
        let Some(fixture) = self.fixtures.iter_mut().find(|f| f.name == name) else {
            return false;
        };
        let Role::Occluder { windows } = &mut fixture.role else {
            return false;
        };
        if present {
            if let Some(collider) = self.physics.colliders.get_mut(fixture.collider) {
                collider.set_position(pose_from_isometry(world_from_box));
            }
            windows.push([now, f64::INFINITY]);
        } else {
            for window in windows.iter_mut().filter(|w| w[1] > now) {
                window[1] = now.max(window[0]);
            }
        }
        true
    }

    /// Pose of a rigid body in world.
    pub fn body_pose(&self, body: RigidBodyHandle) -> Option<Isometry3<f64>> {
        self.physics
            .bodies
            .get(body)
            .map(|b| isometry_from_pose(b.position()))
    }

    /// A collider's shape and its pose in world.
    pub fn collider(&self, handle: ColliderHandle) -> Option<(&dyn Shape, Isometry3<f64>)> {
        self.physics
            .colliders
            .get(handle)
            .map(|c| (c.shape(), isometry_from_pose(c.position())))
    }

    /// A collider's pose relative to its parent body.
    pub fn collider_in_body(&self, handle: ColliderHandle) -> Option<Isometry3<f64>> {
        self.physics.colliders.get(handle).map(|c| {
            c.position_wrt_parent()
                .map_or_else(Isometry3::identity, isometry_from_pose)
        })
    }

    /// Distance along the segment `from → to` to the first collider present at the current time
    /// that it hits, skipping the colliders of `skip_body`; `None` when the segment is clear.
    pub fn first_hit(
        &self,
        from: &Point3<f64>,
        to: &Point3<f64>,
        skip_body: RigidBodyHandle,
    ) -> Option<f64> {
        let direction = to - from;
        let length = direction.norm();
        if length <= 0.0 {
            return None;
        }
        // parry3d's ray cast against each collider's shape at its pose (the same parry3d that
        // rapier builds on).
        let ray = Ray::new(
            glam_from_vector(&from.coords),
            glam_from_vector(&(direction / length)),
        );
        // The fixtures present, and the arm's links but `skip_body` when the arm is in the
        // scene: each looked up by its handle, not searched for among all the colliders.
        let fixtures = self.fixtures.iter().filter(|f| f.is_present(self.time));
        let links = self
            .arm
            .links
            .iter()
            .filter(|link| self.arm_present && link.body != skip_body);
        fixtures
            .map(|f| f.collider)
            .chain(links.flat_map(|link| link.colliders.iter().copied()))
            .filter_map(|handle| self.physics.colliders.get(handle))
            .filter_map(|c| c.shape().cast_ray(c.position(), &ray, length as f32, true))
            .map(f64::from)
            .reduce(f64::min)
    }
}

fn add_box(
    physics: &mut PhysicsWorld,
    name: &str,
    role: Role,
    world_from_box: &Isometry3<f64>,
    size: Vector3<f64>,
    sensor: bool,
) -> Fixture {
    let half = size / 2.0;
    let collider = ColliderBuilder::cuboid(half.x as f32, half.y as f32, half.z as f32)
        .position(pose_from_isometry(world_from_box))
        .sensor(sensor)
        .build();
    Fixture {
        name: name.to_owned(),
        role,
        collider: physics.colliders.insert(collider),
        size,
    }
}
