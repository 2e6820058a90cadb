//! Robots from URDF: a robot is a URDF file plus a small robot TOML that names the arm's
//! chain (base link to flange link) and what the URDF does not carry. [`Robot::load`]
//! reads and checks both once; [`chain::Chain`] is the arm's kinematics and inertials
//! as MuJoCo will see them (links joined by fixed joints merged into one body).
//!
//! This is the first step of bringing robots in through URDF: the PR2 arm in
//! `assets/robots/pr2/` is checked against the hand-written arm of the scene
//! (`tests/robots.rs`); the scene is not yet built from it.

pub mod chain;

use crate::error::SimError;
use chain::Chain;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The robot TOML as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Name of the robot (`pr2`, `fr3`).
    pub name: String,
    /// The URDF, relative to the robot TOML.
    pub urdf: PathBuf,
    /// The link the arm's chain starts from (fixed to the world in the scene).
    pub base_link: String,
    /// The link at the arm's flange, where the utensil mounts.
    pub flange_link: String,
    /// Rotor inertia per joint, kg m² (URDF has none), by joint name.
    #[serde(default)]
    pub armature: std::collections::BTreeMap<String, f64>,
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

/// The number of actuated joints an arm must have from base to flange.
pub const ARM_DOF: usize = 7;

impl Robot {
    /// Reads the robot TOML at `path` and the URDF it names, and checks that the URDF
    /// has a chain of [`ARM_DOF`] revolute joints from `base_link` to `flange_link`
    /// whose moving bodies all have mass. Errors name the file and the element.
    pub fn load(path: &Path) -> Result<Robot, SimError> {
        let text = std::fs::read_to_string(path).map_err(|error| SimError::Io { path: path.to_path_buf(), error })?;
        let file: RobotFile = toml::from_str(&text).map_err(|e| SimError::ScenarioSyntax { path: path.to_path_buf(), message: e.to_string() })?;
        let bad = |element: &str, problem: String| SimError::Robot { path: path.to_path_buf(), element: element.to_string(), problem };
        for (joint, a) in &file.armature {
            if !(a.is_finite() && *a >= 0.0) {
                return Err(bad(&format!("armature.{joint}"), format!("must be a number >= 0, got {a}")));
            }
        }
        let urdf_path = path.parent().unwrap_or(Path::new(".")).join(&file.urdf);
        let urdf_text = std::fs::read_to_string(&urdf_path).map_err(|error| SimError::Io { path: urdf_path.clone(), error })?;
        let urdf = urdf_rs::read_from_string(&urdf_text)
            .map_err(|e| SimError::Robot { path: urdf_path.clone(), element: "robot".into(), problem: format!("not a readable URDF ({e})") })?;
        for (key, link) in [("base_link", &file.base_link), ("flange_link", &file.flange_link)] {
            if !urdf.links.iter().any(|l| &l.name == link) {
                return Err(bad(key, format!("`{link}` is not a link of {}", urdf_path.display())));
            }
        }
        let chain = Chain::between(&urdf, &file.base_link, &file.flange_link)
            .map_err(|(element, problem)| SimError::Robot { path: urdf_path.clone(), element, problem })?;
        if chain.joints.len() != ARM_DOF {
            let names: Vec<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
            return Err(SimError::Robot {
                path: urdf_path.clone(),
                element: format!("chain {} -> {}", file.base_link, file.flange_link),
                problem: format!("an arm needs {ARM_DOF} revolute joints from base to flange, found {} ({})", names.len(), names.join(", ")),
            });
        }
        for joint in file.armature.keys() {
            if !chain.joints.iter().any(|j| &j.name == joint) {
                return Err(bad(&format!("armature.{joint}"), "not a joint of the arm's chain".into()));
            }
        }
        Ok(Robot { path: path.to_path_buf(), file, urdf_path, chain })
    }
}
