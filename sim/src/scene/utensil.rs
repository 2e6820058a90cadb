//! The instrumented utensil at the arm's flange: the F/T sensor between holder and
//! handle, the handle, the bowl (or tines) on a bending neck, and the wrist camera.
//! Its length, bowl width and mass come from the scenario's utensil, so each utensil is
//! its own compiled model.

use crate::error::SimError;
use crate::robot::build::{Flange, pos_quat};
use crate::robot::{Robot, isometry};
use crate::scenario::UtensilSpec;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_editing::MjtLimited;
use std::path::Path;

/// The default class of the utensil's geoms in the scene.
pub const UTENSIL_CLASS: &str = "utensil";
/// Nominal neck stiffness; the scenario's stiffness is set per execution, N m/rad.
const NOMINAL_NECK_STIFFNESS_NM_PER_RAD: f64 = 4.0;

/// Adds `utensil` and the wrist camera at `flange`, where `robot`'s tool holder puts
/// them, and the F/T force and torque sensors.
pub fn add_utensil(spec: &mut MjSpec, scene: &Path, robot: &Robot, flange: &Flange, utensil: &UtensilSpec) -> Result<(), SimError> {
    let missing = |kind: &'static str, name: &str| SimError::MissingElement { path: scene.to_path_buf(), kind, name: name.to_string() };
    let tool = &robot.file.tool;
    let holder = spec.body_mut(&flange.body).ok_or_else(|| missing("body", &flange.body))?;
    let (pos, quat) = pos_quat(&(flange.body_from_flange * isometry(tool.camera_pos_m, tool.camera_rpy_rad)));
    // The camera looks along the spoon from above the holder.
    holder.add_site().with_name("wrist_camera").with_pos(pos).with_quat(quat).with_size([0.012, 0.0, 0.0]).with_rgba([0.1, 0.1, 0.1, 1.0]);

    let length = utensil.length_m;
    let bowl_half = [0.025, 0.5 * utensil.bowl_width_m, 0.004];
    let handle_end = length - 2.0 * bowl_half[0];
    // A third of the mass is in the head (bowl or tines), the rest in the handle.
    let (head_mass, handle_mass) = (utensil.mass_kg / 3.0, utensil.mass_kg * 2.0 / 3.0);
    let rod = handle_mass * handle_end * handle_end / 12.0;
    let (pos, quat) = pos_quat(&(flange.body_from_flange * isometry(tool.utensil_pos_m, tool.utensil_rpy_rad)));
    let handle = holder.add_body().with_name("utensil").with_pos(pos).with_quat(quat);
    handle
        .with_mass(handle_mass)
        .with_ipos([0.5 * handle_end, 0.0, 0.0])
        .with_inertia([0.5 * handle_mass * 0.006 * 0.006 + 1e-8, rod + 1e-8, rod + 1e-8])
        .set_explicitinertial(true);
    handle.add_site().with_name("ft_sensor").with_size([0.01, 0.0, 0.0]).with_rgba([1.0, 0.6, 0.0, 1.0]);
    let class = |e: MjEditError| SimError::Scene { path: scene.to_path_buf(), message: format!("default class `{UTENSIL_CLASS}`: {e}") };
    let geom = handle.add_geom_with_class(UTENSIL_CLASS).map_err(class)?;
    geom.set_name("utensil_handle").map_err(|_| missing("unique geom name", "utensil_handle"))?;
    geom.set_type(MjtGeomBase::mjGEOM_CAPSULE);
    geom.with_fromto([0.0, 0.0, 0.0, handle_end, 0.0, 0.0]).with_size([0.006, 0.0, 0.0]);

    // The bowl on a bending neck: the utensil's stiffness, set per execution, lets a
    // soft spoon give under the lips.
    let plate = head_mass * (4.0 * bowl_half[0] * bowl_half[0] + 4.0 * bowl_half[1] * bowl_half[1]) / 12.0;
    let head = handle.add_body().with_name("utensil_head").with_pos([handle_end, 0.0, 0.0]);
    head.with_mass(head_mass).with_ipos([bowl_half[0], 0.0, 0.0]).with_inertia([plate + 1e-9; 3]).set_explicitinertial(true);
    let neck = head.add_joint().with_name("utensil_flex");
    neck.set_type(MjtJoint::mjJNT_HINGE);
    neck.with_axis([0.0, 1.0, 0.0])
        .with_range([-0.6, 0.6])
        .with_stiffness([NOMINAL_NECK_STIFFNESS_NM_PER_RAD, 0.0, 0.0])
        .with_damping([0.002, 0.0, 0.0]);
    neck.set_limited(MjtLimited::mjLIMITED_TRUE);
    neck.set_armature(0.0001);
    let bowl = head.add_geom_with_class(UTENSIL_CLASS).map_err(class)?;
    bowl.set_name("utensil_bowl").map_err(|_| missing("unique geom name", "utensil_bowl"))?;
    bowl.set_type(MjtGeomBase::mjGEOM_BOX);
    bowl.with_pos([bowl_half[0], 0.0, 0.0]).with_size(bowl_half);
    head.add_site()
        .with_name("spoon_bowl")
        .with_pos([bowl_half[0], 0.0, 0.006])
        .with_size([0.006, 0.0, 0.0])
        .with_rgba([1.0, 1.0, 0.0, 1.0]);
    head.add_site()
        .with_name("spoon_tip")
        .with_pos([2.0 * bowl_half[0], 0.0, 0.0])
        .with_size([0.005, 0.0, 0.0])
        .with_rgba([1.0, 0.0, 0.0, 1.0]);

    for (name, kind) in [("ft_force", MjtSensor::mjSENS_FORCE), ("ft_torque", MjtSensor::mjSENS_TORQUE)] {
        let sensor = spec.add_sensor().with_name(name);
        sensor.set_type(kind);
        sensor.set_objtype(MjtObjBase::mjOBJ_SITE);
        sensor.with_objname("ft_sensor");
    }
    Ok(())
}
