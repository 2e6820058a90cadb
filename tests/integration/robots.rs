//! Robots from URDF (`assets/robots/`): the scene's PR2, built from its URDF through
//! MuJoCo's model editing API, equals the hand-written arm the scene had before
//! (`tests/fixtures/pr2_hand_written_scene.xml`); the FR3 has its facts; bad robot
//! descriptions are refused by file and element.

use crate::common;

use feedlab_sim::Scene;
use feedlab_sim::error::SimError;
use feedlab_sim::robot::Robot;
use feedlab_sim::scene::world_from_site;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

fn pr2() -> Robot {
    Robot::load(&common::root().join("assets/robots/pr2/robot.toml")).expect("the PR2 loads")
}

fn built() -> Scene {
    let root = common::root();
    Scene::load(&root.join("assets/feeding_scene.xml"), &root.join("assets/robots/pr2/robot.toml")).expect("the scene builds")
}

/// The scene as it was, with the PR2 written by hand into its MJCF.
fn hand_written() -> MjModel {
    MjModel::from_xml(common::root().join("tests/fixtures/pr2_hand_written_scene.xml")).expect("the fixture loads")
}

fn lookup(m: &MjModel, kind: MjtObjBase, name: &str) -> usize {
    m.name_to_id(kind, name).unwrap_or_else(|| panic!("{kind:?} {name}"))
}

/// Random joint angles within the limits (continuous joints within ±3 rad).
fn random_q(robot: &Robot, rng: &mut impl Rng) -> Vec<f64> {
    robot
        .chain
        .joints
        .iter()
        .map(|j| {
            let [lo, hi] = j.range_rad.unwrap_or([-3.0, 3.0]);
            rng.random_range(lo..=hi)
        })
        .collect()
}

fn set_q(m: &MjModel, d: &mut MjData<&MjModel>, robot: &Robot, q: &[f64]) {
    for (joint, v) in robot.chain.joints.iter().zip(q) {
        let j = lookup(m, MjtObjBase::mjOBJ_JOINT, &joint.name);
        d.qpos_mut()[m.jnt_qposadr()[j] as usize] = *v;
    }
    d.forward();
}

#[test]
fn the_pr2_built_from_its_urdf_moves_as_the_hand_written_arm_within_a_nanometre() {
    let robot = pr2();
    let scene = built();
    let (new, old) = (&scene.model, &hand_written());
    let (mut dn, mut dold) = (MjData::new(new), MjData::new(old));
    let site = |m: &MjModel, name| lookup(m, MjtObjBase::mjOBJ_SITE, name);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    for _ in 0..50 {
        let q = random_q(&robot, &mut rng);
        set_q(new, &mut dn, &robot, &q);
        set_q(old, &mut dold, &robot, &q);
        // The flange in the world and in the base (torso) frame, the spoon's tip and the
        // wrist camera: all where the hand-written arm put them.
        for (new_site, old_site) in [
            ("flange", "tool_frame"),
            ("base_frame", "torso_frame"),
            ("spoon_tip", "spoon_tip"),
            ("wrist_camera", "wrist_camera"),
            ("ft_sensor", "ft_sensor"),
        ] {
            let a = world_from_site(&dn, site(new, new_site));
            let b = world_from_site(&dold, site(old, old_site));
            let dp = (a.translation.vector - b.translation.vector).norm();
            let dr = a.rotation.angle_to(&b.rotation);
            assert!(dp < 1e-9 && dr < 1e-9, "q {q:?}: {new_site} off by {dp:e} m and {dr:e} rad");
        }
        // And the URDF's own forward kinematics agrees with MuJoCo's.
        let mujoco = world_from_site(&dn, site(new, "base_frame")).inverse() * world_from_site(&dn, site(new, "flange"));
        let urdf = robot.chain.base_from_flange(&q);
        let dp = (mujoco.translation.vector - urdf.translation.vector).norm();
        assert!(dp < 1e-9 && mujoco.rotation.angle_to(&urdf.rotation) < 1e-9, "q {q:?}: URDF and MuJoCo flanges {dp:e} m apart");
        // Every shape of the arm is where it was, with the same size and contacts.
        for name in [
            "upper_arm",
            "elbow",
            "forearm",
            "wrist_flex",
            "palm",
            "finger_l",
            "finger_r",
            "shoulder_pan",
            "shoulder_lift",
            "torso",
            "base",
        ] {
            let (gn, go) = (lookup(new, MjtObjBase::mjOBJ_GEOM, name), lookup(old, MjtObjBase::mjOBJ_GEOM, name));
            let dp = (Vector3::from(dn.geom_xpos()[gn]) - Vector3::from(dold.geom_xpos()[go])).norm();
            assert!(dp < 1e-9, "geom {name} off by {dp:e} m");
            assert_eq!(new.geom_type()[gn], old.geom_type()[go], "geom {name}: type");
            let ds = (Vector3::from(new.geom_size()[gn]) - Vector3::from(old.geom_size()[go])).norm();
            assert!(ds < 1e-12, "geom {name}: size {:?} vs {:?}", new.geom_size()[gn], old.geom_size()[go]);
            assert_eq!(
                (new.geom_contype()[gn], new.geom_conaffinity()[gn]),
                (old.geom_contype()[go], old.geom_conaffinity()[go]),
                "geom {name}: contacts"
            );
        }
    }
}

/// A body's inertia matrix about its centre of mass, in the body's axes.
fn inertia(m: &MjModel, b: usize) -> Matrix3<f64> {
    let [w, x, y, z] = m.body_iquat()[b];
    let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)).to_rotation_matrix();
    r.matrix() * Matrix3::from_diagonal(&Vector3::from(m.body_inertia()[b])) * r.matrix().transpose()
}

#[test]
fn the_pr2_built_from_its_urdf_has_the_hand_written_arms_masses_ranges_dynamics_and_servos() {
    let robot = pr2();
    let scene = built();
    let (new, old) = (&scene.model, &hand_written());
    let old_servos =
        ["r_shoulder_pan", "r_shoulder_lift", "r_upper_arm_roll", "r_elbow_flex", "r_forearm_roll", "r_wrist_flex", "r_wrist_roll"];
    for (joint, old_servo) in robot.chain.joints.iter().zip(old_servos) {
        let name = joint.name.as_str();
        let (jn, jo) = (lookup(new, MjtObjBase::mjOBJ_JOINT, name), lookup(old, MjtObjBase::mjOBJ_JOINT, name));
        assert_eq!(new.jnt_limited()[jn], old.jnt_limited()[jo], "{name}: limited");
        if old.jnt_limited()[jo] {
            assert_eq!(new.jnt_range()[jn], old.jnt_range()[jo], "{name}: range");
        }
        let (dn, dof) = (new.jnt_dofadr()[jn] as usize, old.jnt_dofadr()[jo] as usize);
        assert_eq!(new.dof_damping()[dn], old.dof_damping()[dof], "{name}: damping");
        assert_eq!(new.dof_armature()[dn], old.dof_armature()[dof], "{name}: armature");
        assert_eq!(new.dof_frictionloss()[dn], old.dof_frictionloss()[dof], "{name}: friction");
        let (bn, bo) = (new.jnt_bodyid()[jn] as usize, old.jnt_bodyid()[jo] as usize);
        assert!(
            (new.body_mass()[bn] - old.body_mass()[bo]).abs() < 1e-12,
            "{name}: mass {} vs {}",
            new.body_mass()[bn],
            old.body_mass()[bo]
        );
        assert!((Vector3::from(new.body_ipos()[bn]) - Vector3::from(old.body_ipos()[bo])).norm() < 1e-12, "{name}: centre of mass");
        let di = (inertia(new, bn) - inertia(old, bo)).abs().max();
        assert!(di < 1e-12, "{name}: inertia differs by {di:e} kg m²");
        assert_eq!(new.body_gravcomp()[bn], old.body_gravcomp()[bo], "{name}: gravity compensation");
        let (an, ao) = (lookup(new, MjtObjBase::mjOBJ_ACTUATOR, name), lookup(old, MjtObjBase::mjOBJ_ACTUATOR, old_servo));
        assert_eq!(new.actuator_gainprm()[an][..3], old.actuator_gainprm()[ao][..3], "{name}: servo gain");
        assert_eq!(new.actuator_biasprm()[an][..3], old.actuator_biasprm()[ao][..3], "{name}: servo bias");
        assert_eq!(new.actuator_forcerange()[an], old.actuator_forcerange()[ao], "{name}: torque limit");
    }
    // The utensil, on the new scene's nominal spoon, weighs what the old one did.
    let (un, uo) = (lookup(new, MjtObjBase::mjOBJ_BODY, "utensil"), lookup(old, MjtObjBase::mjOBJ_BODY, "utensil"));
    assert!((new.body_mass()[un] - old.body_mass()[uo]).abs() < 1e-12);
    assert_eq!(new.ffi().nu, old.ffi().nu, "the same actuators");
    // One body fewer: the torso, fixed to the base, is merged into it.
    assert_eq!(new.ffi().nbody, old.ffi().nbody - 1, "the same bodies but the torso");
    assert_eq!(new.ffi().ngeom, old.ffi().ngeom, "the same geoms");
}

/// The PR2's robot TOML and URDF copied into `dir`, with `edit` applied to the URDF's
/// text and `toml_edit` to the TOML's.
fn bad_robot(dir: &Path, edit: impl Fn(String) -> String, toml_edit: impl Fn(String) -> String) -> PathBuf {
    let src = common::root().join("assets/robots/pr2");
    let urdf = std::fs::read_to_string(src.join("pr2_right_arm.urdf")).expect("urdf");
    std::fs::write(dir.join("pr2_right_arm.urdf"), edit(urdf)).expect("written");
    let toml = std::fs::read_to_string(src.join("robot.toml")).expect("toml");
    let path = dir.join("robot.toml");
    std::fs::write(&path, toml_edit(toml)).expect("written");
    path
}

fn refused(edit: impl Fn(String) -> String, toml_edit: impl Fn(String) -> String) -> (SimError, String) {
    let dir = tempfile::tempdir().expect("dir");
    let path = bad_robot(dir.path(), edit, toml_edit);
    let before = common::tree(dir.path());
    let err = Robot::load(&path).expect_err("refused");
    assert_eq!(common::tree(dir.path()), before, "loading a robot wrote something");
    let text = err.to_string();
    (err, text)
}

#[test]
fn bad_robots_are_refused_naming_the_file_and_the_element() {
    let same = |t: String| t;
    // Not XML.
    let (_, e) = refused(|t| t.replace("</robot>", ""), same);
    assert!(e.contains("pr2_right_arm.urdf") && e.contains("not a readable URDF"), "{e}");
    // Six revolute joints: the wrist roll made fixed.
    let (_, e) =
        refused(|t| t.replace("name=\"r_wrist_roll_joint\" type=\"continuous\"", "name=\"r_wrist_roll_joint\" type=\"fixed\""), same);
    assert!(
        e.contains("pr2_right_arm.urdf") && e.contains("chain torso_lift_link -> r_gripper_tool_frame") && e.contains("found 6"),
        "{e}"
    );
    // A prismatic joint in the chain.
    let (_, e) =
        refused(|t| t.replace("name=\"r_elbow_flex_joint\" type=\"revolute\"", "name=\"r_elbow_flex_joint\" type=\"prismatic\""), same);
    assert!(e.contains("joint r_elbow_flex_joint") && e.contains("Prismatic"), "{e}");
    // A link the TOML names that the URDF lacks.
    let (_, e) = refused(same, |t| t.replace("flange_link = \"r_gripper_tool_frame\"", "flange_link = \"r_spoon_link\""));
    assert!(e.contains("robot.toml") && e.contains("flange_link") && e.contains("`r_spoon_link` is not a link"), "{e}");
    // A moving body without an inertial: the wrist flex link's removed.
    let (_, e) = refused(
        |t| {
            let start = t.find("<link name=\"r_wrist_flex_link\">").expect("link");
            let end = start + t[start..].find("</link>").expect("end") + "</link>".len();
            format!("{}<link name=\"r_wrist_flex_link\"/>{}", &t[..start], &t[end..])
        },
        same,
    );
    assert!(e.contains("pr2_right_arm.urdf") && e.contains("link r_wrist_flex_link") && e.contains("no inertial"), "{e}");
    // Armature for a joint that is not in the chain, and a negative one.
    let (_, e) = refused(same, |t| t.replace("r_wrist_roll_joint = 0.01", "r_wrist_roll_joint = 0.01\nr_gripper_joint = 0.01"));
    assert!(e.contains("robot.toml") && e.contains("armature.r_gripper_joint") && e.contains("not a joint"), "{e}");
    let (_, e) = refused(same, |t| t.replace("r_wrist_roll_joint = 0.01", "r_wrist_roll_joint = -0.01"));
    assert!(e.contains("armature.r_wrist_roll_joint") && e.contains(">= 0"), "{e}");
    // A rest posture outside a joint's range, a forearm the URDF lacks, a base that moves.
    let (_, e) = refused(same, |t| t.replace("rest_posture_rad = [-0.45,", "rest_posture_rad = [-2.5,"));
    assert!(e.contains("robot.toml") && e.contains("task.rest_posture_rad[0]") && e.contains("r_shoulder_pan_joint's range"), "{e}");
    let (_, e) = refused(same, |t| t.replace("forearm = \"forearm\"", "forearm = \"wrist\""));
    assert!(e.contains("task.forearm") && e.contains("`wrist` is not the name of a collision shape"), "{e}");
    let (_, e) = refused(same, |t| t.replace("base_link = \"torso_lift_link\"", "base_link = \"r_shoulder_lift_link\""));
    assert!(
        e.contains("pr2_right_arm.urdf") && e.contains("link r_shoulder_lift_link") && e.contains("not fixed to the URDF's root"),
        "{e}"
    );
    // A mesh where the arm needs primitive shapes.
    let (_, e) = refused(|t| t.replace("<sphere radius=\"0.055\"/>", "<mesh filename=\"elbow.stl\"/>"), same);
    assert!(e.contains("link r_elbow_flex_link") && e.contains("has a mesh (elbow.stl)"), "{e}");
    // An unknown key of the TOML.
    let (err, e) = refused(same, |t| format!("gripper = \"none\"\n{t}"));
    assert!(matches!(err, SimError::Robot { .. }) && e.contains("robot.toml") && e.contains("gripper"), "{e}");
}

#[test]
fn the_fr3_has_the_reach_limits_and_masses_of_its_facts() {
    let robot = Robot::load(&common::root().join("assets/robots/fr3/robot.toml")).expect("the FR3 loads");
    let chain = &robot.chain;
    let limits = [
        [-2.7437, 2.7437],
        [-1.7837, 1.7837],
        [-2.9007, 2.9007],
        [-3.0421, -0.1518],
        [-2.8065, 2.8065],
        [0.5445, 4.5169],
        [-3.0159, 3.0159],
    ];
    let masses = [2.9275, 2.9355, 2.2449, 2.6156, 2.3271, 1.8170, 0.6271];
    for ((joint, range), mass) in chain.joints.iter().zip(limits).zip(masses) {
        assert_eq!(joint.range_rad, Some(range), "{}", joint.name);
        assert_eq!(joint.body.mass_kg, mass, "{}", joint.name);
        assert_eq!((joint.damping, joint.friction_nm), (0.003, 0.2), "{}", joint.name);
        assert_eq!(joint.axis.into_inner(), Vector3::z(), "{}", joint.name);
    }
    // At zero the arm stands straight up: the flange 0.333 + 0.316 + 0.384 - 0.107 m
    // above the base (joint 7's axis points down), 0.088 m out.
    let zero = chain.base_from_flange(&[0.0; 7]).translation.vector;
    assert!((zero - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-6, "flange at zero {zero:?}");
    // Reach from joint 2 to the flange over the joint limits: about 0.855 m at most.
    let shoulder = Vector3::new(0.0, 0.0, 0.333);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut reach: f64 = 0.0;
    for _ in 0..20_000 {
        let q: Vec<f64> = limits.iter().map(|[lo, hi]| rng.random_range(*lo..=*hi)).collect();
        reach = reach.max((chain.base_from_flange(&q).translation.vector - shoulder).norm());
    }
    assert!((0.80..=0.86).contains(&reach), "largest reach from joint 2 to the flange {reach} m");
}

#[test]
fn the_fr3_built_in_the_scene_moves_as_its_urdf_says() {
    let root = common::root();
    let scene =
        Scene::load(&root.join("assets/feeding_scene.xml"), &root.join("assets/robots/fr3/robot.toml")).expect("the FR3 scene builds");
    let (robot, m) = (&scene.robot, &scene.model);
    let mut d = MjData::new(m);
    let site = |name| lookup(m, MjtObjBase::mjOBJ_SITE, name);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..50 {
        let q = random_q(robot, &mut rng);
        set_q(m, &mut d, robot, &q);
        let mujoco = world_from_site(&d, site("base_frame")).inverse() * world_from_site(&d, site("flange"));
        let urdf = robot.chain.base_from_flange(&q);
        let dp = (mujoco.translation.vector - urdf.translation.vector).norm();
        assert!(dp < 1e-9 && mujoco.rotation.angle_to(&urdf.rotation) < 1e-9, "q {q:?}: URDF and MuJoCo flanges {dp:e} m apart");
    }
    // The base stands where the robot TOML mounts it, and the joints keep the facts'
    // limits, damping and friction.
    set_q(m, &mut d, robot, &[0.0; 7]);
    let base = world_from_site(&d, site("base_frame")).translation.vector;
    assert!((base - Vector3::from(robot.file.mount.pos_m)).norm() < 1e-12, "base at {base:?}");
    for joint in &robot.chain.joints {
        let j = lookup(m, MjtObjBase::mjOBJ_JOINT, &joint.name);
        let dof = m.jnt_dofadr()[j] as usize;
        assert_eq!(Some(m.jnt_range()[j]), joint.range_rad, "{}", joint.name);
        assert_eq!((m.dof_damping()[dof], m.dof_frictionloss()[dof]), (0.003, 0.2), "{}", joint.name);
        let a = lookup(m, MjtObjBase::mjOBJ_ACTUATOR, &joint.name);
        assert_eq!(m.actuator_forcerange()[a], [-joint.effort_nm, joint.effort_nm], "{}", joint.name);
    }
}
