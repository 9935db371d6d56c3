//! The world as the renderer sees it: planar faces of every collider present, shaded by a fixed
//! light from above, with faces turned away from the camera dropped.

use super::convert::isometry_from_pose;
use super::{Role, World};
use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;

/// A planar convex polygon in world with its gray level.
#[derive(Debug, Clone)]
pub struct Surface {
    /// Corners in world, in order around the polygon.
    pub corners: Vec<Point3<f64>>,
    /// Gray level 0–255.
    pub shade: u8,
}

/// Sides of the prism drawn for a cylinder.
const CYLINDER_SIDES: usize = 12;

fn light() -> Vector3<f64> {
    Vector3::new(0.3, 0.2, 1.0).normalize()
}

fn shade(albedo: f64, normal: &Vector3<f64>) -> u8 {
    (albedo * (0.45 + 0.55 * normal.dot(&light()).max(0.0)))
        .round()
        .clamp(0.0, 255.0) as u8
}

/// Faces of a convex solid given by its vertices (in world) and the vertex loops of its faces.
fn faces(
    vertices: &[Point3<f64>],
    loops: &[Vec<usize>],
    albedo: f64,
    eye: &Point3<f64>,
    out: &mut Vec<Surface>,
) {
    let centroid = vertices
        .iter()
        .fold(Vector3::zeros(), |acc, v| acc + v.coords)
        / vertices.len() as f64;
    for face in loops {
        let corners: Vec<Point3<f64>> = face.iter().map(|&i| vertices[i]).collect();
        let center = corners
            .iter()
            .fold(Vector3::zeros(), |acc, v| acc + v.coords)
            / corners.len() as f64;
        let mut normal = (corners[1] - corners[0])
            .cross(&(corners[2] - corners[0]))
            .normalize();
        if normal.dot(&(center - centroid)) < 0.0 {
            normal = -normal;
        }
        if normal.dot(&(eye.coords - center)) > 0.0 {
            out.push(Surface {
                corners,
                shade: shade(albedo, &normal),
            });
        }
    }
}

fn cuboid(
    pose: &Isometry3<f64>,
    half: Vector3<f64>,
    albedo: f64,
    eye: &Point3<f64>,
    out: &mut Vec<Surface>,
) {
    let vertices: Vec<Point3<f64>> = (0..8)
        .map(|i| {
            let sign = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
            pose * Point3::new(sign(1) * half.x, sign(2) * half.y, sign(4) * half.z)
        })
        .collect();
    let loops = vec![
        vec![0, 2, 6, 4],
        vec![1, 3, 7, 5],
        vec![0, 1, 5, 4],
        vec![2, 3, 7, 6],
        vec![0, 1, 3, 2],
        vec![4, 5, 7, 6],
    ];
    faces(&vertices, &loops, albedo, eye, out);
}

/// parry cylinders run along their local y axis.
fn cylinder(
    pose: &Isometry3<f64>,
    half_height: f64,
    radius: f64,
    albedo: f64,
    eye: &Point3<f64>,
    out: &mut Vec<Surface>,
) {
    let n = CYLINDER_SIDES;
    let vertices: Vec<Point3<f64>> = (0..2 * n)
        .map(|i| {
            let angle = std::f64::consts::TAU * (i % n) as f64 / n as f64;
            let y = if i < n { -half_height } else { half_height };
            pose * Point3::new(radius * angle.cos(), y, radius * angle.sin())
        })
        .collect();
    let mut loops: Vec<Vec<usize>> = (0..n)
        .map(|i| vec![i, (i + 1) % n, n + (i + 1) % n, n + i])
        .collect();
    loops.push((0..n).collect());
    loops.push((n..2 * n).collect());
    faces(&vertices, &loops, albedo, eye, out);
}

impl World {
    /// The table's top face, and the faces of everything else present (obstacles, occluders in
    /// their windows, the arm's links), as seen from `eye`.
    pub fn surfaces(&self, eye: &Point3<f64>) -> (Surface, Vec<Surface>) {
        let mut table = None;
        let mut objects = Vec::new();
        let add = |collider: &Collider, albedo: f64, objects: &mut Vec<Surface>| {
            let pose = isometry_from_pose(collider.position());
            if let Some(c) = collider.shape().as_cuboid() {
                let h = c.half_extents;
                cuboid(
                    &pose,
                    Vector3::new(f64::from(h.x), f64::from(h.y), f64::from(h.z)),
                    albedo,
                    eye,
                    objects,
                );
            } else if let Some(c) = collider.shape().as_cylinder() {
                cylinder(
                    &pose,
                    f64::from(c.half_height),
                    f64::from(c.radius),
                    albedo,
                    eye,
                    objects,
                );
            }
        };
        for fixture in &self.fixtures {
            let Some(collider) = self.physics.colliders.get(fixture.collider) else {
                continue;
            };
            match fixture.role {
                Role::Table => {
                    let pose = isometry_from_pose(collider.position());
                    let h = fixture.size / 2.0;
                    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                        .map(|(sx, sy)| pose * Point3::new(sx * h.x, sy * h.y, h.z))
                        .to_vec();
                    table = Some(Surface {
                        corners,
                        shade: shade(130.0, &Vector3::z()),
                    });
                }
                Role::Obstacle => add(collider, 170.0, &mut objects),
                Role::Occluder { .. } if fixture.is_present(self.time) => {
                    add(collider, 240.0, &mut objects)
                }
                Role::Occluder { .. } => {}
            }
        }
        for link in self.arm.links.iter().filter(|_| self.arm_present) {
            for handle in &link.colliders {
                if let Some(collider) = self.physics.colliders.get(*handle) {
                    add(collider, 90.0, &mut objects);
                }
            }
        }
        let table = table.unwrap_or(Surface {
            corners: Vec::new(),
            shade: 0,
        });
        (table, objects)
    }
}
