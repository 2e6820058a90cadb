//! An arm's chain from a URDF: the revolute joints from a base link to a flange link,
//! each moving the body MuJoCo would make of its child link (the child and every link
//! joined to it by fixed joints, masses merged), and the flange's place on the last body.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

/// A rigid body of the arm: links joined by fixed joints.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The URDF links it merges, the moving joint's child first.
    pub links: Vec<String>,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the body's frame (the moving joint's child frame), m.
    pub com_m: Vector3<f64>,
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
    /// The body it moves.
    pub body: Body,
}

/// The arm, base to flange.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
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
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, pi, ya))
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
                    let body = body(robot, &joint.child.link).map_err(|problem| (format!("link {}", joint.child.link), problem))?;
                    joints.push(ChainJoint {
                        name: joint.name.clone(),
                        parent_from_joint: pending * pose(&joint.origin),
                        axis,
                        range_rad,
                        damping: dynamics.damping,
                        friction_nm: dynamics.friction,
                        body,
                    });
                    pending = Isometry3::identity();
                }
                _ => return Err((format!("joint {}", joint.name), format!("is {:?}: an arm's chain has revolute (or continuous) and fixed joints only", joint.joint_type))),
            }
        }
        Ok(Chain { base_link: base.to_string(), joints, last_from_flange: pending })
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

/// The body of `link`: it and every link joined to it by fixed joints, with merged mass
/// and centre of mass; an error when it has no mass.
fn body(robot: &urdf_rs::Robot, link: &str) -> Result<Body, String> {
    let mass_of = |name: &str| robot.links.iter().find(|l| l.name == name).map(|l| (l.inertial.mass.value, pose(&l.inertial.origin).translation.vector));
    let mut links = vec![(link.to_string(), Isometry3::identity())];
    let mut i = 0;
    while let Some((name, frame)) = links.get(i).cloned() {
        for j in robot.joints.iter().filter(|j| j.parent.link == name && j.joint_type == urdf_rs::JointType::Fixed) {
            links.push((j.child.link.clone(), frame * pose(&j.origin)));
        }
        i += 1;
    }
    let (mut mass_kg, mut moment) = (0.0, Vector3::zeros());
    for (name, frame) in &links {
        let (m, com) = mass_of(name).ok_or_else(|| format!("`{name}` is named by a joint but is not a link"))?;
        if !(m.is_finite() && m >= 0.0) {
            return Err(format!("`{name}` has mass {m}"));
        }
        mass_kg += m;
        moment += m * (frame * nalgebra::Point3::from(com)).coords;
    }
    if mass_kg <= 0.0 {
        let names: Vec<&str> = links.iter().map(|(n, _)| n.as_str()).collect();
        return Err(format!(
            "has no inertial (mass 0, with the links fixed to it: {}): every body a joint moves needs mass",
            names.join(", ")
        ));
    }
    Ok(Body { links: links.into_iter().map(|(n, _)| n).collect(), mass_kg, com_m: moment / mass_kg })
}
