//! The URDF's visual geometry, for drawing the robot the scene loads: boxes, cylinders,
//! spheres and capsules as primitives; meshes in the formats the Rerun viewer reads itself
//! (STL, OBJ, glTF and GLB). A link without visuals is drawn from its collision shapes.

use super::arm::Link;
use dmp_ibvs_control::pose::placed;
use nalgebra::{Isometry3, Vector3};
use rapier3d_urdf::urdf_rs::{self, JointType, Robot};
use std::path::{Path, PathBuf};

/// The mesh formats drawn, by file extension (lower case).
pub const MESH_FORMATS: [&str; 4] = ["stl", "obj", "gltf", "glb"];

/// One visual shape of a link, in its body's frame.
#[derive(Debug, Clone)]
pub struct Visual {
    /// The shape's frame in the link's body frame.
    pub body_from_shape: Isometry3<f64>,
    /// The shape.
    pub shape: VisualShape,
    /// Its colour, RGBA in [0, 1], when the URDF gives one.
    pub rgba: Option<[f64; 4]>,
}

/// A visual shape, in its own frame (URDF conventions: cylinders and capsules along z).
#[derive(Debug, Clone)]
pub enum VisualShape {
    /// A box of full extents `size`, metres.
    Box {
        /// Full extents.
        size: Vector3<f64>,
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Length, metres.
        length: f64,
    },
    /// A capsule along z (`length` between the centres of its end caps).
    Capsule {
        /// Radius, metres.
        radius: f64,
        /// Length, metres.
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, metres.
        radius: f64,
    },
    /// A mesh file in one of [`MESH_FORMATS`], scaled per axis.
    Mesh {
        /// The file, resolved against the URDF's folder.
        path: PathBuf,
        /// Scale per axis.
        scale: Vector3<f64>,
    },
    /// A mesh the viewer cannot draw (another format, or a `package://` path), kept to be
    /// named in a warning.
    Unsupported {
        /// The URDF's file name for it.
        filename: String,
    },
}

/// Give each link in `links` the visuals of its URDF link and of the fixed frames the loader
/// folded into it.
pub fn attach(description: &Robot, urdf_dir: &Path, links: &mut [Link]) {
    for urdf_link in &description.links {
        let Some((index, body_from_link)) = frame_in_body(description, links, &urdf_link.name)
        else {
            continue;
        };
        for visual in &urdf_link.visual {
            let rgba = visual
                .material
                .as_ref()
                .and_then(|m| material_colour(description, m));
            links[index].visuals.push(Visual {
                body_from_shape: body_from_link * origin(&visual.origin),
                shape: shape(&visual.geometry, urdf_dir),
                rgba,
            });
        }
    }
}

/// The link of `links` whose body carries URDF link `name` (itself, or for a frame the loader
/// folded into its parent, the nearest ancestor through fixed joints), and `name`'s frame in
/// that body; `None` when none does.
pub fn frame_in_body(
    description: &Robot,
    links: &[Link],
    name: &str,
) -> Option<(usize, Isometry3<f64>)> {
    let mut frame = name;
    let mut body_from_frame = Isometry3::identity();
    // At most one step per joint: a cycle in a malformed URDF ends the walk.
    for _ in 0..=description.joints.len() {
        if let Some(index) = links.iter().position(|l| l.name == frame) {
            return Some((index, body_from_frame));
        }
        let joint = description.joints.iter().find(|j| j.child.link == frame)?;
        if joint.joint_type != JointType::Fixed {
            return None;
        }
        body_from_frame = origin(&joint.origin) * body_from_frame;
        frame = &joint.parent.link;
    }
    None
}

/// A URDF `<origin>` as an isometry.
fn origin(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    placed(*pose.xyz, *pose.rpy)
}

fn material_colour(description: &Robot, material: &urdf_rs::Material) -> Option<[f64; 4]> {
    let named = || {
        description
            .materials
            .iter()
            .find(|m| m.name == material.name)
            .and_then(|m| m.color.as_ref())
    };
    material.color.as_ref().or_else(named).map(|c| *c.rgba)
}

fn shape(geometry: &urdf_rs::Geometry, urdf_dir: &Path) -> VisualShape {
    match geometry {
        urdf_rs::Geometry::Box { size } => VisualShape::Box {
            size: Vector3::from(**size),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => VisualShape::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => VisualShape::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => VisualShape::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let local = filename.strip_prefix("file://").unwrap_or(filename);
            let extension = Path::new(local)
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase);
            let drawable = extension.is_some_and(|e| MESH_FORMATS.contains(&e.as_str()));
            if drawable && !local.contains("://") {
                VisualShape::Mesh {
                    path: urdf_dir.join(local),
                    scale: scale.map_or_else(|| Vector3::repeat(1.0), |s| Vector3::from(*s)),
                }
            } else {
                VisualShape::Unsupported {
                    filename: filename.clone(),
                }
            }
        }
    }
}
