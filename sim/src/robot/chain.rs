//! An arm's chain from a URDF: the static base (the URDF's root and the links fixed to
//! it), the revolute joints from the base link to a flange link, each moving the body
//! MuJoCo would make of its child link (the child and every link joined to it by fixed
//! joints, inertials and shapes merged), and the flange's place on the last body.

use nalgebra::{Isometry3, Matrix3, Point3, Unit, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

/// A primitive shape; sizes as MuJoCo takes them (half extents, half lengths).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geometry {
    /// A box of these half extents, m.
    Box {
        /// Half extents, m.
        half_m: [f64; 3],
    },
    /// A cylinder along its z axis.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Half length, m.
        half_length_m: f64,
    },
    /// A capsule along its z axis (the length is the cylinder's, without the caps).
    Capsule {
        /// Radius, m.
        radius_m: f64,
        /// Half length, m.
        half_length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
}

/// A URDF `collision` (it touches the world and the person) or `visual` (it is only seen).
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// The element's `name`, if it has one (the scene's geom name).
    pub name: Option<String>,
    /// Collision geometry (true) or visual only.
    pub collides: bool,
    /// Its frame in the body's frame.
    pub body_from_shape: Isometry3<f64>,
    /// What it is.
    pub geometry: Geometry,
    /// The visual's material colour, if it names one.
    pub rgba: Option<[f64; 4]>,
}

/// A rigid body of the arm: links joined by fixed joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The URDF links it merges, the body's own link first.
    pub links: Vec<String>,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the body's frame (its own link's frame), m.
    pub com_m: Vector3<f64>,
    /// Inertia about the centre of mass in the body's axes, kg m^2.
    pub inertia_kg_m2: Matrix3<f64>,
    /// Collision and visual shapes of all its links.
    pub shapes: Vec<Shape>,
}

/// One revolute joint of the chain and the body it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// URDF joint name.
    pub name: String,
    /// The joint frame at q = 0 in the previous body's frame (the base link's for the
    /// first joint), fixed joints in between folded in.
    pub parent_from_joint: Isometry3<f64>,
    /// Rotation axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Position limits, rad (`None`: continuous).
    pub range_rad: Option<[f64; 2]>,
    /// Viscous damping, N m s / rad.
    pub damping: f64,
    /// Coulomb friction, N m.
    pub friction_nm: f64,
    /// Torque limit (`limit effort`), N m.
    pub effort_nm: f64,
    /// Velocity limit (`limit velocity`), rad/s.
    pub velocity_rad_per_s: f64,
    /// The body it moves.
    pub body: Body,
}

/// The arm, base to flange.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The static body the arm stands on: the URDF's root link and the links fixed to it
    /// (the base link among them). It may have no mass.
    pub base: Body,
    /// The base link's frame in the static body's frame.
    pub root_from_base: Isometry3<f64>,
    /// The base link.
    pub base_link: String,
    /// The revolute joints, base to flange.
    pub joints: Vec<ChainJoint>,
    /// The flange link's frame in the last body's frame.
    pub last_from_flange: Isometry3<f64>,
}

/// A URDF `origin` as an isometry (rpy: fixed-axis roll about x, pitch about y, yaw
/// about z, which is nalgebra's Euler convention).
fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    super::isometry(p.xyz.0, p.rpy.0)
}

type Problem = (String, String);

impl Chain {
    /// The chain of `robot` from `base` to `flange` (both links of it). Errors are
    /// (element, problem).
    pub fn between(robot: &urdf_rs::Robot, base: &str, flange: &str) -> Result<Chain, Problem> {
        let parent_joint: BTreeMap<&str, &urdf_rs::Joint> = robot.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
        // Up from the flange to the base.
        let mut path = Vec::new();
        let mut link = flange;
        while link != base {
            let joint = parent_joint.get(link).ok_or_else(|| (format!("link {flange}"), format!("is not below the base link `{base}`")))?;
            path.push(*joint);
            link = joint.parent.link.as_str();
            if path.len() > robot.joints.len() {
                return Err(("robot".into(), "its joints form a loop".into()));
            }
        }
        path.reverse();
        let (base_body, root_from_base) = static_base(robot, base)?;
        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        for joint in path {
            match joint.joint_type {
                urdf_rs::JointType::Fixed => pending *= pose(&joint.origin),
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let axis = Vector3::from(joint.axis.xyz.0);
                    let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| (format!("joint {}", joint.name), "has a zero axis".to_string()))?;
                    let range_rad = (joint.joint_type == urdf_rs::JointType::Revolute).then_some([joint.limit.lower, joint.limit.upper]);
                    if let Some([lo, hi]) = range_rad
                        && !(lo.is_finite() && hi.is_finite() && lo <= hi)
                    {
                        return Err((format!("joint {}", joint.name), format!("limit [{lo}, {hi}] is not a range")));
                    }
                    let dynamics = joint.dynamics.clone().unwrap_or_default();
                    let body = body(robot, &joint.child.link, true).map_err(|problem| (format!("link {}", joint.child.link), problem))?;
                    joints.push(ChainJoint {
                        name: joint.name.clone(),
                        parent_from_joint: pending * pose(&joint.origin),
                        axis,
                        range_rad,
                        damping: dynamics.damping,
                        friction_nm: dynamics.friction,
                        effort_nm: joint.limit.effort,
                        velocity_rad_per_s: joint.limit.velocity,
                        body,
                    });
                    pending = Isometry3::identity();
                }
                _ => {
                    return Err((
                        format!("joint {}", joint.name),
                        format!("is {:?}: an arm's chain has revolute (or continuous) and fixed joints only", joint.joint_type),
                    ));
                }
            }
        }
        Ok(Chain { base: base_body, root_from_base, base_link: base.to_string(), joints, last_from_flange: pending })
    }

    /// The flange's pose in the base link's frame at joint positions `q_rad` (one per
    /// joint, base first).
    pub fn base_from_flange(&self, q_rad: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (joint, q) in self.joints.iter().zip(q_rad) {
            t = t * joint.parent_from_joint * UnitQuaternion::from_axis_angle(&joint.axis, *q);
        }
        t * self.last_from_flange
    }
}

/// The URDF's root link merged with the links fixed to it, and the base link's frame in
/// it: the base must be fixed to the root (a mobile base or torso joint is not simulated).
fn static_base(robot: &urdf_rs::Robot, base: &str) -> Result<(Body, Isometry3<f64>), Problem> {
    let children: Vec<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let roots: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).filter(|l| !children.contains(l)).collect();
    let [root] = roots[..] else {
        return Err(("robot".into(), format!("has {} root links ({}): a URDF is one tree", roots.len(), roots.join(", "))));
    };
    let (body, frames) = merged(robot, root, false).map_err(|problem| (format!("link {root}"), problem))?;
    let root_from_base = frames
        .get(base)
        .copied()
        .ok_or_else(|| (format!("link {base}"), format!("is not fixed to the URDF's root `{root}`: the arm's base must stand still")))?;
    Ok((body, root_from_base))
}

/// The body of `link`: it and every link joined to it by fixed joints, with merged
/// inertial and shapes; an error when `needs_mass` and it has no mass.
fn body(robot: &urdf_rs::Robot, link: &str, needs_mass: bool) -> Result<Body, String> {
    merged(robot, link, needs_mass).map(|(body, _)| body)
}

fn geometry(g: &urdf_rs::Geometry) -> Result<Geometry, String> {
    Ok(match *g {
        urdf_rs::Geometry::Box { size } => Geometry::Box { half_m: size.0.map(|v| 0.5 * v) },
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder { radius_m: radius, half_length_m: 0.5 * length },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule { radius_m: radius, half_length_m: 0.5 * length },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius_m: radius },
        urdf_rs::Geometry::Mesh { ref filename, .. } => {
            return Err(format!("has a mesh ({filename}): give the arm primitive shapes (box, cylinder, capsule, sphere)"));
        }
    })
}

fn shapes_of(link: &urdf_rs::Link, frame: &Isometry3<f64>) -> Result<Vec<Shape>, String> {
    let mut shapes = Vec::new();
    let sized = |g: Geometry| {
        let sizes: Vec<f64> = match g {
            Geometry::Box { half_m } => half_m.to_vec(),
            Geometry::Cylinder { radius_m, half_length_m } | Geometry::Capsule { radius_m, half_length_m } => vec![radius_m, half_length_m],
            Geometry::Sphere { radius_m } => vec![radius_m],
        };
        if sizes.iter().all(|v| v.is_finite() && *v > 0.0) {
            Ok(g)
        } else {
            Err(format!("has a shape of size {sizes:?}: sizes must be > 0"))
        }
    };
    for c in &link.collision {
        let g = sized(geometry(&c.geometry)?)?;
        shapes.push(Shape { name: c.name.clone(), collides: true, body_from_shape: frame * pose(&c.origin), geometry: g, rgba: None });
    }
    for v in &link.visual {
        let g = sized(geometry(&v.geometry)?)?;
        let rgba = v.material.as_ref().and_then(|m| m.color.as_ref()).map(|c| c.rgba.0);
        shapes.push(Shape { name: v.name.clone(), collides: false, body_from_shape: frame * pose(&v.origin), geometry: g, rgba });
    }
    Ok(shapes)
}

/// `link` merged with the links fixed below it, and each merged link's frame in it.
fn merged(robot: &urdf_rs::Robot, link: &str, needs_mass: bool) -> Result<(Body, BTreeMap<String, Isometry3<f64>>), String> {
    let find =
        |name: &str| robot.links.iter().find(|l| l.name == name).ok_or_else(|| format!("`{name}` is named by a joint but is not a link"));
    let mut links = vec![(link.to_string(), Isometry3::identity())];
    let mut i = 0;
    while let Some((name, frame)) = links.get(i).cloned() {
        for j in robot.joints.iter().filter(|j| j.parent.link == name && j.joint_type == urdf_rs::JointType::Fixed) {
            links.push((j.child.link.clone(), frame * pose(&j.origin)));
        }
        i += 1;
    }
    let (mut mass_kg, mut moment, mut shapes) = (0.0, Vector3::zeros(), Vec::new());
    // Each massive link's mass, centre and inertia, all in the body's frame.
    let mut parts = Vec::new();
    for (name, frame) in &links {
        let l = find(name)?;
        shapes.extend(shapes_of(l, frame).map_err(|problem| format!("(its link `{name}`) {problem}"))?);
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m >= 0.0) {
            return Err(format!("`{name}` has mass {m}"));
        }
        if m == 0.0 {
            continue;
        }
        let i = &l.inertial.inertia;
        let about_com = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
        let inertial = frame * pose(&l.inertial.origin);
        let r = inertial.rotation.to_rotation_matrix();
        let centre = (inertial * Point3::origin()).coords;
        mass_kg += m;
        moment += m * centre;
        parts.push((m, centre, r.matrix() * about_com * r.matrix().transpose()));
    }
    if needs_mass && mass_kg <= 0.0 {
        let names: Vec<&str> = links.iter().map(|(n, _)| n.as_str()).collect();
        return Err(format!(
            "has no inertial (mass 0, with the links fixed to it: {}): every body a joint moves needs mass",
            names.join(", ")
        ));
    }
    let com_m = if mass_kg > 0.0 { moment / mass_kg } else { Vector3::zeros() };
    // Parallel axes: each part's inertia moved from its own centre to the body's.
    let mut inertia_kg_m2 = Matrix3::zeros();
    for (m, centre, inertia) in parts {
        let d: Vector3<f64> = centre - com_m;
        inertia_kg_m2 += inertia + m * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
    }
    let body = Body { links: links.iter().map(|(n, _)| n.clone()).collect(), mass_kg, com_m, inertia_kg_m2, shapes };
    Ok((body, links.into_iter().collect()))
}
