//! A URDF checked as a scene is, before anything simulates it: every number finite and in
//! range, masses and inertias physical, axes normalisable, names unique, the links one tree, and
//! the meshes it names present. Each defect names its link or joint and, where the text shows
//! it, the line.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rapier3d_urdf::urdf_rs::{Geometry, Inertial, Joint, JointType, Link, Pose, Robot};
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::Path;

/// The largest offset an origin may have, m: a serial arm's offsets are metres, and the physics
/// runs in f32.
pub const MAX_OFFSET: f64 = 1e3;

/// The largest angle an origin's roll, pitch or yaw may have, rad: only its value modulo 2π
/// matters, and beyond this the f32 physics keeps it to worse than 1e-4 rad.
pub const MAX_ANGLE: f64 = 1e3;

/// The largest magnitude any number may have: the physics runs in f32, and a mass or an inertia
/// of 1e300 passes every other check to become infinite there.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// The shortest joint axis that is normalised rather than refused.
pub const MIN_AXIS: f64 = 1e-3;

/// How far a principal moment may exceed the sum of the other two, relative to the largest
/// (a rounding margin for tensors written with few digits).
const TRIANGLE_SLACK: f64 = 1e-6;

/// The part of a URDF a defect is in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Element {
    /// A `<link>`, by name.
    Link(String),
    /// A `<joint>`, by name.
    Joint(String),
    /// The `<robot>` as a whole.
    Robot,
}

impl fmt::Display for Element {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Link(name) => write!(f, "link `{name}`"),
            Self::Joint(name) => write!(f, "joint `{name}`"),
            Self::Robot => f.write_str("the robot"),
        }
    }
}

/// What is wrong in one element of a URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct Defect {
    /// Where.
    pub element: Element,
    /// The 1-based line of the element's opening tag, when the text shows it.
    pub line: Option<usize>,
    /// What, with the value.
    pub problem: String,
}

impl fmt::Display for Defect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: {}: {}", self.element, self.problem),
            None => write!(f, "{}: {}", self.element, self.problem),
        }
    }
}

/// Check `robot`, parsed from `text` in folder `dir` (where relative meshes are), and normalise
/// its joints' axes.
pub fn check(robot: &mut Robot, text: &str, dir: &Path) -> Result<(), Defect> {
    let defect = |element: Element, occurrence: usize, problem: String| {
        let line = match &element {
            Element::Link(name) => line_of(text, "link", name, occurrence),
            Element::Joint(name) => line_of(text, "joint", name, occurrence),
            Element::Robot => None,
        };
        Defect {
            element,
            line,
            problem,
        }
    };
    let twice = "is defined more than once".to_owned();
    if let Some((name, occurrence)) = repeated(robot.links.iter().map(|l| l.name.as_str())) {
        return Err(defect(Element::Link(name), occurrence, twice));
    }
    if let Some((name, occurrence)) = repeated(robot.joints.iter().map(|j| j.name.as_str())) {
        return Err(defect(Element::Joint(name), occurrence, twice));
    }
    for link in &robot.links {
        check_link(link, dir).map_err(|p| defect(Element::Link(link.name.clone()), 1, p))?;
    }
    for joint in &mut robot.joints {
        check_joint(joint).map_err(|p| defect(Element::Joint(joint.name.clone()), 1, p))?;
    }
    check_tree(robot).map_err(|(element, problem)| defect(element, 1, problem))
}

/// Every value finite and within ±[`MAX_MAGNITUDE`].
fn finite(what: &str, values: &[f64]) -> Result<(), String> {
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(format!("{what} has the non-finite value {v}"));
    }
    match values.iter().find(|v| v.abs() > MAX_MAGNITUDE) {
        Some(v) => Err(format!(
            "{what} has {v:e}, beyond ±{MAX_MAGNITUDE:e} (the physics runs in f32)"
        )),
        None => Ok(()),
    }
}

fn check_pose(what: &str, pose: &Pose) -> Result<(), String> {
    finite(&format!("{what} xyz"), &pose.xyz[..])?;
    finite(&format!("{what} rpy"), &pose.rpy[..])?;
    if let Some(v) = pose.xyz.iter().find(|v| v.abs() > MAX_OFFSET) {
        return Err(format!("{what} xyz has {v:e} m, beyond ±{MAX_OFFSET} m"));
    }
    if let Some(v) = pose.rpy.iter().find(|v| v.abs() > MAX_ANGLE) {
        return Err(format!("{what} rpy has {v:e} rad, beyond ±{MAX_ANGLE} rad"));
    }
    Ok(())
}

fn check_link(link: &Link, dir: &Path) -> Result<(), String> {
    check_inertial(&link.inertial)?;
    for visual in &link.visual {
        check_pose("a <visual> origin", &visual.origin)?;
        check_geometry("a <visual>", &visual.geometry, dir)?;
    }
    for collision in &link.collision {
        check_pose("a <collision> origin", &collision.origin)?;
        check_geometry("a <collision>", &collision.geometry, dir)?;
    }
    Ok(())
}

/// A mass of 0 with no inertia is a frame without dynamics (a link without `<inertial>`);
/// otherwise the mass is positive and the inertia tensor positive definite within the
/// triangle inequality.
fn check_inertial(inertial: &Inertial) -> Result<(), String> {
    check_pose("the <inertial> origin", &inertial.origin)?;
    let m = inertial.mass.value;
    let i = &inertial.inertia;
    finite("the mass", &[m])?;
    finite("the inertia", &[i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz])?;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    if m == 0.0 && tensor.iter().all(|v| *v == 0.0) {
        return Ok(());
    }
    if m <= 0.0 {
        return Err(format!("the mass is {m} kg; it must be positive"));
    }
    let mut moments = SymmetricEigen::new(tensor).eigenvalues;
    moments.as_mut_slice().sort_by(|a, b| a.total_cmp(b));
    let tensor_text = format!(
        "ixx {} ixy {} ixz {} iyy {} iyz {} izz {}",
        i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz
    );
    if moments[0] <= 0.0 {
        return Err(format!(
            "the inertia ({tensor_text}) is not positive definite: its smallest principal \
             moment is {:.3e} kg·m²",
            moments[0]
        ));
    }
    if moments[0] + moments[1] < moments[2] * (1.0 - TRIANGLE_SLACK) {
        return Err(format!(
            "the inertia ({tensor_text}) breaks the triangle inequality: principal moments \
             {:.3e} + {:.3e} < {:.3e} kg·m²",
            moments[0], moments[1], moments[2]
        ));
    }
    Ok(())
}

fn check_geometry(what: &str, geometry: &Geometry, dir: &Path) -> Result<(), String> {
    let sizes = |name: &str, values: &[f64]| -> Result<(), String> {
        finite(&format!("{what} {name}"), values)?;
        match values.iter().find(|v| **v < 0.0) {
            Some(v) => Err(format!("{what} {name} has the negative size {v} m")),
            None => Ok(()),
        }
    };
    match geometry {
        Geometry::Box { size } => sizes("box", &size[..]),
        Geometry::Cylinder { radius, length } => sizes("cylinder", &[*radius, *length]),
        Geometry::Capsule { radius, length } => sizes("capsule", &[*radius, *length]),
        Geometry::Sphere { radius } => sizes("sphere", &[*radius]),
        Geometry::Mesh { filename, scale } => {
            if let Some(scale) = scale {
                finite(&format!("{what} mesh scale"), &scale[..])?;
                if scale.contains(&0.0) {
                    return Err(format!("{what} mesh scale {:?} has a zero", &scale[..]));
                }
            }
            let local = filename.strip_prefix("file://").unwrap_or(filename);
            // A `package://` path names a ROS package this workbench cannot resolve: drawn as
            // unsupported (`world::visual`), not refused.
            if !local.contains("://") && !dir.join(local).is_file() {
                return Err(format!(
                    "{what} mesh `{filename}` does not exist (looked for {})",
                    dir.join(local).display()
                ));
            }
            Ok(())
        }
    }
}

fn check_joint(joint: &mut Joint) -> Result<(), String> {
    check_pose("the <origin>", &joint.origin)?;
    let limit = &joint.limit;
    finite(
        "the <limit>",
        &[limit.lower, limit.upper, limit.effort, limit.velocity],
    )?;
    if limit.effort < 0.0 || limit.velocity < 0.0 {
        return Err(format!(
            "the <limit> has a negative effort or velocity (effort {}, velocity {})",
            limit.effort, limit.velocity
        ));
    }
    let bounded = matches!(joint.joint_type, JointType::Revolute | JointType::Prismatic);
    if bounded && limit.lower > limit.upper {
        return Err(format!(
            "the <limit> has lower {} above upper {}",
            limit.lower, limit.upper
        ));
    }
    if let Some(d) = &joint.dynamics {
        finite("<dynamics>", &[d.damping, d.friction])?;
        if d.damping < 0.0 || d.friction < 0.0 {
            return Err(format!(
                "<dynamics> has a negative damping or friction (damping {}, friction {})",
                d.damping, d.friction
            ));
        }
    }
    let moves = !matches!(joint.joint_type, JointType::Fixed | JointType::Floating);
    if moves {
        let axis = Vector3::from(*joint.axis.xyz);
        finite("the <axis>", axis.as_slice())?;
        let length = axis.norm();
        if length < MIN_AXIS {
            return Err(format!(
                "the <axis> {:?} has length {length}, too short to give a direction \
                 (at least {MIN_AXIS})",
                &axis.as_slice()
            ));
        }
        let unit = axis / length;
        joint.axis.xyz.0 = [unit.x, unit.y, unit.z];
    }
    Ok(())
}

/// The links are one tree: each joint joins two different links that exist, no link hangs from
/// two joints, and every link is reached from the one root.
fn check_tree(robot: &Robot) -> Result<(), (Element, String)> {
    let links: HashSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    let mut parent_of: HashMap<&str, &str> = HashMap::new();
    for joint in &robot.joints {
        let element = || Element::Joint(joint.name.clone());
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains(link.as_str()) {
                return Err((
                    element(),
                    format!("its {role} link `{link}` is not defined"),
                ));
            }
        }
        if joint.parent.link == joint.child.link {
            return Err((
                element(),
                format!("joins link `{}` to itself", joint.child.link),
            ));
        }
        if let Some(other) = parent_of.insert(&joint.child.link, &joint.name) {
            return Err((
                element(),
                format!(
                    "its child link `{}` already hangs from joint `{other}`: the links must form \
                     a tree",
                    joint.child.link
                ),
            ));
        }
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|name| !parent_of.contains_key(name))
        .collect();
    let [root] = roots.as_slice() else {
        return Err((
            Element::Robot,
            format!(
                "has {} root links ({}); a serial arm has one",
                roots.len(),
                roots.join(", ")
            ),
        ));
    };
    let mut reached = HashSet::from([*root]);
    let mut frontier = vec![*root];
    while let Some(link) = frontier.pop() {
        for joint in robot.joints.iter().filter(|j| j.parent.link == link) {
            if reached.insert(&joint.child.link) {
                frontier.push(&joint.child.link);
            }
        }
    }
    match robot
        .links
        .iter()
        .find(|l| !reached.contains(l.name.as_str()))
    {
        Some(link) => Err((
            Element::Link(link.name.clone()),
            format!("is not reached from the root link `{root}`: its joints form a cycle"),
        )),
        None => Ok(()),
    }
}

/// The first name that comes again, and which occurrence (≥ 2) that is.
fn repeated<'a>(names: impl Iterator<Item = &'a str>) -> Option<(String, usize)> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    names.into_iter().find_map(|name| {
        let count = seen.entry(name).or_insert(0);
        *count += 1;
        (*count > 1).then(|| (name.to_owned(), *count))
    })
}

/// The line of the `occurrence`-th opening tag `<tag ... name="name"`, when it is on one line.
fn line_of(text: &str, tag: &str, name: &str, occurrence: usize) -> Option<usize> {
    let open = format!("<{tag}");
    let quoted = [format!("name=\"{name}\""), format!("name='{name}'")];
    text.lines()
        .enumerate()
        .filter(|(_, line)| {
            line.split(&open).skip(1).any(|rest| {
                rest.starts_with(char::is_whitespace) && quoted.iter().any(|q| rest.contains(q))
            })
        })
        .nth(occurrence - 1)
        .map(|(i, _)| i + 1)
}
