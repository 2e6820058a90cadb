//! The arm and its utensil alone, for the inverse kinematics: the robot solves its joint
//! targets on a model of itself, not of the room. Its kinematics are computed body by
//! body from the world down each chain, and its Jacobian from the arm's own subtree, so
//! they give the same numbers, bit for bit, as on the whole scene (the pinned dataset
//! digests check it) at about half the cost: the person, table and bowl are not posed
//! at every solver iteration.

use super::utensil::add_utensil;
use crate::error::SimError;
use crate::robot::{ARM_DOF, Robot, build};
use crate::scenario::UtensilSpec;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use std::path::Path;

/// What the inverse kinematics reads in its model.
#[derive(Debug, Clone)]
pub struct IkIds {
    /// qpos address of each arm joint.
    pub arm_qpos: [usize; ARM_DOF],
    /// dof address of each arm joint.
    pub arm_dof: [usize; ARM_DOF],
    /// Joint limits of each arm joint (`None` for continuous joints).
    pub arm_limits: [Option<[f64; 2]>; ARM_DOF],
    /// The spoon tip site.
    pub spoon_tip: usize,
}

impl From<&super::SceneIds> for IkIds {
    fn from(ids: &super::SceneIds) -> Self {
        IkIds { arm_qpos: ids.arm_qpos, arm_dof: ids.arm_dof, arm_limits: ids.arm_limits, spoon_tip: ids.spoon_tip }
    }
}

/// The world's MJCF at `path` emptied of everything but its settings and defaults, with
/// `robot` and `utensil` added, compiled; and its ids.
pub fn assemble_arm(path: &Path, robot: &Robot, utensil: &UtensilSpec) -> Result<(MjModel, IkIds), SimError> {
    let err = |message: String| SimError::Scene { path: path.to_path_buf(), message };
    let mut spec = MjSpec::from_xml(path).map_err(|e| err(e.to_string()))?;
    strip(&mut spec).map_err(|e| err(format!("emptying the scene for the arm's own model: {e}")))?;
    let flange = build::add_arm(robot, &mut spec, path, &robot.file.servo)?;
    add_utensil(&mut spec, path, robot, &flange, utensil)?;
    let model = spec.compile().map_err(|e| err(e.to_string()))?;
    let ids = resolve(&model, path, robot)?;
    Ok((model, ids))
}

/// Deletes the scene's bodies and every element that could name them.
fn strip(spec: &mut MjSpec) -> Result<(), MjEditError> {
    macro_rules! delete_all {
        ($iter:ident) => {
            while let Some(element) = spec.$iter().next() {
                // SAFETY: each element is deleted once, and no handle outlives the call.
                unsafe { element.delete() }?;
            }
        };
    }
    delete_all!(actuator_iter_mut);
    delete_all!(sensor_iter_mut);
    delete_all!(exclude_iter_mut);
    delete_all!(pair_iter_mut);
    delete_all!(equality_iter_mut);
    delete_all!(tendon_iter_mut);
    delete_all!(key_iter_mut);
    while let Some(body) = spec.world_body_mut().body_iter_mut().next() {
        // SAFETY: as above; a body's subtree goes with it.
        unsafe { body.delete() }?;
    }
    Ok(())
}

/// The arm's joints and the spoon tip in `model` (the whole scene or the arm alone).
pub(super) fn resolve(model: &MjModel, path: &Path, robot: &Robot) -> Result<IkIds, SimError> {
    let mut ids = IkIds { arm_qpos: [0; ARM_DOF], arm_dof: [0; ARM_DOF], arm_limits: [None; ARM_DOF], spoon_tip: 0 };
    for (i, joint) in robot.chain.joints.iter().enumerate() {
        let j = super::id(model, path, MjtObjBase::mjOBJ_JOINT, "joint", &joint.name)?;
        ids.arm_qpos[i] = model.jnt_qposadr()[j] as usize;
        ids.arm_dof[i] = model.jnt_dofadr()[j] as usize;
        ids.arm_limits[i] = model.jnt_limited()[j].then(|| model.jnt_range()[j]);
    }
    ids.spoon_tip = super::id(model, path, MjtObjBase::mjOBJ_SITE, "site", "spoon_tip")?;
    Ok(ids)
}
