//! Robots from URDF (`assets/robots/`): the PR2 described as a URDF equals the scene's
//! hand-written arm, and bad robot descriptions are refused by file and element.

mod common;

use feedlab_sim::Scene;
use feedlab_sim::error::SimError;
use feedlab_sim::robot::Robot;
use feedlab_sim::scene::ARM_JOINTS;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

fn pr2() -> Robot {
    Robot::load(&common::root().join("assets/robots/pr2/robot.toml")).expect("the PR2 loads")
}

fn scene() -> Scene {
    Scene::load(&common::root().join("assets/feeding_scene.xml")).expect("the scene loads")
}

/// A site's pose in the world from MuJoCo's data.
fn world_from_site(m: &MjModel, d: &MjData<&MjModel>, site: &str) -> Isometry3<f64> {
    let i = m.name_to_id(MjtObjBase::mjOBJ_SITE, site).expect(site);
    let p = d.site_xpos()[i];
    let r = d.site_xmat()[i];
    let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]));
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), UnitQuaternion::from_rotation_matrix(&rotation))
}

#[test]
fn the_pr2_urdf_has_the_scene_arms_kinematics_within_a_nanometre() {
    let robot = pr2();
    let scene = scene();
    let m = &scene.model;
    let mut d = MjData::new(m);
    let names: Vec<&str> = robot.chain.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ARM_JOINTS.to_vec());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    for _ in 0..50 {
        let q: Vec<f64> = robot.chain.joints.iter().map(|j| {
            let [lo, hi] = j.range_rad.unwrap_or([-3.0, 3.0]);
            rng.random_range(lo..=hi)
        }).collect();
        for (name, v) in ARM_JOINTS.iter().zip(&q) {
            let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, name).expect(name);
            d.qpos_mut()[m.jnt_qposadr()[j] as usize] = *v;
        }
        d.forward();
        let mujoco = world_from_site(m, &d, "torso_frame").inverse() * world_from_site(m, &d, "tool_frame");
        let urdf = robot.chain.base_from_flange(&q);
        let dp = (mujoco.translation.vector - urdf.translation.vector).norm();
        let dr = mujoco.rotation.angle_to(&urdf.rotation);
        assert!(dp < 1e-9 && dr < 1e-9, "q {q:?}: flange off by {dp:e} m and {dr:e} rad");
    }
}

#[test]
fn the_pr2_urdf_has_the_scene_arms_masses_ranges_and_damping() {
    let robot = pr2();
    let scene = scene();
    let m = &scene.model;
    for joint in &robot.chain.joints {
        let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, &joint.name).expect(&joint.name);
        assert_eq!(m.jnt_limited()[j], joint.range_rad.is_some(), "{}: limited", joint.name);
        if let Some([lo, hi]) = joint.range_rad {
            assert_eq!(m.jnt_range()[j], [lo, hi], "{}: range", joint.name);
        }
        let dof = m.jnt_dofadr()[j] as usize;
        assert_eq!(m.dof_damping()[dof], joint.damping, "{}: damping", joint.name);
        assert_eq!(m.dof_armature()[dof], robot.file.armature.get(&joint.name).copied().unwrap_or(0.0), "{}: armature", joint.name);
        // The body the joint moves: its child link and the links fixed to it.
        let b = m.jnt_bodyid()[j] as usize;
        assert!((m.body_mass()[b] - joint.body.mass_kg).abs() < 1e-12, "{}: mass {} vs {}", joint.name, m.body_mass()[b], joint.body.mass_kg);
        let ipos = m.body_ipos()[b];
        let com = joint.body.com_m;
        assert!((Vector3::from(ipos) - com).norm() < 1e-9, "{}: centre of mass {ipos:?} vs {com:?}", joint.name);
    }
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
    let (_, e) = refused(|t| t.replace("name=\"r_wrist_roll_joint\" type=\"continuous\"", "name=\"r_wrist_roll_joint\" type=\"fixed\""), same);
    assert!(e.contains("pr2_right_arm.urdf") && e.contains("chain torso_lift_link -> r_gripper_tool_frame") && e.contains("found 6"), "{e}");
    // A prismatic joint in the chain.
    let (_, e) = refused(|t| t.replace("name=\"r_elbow_flex_joint\" type=\"revolute\"", "name=\"r_elbow_flex_joint\" type=\"prismatic\""), same);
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
    // An unknown key of the TOML.
    let (err, e) = refused(same, |t| format!("{t}\ngripper = \"none\"\n"));
    assert!(matches!(err, SimError::ScenarioSyntax { .. }) && e.contains("robot.toml") && e.contains("gripper"), "{e}");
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
