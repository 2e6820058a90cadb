//! Soft tissue where the robot can touch the person: the face's features and the hand,
//! each moved from its rigid body onto a mount that gives with the tissue's stiffness.
//!
//! MuJoCo's `solref`/`solimp` set a contact's stiffness per unit of the bodies' effective
//! mass, so no setting of them gives a press of depth δ the force k δ of a material. A
//! mount does: the geom sits on three slide joints of stiffness k, and its own contact is
//! kept near-rigid, so the mount's spring is what a press compresses. The spring's travel
//! ends at the tissue's thickness, where the press meets bone.

use crate::error::SimError;
use crate::realism::ContactsSpec;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_editing::{MjtLimited, SpecObject};
use std::path::Path;

/// The face's features on the head (the skull and lips are not remounted: the skull is
/// bone under thin tissue, the lips are force-driven bodies of their own).
pub const FACE_GEOMS: [&str; 4] = ["chin", "nose", "cheek_l", "cheek_r"];
/// The person's hand.
pub const HAND_GEOM: &str = "hand";
/// The mount's own contact: as stiff as the 2 ms step integrates (two steps), with a
/// near-rigid impedance. Its stiffness is per unit of the mount's small mass, so the
/// impedance does the work: at d = 0.99 it gives way (1 − d)/d of what d = 0 would, which
/// keeps it within about 1% of the spring's compliance (at d = 0.95 the chin lost 6%).
const MOUNT_SOLREF: [f64; 2] = [0.004, 1.0];
const MOUNT_SOLIMP: [f64; 5] = [0.99, 0.999, 0.001, 0.5, 2.0];

/// One remounted geom and the stiffness it got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount {
    /// The geom's name.
    pub geom: &'static str,
    /// The body it was on, which carries its mount.
    pub body: &'static str,
    /// The mount's stiffness along each axis, N/m.
    pub stiffness_n_per_m: f64,
    /// Its travel to bone, m.
    pub thickness_m: f64,
}

/// The mounts `contacts` gives the scene's tissue.
pub fn mounts(contacts: &ContactsSpec) -> Vec<Mount> {
    let face = contacts.stiffness_n_per_m(contacts.face_modulus_pa);
    let hand = contacts.stiffness_n_per_m(contacts.hand_modulus_pa);
    let mut out: Vec<Mount> = FACE_GEOMS
        .iter()
        .map(|&geom| Mount { geom, body: "head", stiffness_n_per_m: face, thickness_m: contacts.face_thickness_m })
        .collect();
    out.push(Mount { geom: HAND_GEOM, body: "hand", stiffness_n_per_m: hand, thickness_m: contacts.hand_thickness_m });
    out
}

/// Moves each tissue geom of the scene onto a compliant mount in its own body.
pub fn add_tissue(spec: &mut MjSpec, scene: &Path, contacts: &ContactsSpec) -> Result<(), SimError> {
    for mount in mounts(contacts) {
        remount(spec, scene, contacts, mount)?;
    }
    Ok(())
}

/// What a geom is, read before it is removed.
struct GeomCopy {
    kind: MjtGeomBase,
    pos: [f64; 3],
    quat: [f64; 4],
    fromto: [f64; 6],
    size: [f64; 3],
    rgba: [f32; 4],
    friction: [f64; 3],
    contype: i32,
    conaffinity: i32,
}

fn remount(spec: &mut MjSpec, scene: &Path, contacts: &ContactsSpec, mount: Mount) -> Result<(), SimError> {
    let missing = |kind: &'static str, name: &str| SimError::MissingElement { path: scene.to_path_buf(), kind, name: name.to_string() };
    let bad = |message: String| SimError::Scene { path: scene.to_path_buf(), message };
    let geom = spec.geom_mut(mount.geom).ok_or_else(|| missing("geom", mount.geom))?;
    let copy = GeomCopy {
        kind: geom.type_(),
        pos: *geom.pos(),
        quat: *geom.quat(),
        fromto: *geom.fromto(),
        size: *geom.size(),
        rgba: *geom.rgba(),
        friction: *geom.friction(),
        contype: geom.contype(),
        conaffinity: geom.conaffinity(),
    };
    // SAFETY: no other handle to this geom is alive; the spec is recompiled after.
    unsafe { geom.delete() }.map_err(|e| bad(format!("geom `{}` could not be remounted: {e}", mount.geom)))?;

    let parent = spec.body_mut(mount.body).ok_or_else(|| missing("body", mount.body))?;
    let name = format!("{}_tissue", mount.geom);
    let body = parent.add_body().with_name(&name);
    let m = contacts.tissue_mass_kg;
    // A 1 cm patch: m r² with r = 1 cm.
    let inertia = 1e-6_f64.max(m * 1e-4);
    body.with_mass(m).with_inertia([inertia; 3]).set_explicitinertial(true);
    body.set_gravcomp(1.0);
    let damping = contacts.damping_n_s_per_m(mount.stiffness_n_per_m);
    for (axis, direction) in ["x", "y", "z"].iter().zip([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]) {
        let joint = body.add_joint().with_name(&format!("{name}_{axis}"));
        joint.set_type(MjtJoint::mjJNT_SLIDE);
        joint.with_axis(direction).with_stiffness([mount.stiffness_n_per_m, 0.0, 0.0]).with_damping([damping, 0.0, 0.0]);
        joint.with_range([-mount.thickness_m, mount.thickness_m]);
        joint.set_limited(MjtLimited::mjLIMITED_TRUE);
    }
    let geom = body.add_geom();
    geom.set_name(mount.geom).map_err(|_| missing("unique geom name", mount.geom))?;
    geom.set_type(copy.kind);
    geom.with_pos(copy.pos).with_quat(copy.quat).with_fromto(copy.fromto).with_size(copy.size).with_rgba(copy.rgba);
    // Priority: MuJoCo otherwise mixes the contact's parameters with the other geom's.
    geom.with_friction(copy.friction).with_solref(MOUNT_SOLREF).with_solimp(MOUNT_SOLIMP).with_priority(1);
    geom.set_contype(copy.contype);
    geom.set_conaffinity(copy.conaffinity);
    Ok(())
}
