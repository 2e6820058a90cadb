//! Robots from URDF: a robot is a URDF file plus a small robot TOML that names the arm's
//! chain (base link to flange link) and what the URDF does not carry: where the robot
//! stands, where the utensil and camera mount at the flange, servo gains, the task's rest
//! posture and home pose. [`Robot::load`] reads and checks both once; [`chain::Chain`] is
//! the arm's kinematics, inertials and shapes as MuJoCo will see them (links joined by
//! fixed joints merged into one body); [`build`] adds the arm to a scene's `MjSpec`.

pub mod build;
pub mod chain;

use crate::error::SimError;
use chain::{Chain, Shape};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The number of actuated joints an arm must have from base to flange.
pub const ARM_DOF: usize = 7;

/// Where the URDF's root link stands in the world.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountFile {
    /// Position, world frame, m.
    pub pos_m: [f64; 3],
    /// Heading about the world's z axis, rad.
    #[serde(default)]
    pub yaw_rad: f64,
}

/// The utensil holder at the flange: where the utensil's handle starts and where the
/// wrist camera sits, both in the flange frame (orientations as URDF rpy).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolFile {
    /// The utensil frame's origin (the F/T sensor; x along the handle), m.
    pub utensil_pos_m: [f64; 3],
    /// The utensil frame's roll, pitch, yaw, rad.
    pub utensil_rpy_rad: [f64; 3],
    /// The wrist camera's origin, m (it looks along its x axis).
    pub camera_pos_m: [f64; 3],
    /// The wrist camera's roll, pitch, yaw, rad.
    pub camera_rpy_rad: [f64; 3],
}

/// Joint position servos, one gain per joint of the chain (base first); their torque
/// limits are the URDF's `effort`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoFile {
    /// Position gains, N m / rad.
    pub kp: [f64; ARM_DOF],
    /// Velocity gains, N m s / rad.
    pub kv: [f64; ARM_DOF],
}

/// The robot's own joint controller, as its controller configuration gives it: a PD law
/// on the error in position and in velocity of the trajectory it follows (PR2's
/// `JointTrajectoryActionController`, ros2_control's `joint_trajectory_controller`).
/// Used when a scenario models contacts; the ideal scene keeps `[servo]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerFile {
    /// Proportional gains, N m / rad.
    pub p: [f64; ARM_DOF],
    /// Derivative gains on the velocity error, N m s / rad.
    pub d: [f64; ARM_DOF],
}

impl ControllerFile {
    /// The controller as MuJoCo position servos: the same stiffness and damping.
    pub fn gains(&self) -> ServoFile {
        ServoFile { kp: self.p, kv: self.d }
    }

    /// How far ahead of the commanded position a position servo is commanded so that it
    /// damps the velocity error, not the velocity: d / p, s. A servo that pulls with
    /// p (q_cmd + lead v_cmd − q) − d v pulls with p (q_cmd − q) + d (v_cmd − v).
    pub fn lead_s(&self) -> [f64; ARM_DOF] {
        std::array::from_fn(|i| self.d[i] / self.p[i])
    }
}

/// What the feeding task needs to know of the arm, in the base link's frame.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    /// The inverse kinematics' null-space bias and the posture an execution starts from, rad.
    pub rest_posture_rad: [f64; ARM_DOF],
    /// Where the handle end of the utensil waits, level, with its tip one utensil length
    /// further along the base's x axis, m.
    pub home_m: [f64; 3],
    /// The point the scoop's heading toward the bowl is taken from (the shoulder), m.
    pub shoulder_m: [f64; 3],
    /// The collision shape (by `name`) the person's hand and obstacles aim at.
    pub forearm: String,
}

/// The robot TOML as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Name of the robot (`pr2`, `fr3`).
    pub name: String,
    /// The URDF, relative to the robot TOML.
    pub urdf: PathBuf,
    /// The link the arm's chain starts from (fixed to the URDF's root, which stands still).
    pub base_link: String,
    /// The link at the arm's flange, where the utensil mounts.
    pub flange_link: String,
    /// Where it stands.
    pub mount: MountFile,
    /// The utensil holder.
    pub tool: ToolFile,
    /// The joint servos of the ideal scene.
    pub servo: ServoFile,
    /// The robot's own joint controller.
    pub controller: ControllerFile,
    /// The feeding task's postures.
    pub task: TaskFile,
    /// Rotor inertia per joint, kg m² (URDF has none), by joint name.
    #[serde(default)]
    pub armature: BTreeMap<String, f64>,
}

/// A robot read and checked: its file, URDF and arm chain.
#[derive(Debug, Clone)]
pub struct Robot {
    /// The robot TOML.
    pub path: PathBuf,
    /// What it says.
    pub file: RobotFile,
    /// The URDF it names.
    pub urdf_path: PathBuf,
    /// The arm, base to flange.
    pub chain: Chain,
}

/// A URDF-style pose (position, roll-pitch-yaw about fixed axes) as an isometry.
pub fn isometry(pos_m: [f64; 3], rpy_rad: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(pos_m[0], pos_m[1], pos_m[2]),
        UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2]),
    )
}

impl Robot {
    /// Reads the robot TOML at `path` and the URDF it names, and checks that the URDF
    /// has a chain of [`ARM_DOF`] revolute joints from `base_link` to `flange_link`
    /// whose moving bodies all have mass, and that the TOML's values fit it. Errors name
    /// the file and the element.
    pub fn load(path: &Path) -> Result<Robot, SimError> {
        let text = std::fs::read_to_string(path).map_err(|error| SimError::Io { path: path.to_path_buf(), error })?;
        let file: RobotFile = toml::from_str(&text).map_err(|e| SimError::Robot {
            path: path.to_path_buf(),
            element: "robot TOML".into(),
            problem: e.to_string().trim_end().to_string(),
        })?;
        let bad = |element: &str, problem: String| SimError::Robot { path: path.to_path_buf(), element: element.to_string(), problem };
        check_values(&file).map_err(|(element, problem)| bad(&element, problem))?;
        let urdf_path = path.parent().unwrap_or(Path::new(".")).join(&file.urdf);
        let urdf_text = std::fs::read_to_string(&urdf_path).map_err(|error| SimError::Io { path: urdf_path.clone(), error })?;
        let urdf = urdf_rs::read_from_string(&urdf_text).map_err(|e| SimError::Robot {
            path: urdf_path.clone(),
            element: "robot".into(),
            problem: format!("not a readable URDF ({e})"),
        })?;
        for (key, link) in [("base_link", &file.base_link), ("flange_link", &file.flange_link)] {
            if !urdf.links.iter().any(|l| &l.name == link) {
                return Err(bad(key, format!("`{link}` is not a link of {}", urdf_path.display())));
            }
        }
        let chain = Chain::between(&urdf, &file.base_link, &file.flange_link).map_err(|(element, problem)| SimError::Robot {
            path: urdf_path.clone(),
            element,
            problem,
        })?;
        if chain.joints.len() != ARM_DOF {
            let names: Vec<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
            return Err(SimError::Robot {
                path: urdf_path.clone(),
                element: format!("chain {} -> {}", file.base_link, file.flange_link),
                problem: format!(
                    "an arm needs {ARM_DOF} revolute joints from base to flange, found {} ({})",
                    names.len(),
                    names.join(", ")
                ),
            });
        }
        check_fit(&file, &chain, &urdf_path).map_err(|(in_urdf, element, problem)| SimError::Robot {
            path: if in_urdf { urdf_path.clone() } else { path.to_path_buf() },
            element,
            problem,
        })?;
        Ok(Robot { path: path.to_path_buf(), file, urdf_path, chain })
    }

    /// The shoulder point in the base frame.
    pub fn shoulder_m(&self) -> Vector3<f64> {
        Vector3::from(self.file.task.shoulder_m)
    }
}

/// Checks that the TOML's joint values and names fit the chain, as (whether the problem
/// is the URDF's, element, problem).
fn check_fit(file: &RobotFile, chain: &Chain, urdf_path: &Path) -> Result<(), (bool, String, String)> {
    for joint in file.armature.keys() {
        if !chain.joints.iter().any(|j| &j.name == joint) {
            return Err((false, format!("armature.{joint}"), "not a joint of the arm's chain".into()));
        }
    }
    for (i, (joint, q)) in chain.joints.iter().zip(file.task.rest_posture_rad).enumerate() {
        if let Some([lo, hi]) = joint.range_rad
            && !(lo..=hi).contains(&q)
        {
            return Err((false, format!("task.rest_posture_rad[{i}]"), format!("{q} is outside {}'s range [{lo}, {hi}]", joint.name)));
        }
    }
    let forearm = &file.task.forearm;
    let named = |s: &Shape| s.collides && s.name.as_deref() == Some(forearm.as_str());
    if !chain.joints.iter().any(|j| j.body.shapes.iter().any(named)) {
        return Err((
            false,
            "task.forearm".into(),
            format!("`{forearm}` is not the name of a collision shape of the arm in {}", urdf_path.display()),
        ));
    }
    if let Some(j) = chain.joints.iter().find(|j| !(j.effort_nm.is_finite() && j.effort_nm > 0.0)) {
        return Err((true, format!("joint {}", j.name), format!("limit effort {}: its servo needs a torque limit > 0", j.effort_nm)));
    }
    Ok(())
}

/// Range checks of the TOML's numbers, as (key, problem).
fn check_values(file: &RobotFile) -> Result<(), (String, String)> {
    let finite = |key: &str, values: &[f64]| match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err((format!("{key}[{i}]"), format!("{} is not a number", values[i]))),
        None => Ok(()),
    };
    finite("mount.pos_m", &file.mount.pos_m)?;
    finite("mount.yaw_rad", &[file.mount.yaw_rad])?;
    let t = &file.tool;
    finite("tool.utensil_pos_m", &t.utensil_pos_m)?;
    finite("tool.utensil_rpy_rad", &t.utensil_rpy_rad)?;
    finite("tool.camera_pos_m", &t.camera_pos_m)?;
    finite("tool.camera_rpy_rad", &t.camera_rpy_rad)?;
    finite("task.rest_posture_rad", &file.task.rest_posture_rad)?;
    finite("task.home_m", &file.task.home_m)?;
    finite("task.shoulder_m", &file.task.shoulder_m)?;
    let gains = [
        ("servo.kp", &file.servo.kp, f64::MIN_POSITIVE),
        ("servo.kv", &file.servo.kv, 0.0),
        ("controller.p", &file.controller.p, f64::MIN_POSITIVE),
        ("controller.d", &file.controller.d, 0.0),
    ];
    for (key, values, min) in gains {
        if let Some(i) = values.iter().position(|v| !(v.is_finite() && *v >= min)) {
            return Err((format!("{key}[{i}]"), format!("must be a number {} 0, got {}", if min > 0.0 { ">" } else { ">=" }, values[i])));
        }
    }
    for (joint, a) in &file.armature {
        if !(a.is_finite() && *a >= 0.0) {
            return Err((format!("armature.{joint}"), format!("must be a number >= 0, got {a}")));
        }
    }
    Ok(())
}
