//! The scene (the world's MJCF with the PR2 from its URDF) compiles in MuJoCo and
//! matches the PR2 reference facts.

use feedlab_sim::Scene;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::MjtObjBase;

use crate::common;

fn scene() -> Scene {
    let root = common::root();
    Scene::load(&root.join("assets/feeding_scene.xml"), &root.join("assets/robots/pr2/robot.toml")).expect("the scene loads")
}

#[test]
#[allow(clippy::approx_constant)] // the PR2 description's own rounded limits
fn joint_ranges_match_the_pr2_description() {
    let scene = scene();
    let m = &scene.model;
    let expected: [(&str, Option<[f64; 2]>); 7] = [
        ("r_shoulder_pan_joint", Some([-2.2854, 0.7146])),
        ("r_shoulder_lift_joint", Some([-0.5236, 1.3963])),
        ("r_upper_arm_roll_joint", Some([-3.9, 0.8])),
        ("r_elbow_flex_joint", Some([-2.3213, 0.0])),
        ("r_forearm_roll_joint", None),
        ("r_wrist_flex_joint", Some([-2.18, 0.0])),
        ("r_wrist_roll_joint", None),
    ];
    for (name, range) in expected {
        let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, name).expect(name);
        assert_eq!(m.jnt_limited()[j], range.is_some(), "{name}: limited");
        if let Some([lo, hi]) = range {
            let [a, b] = m.jnt_range()[j];
            assert!((a - lo).abs() < 1e-9 && (b - hi).abs() < 1e-9, "{name}: range [{a}, {b}]");
        }
    }
    assert_eq!(scene.robot.chain.joints.len(), 7);
}

#[test]
fn link_masses_and_damping_match_the_pr2_description() {
    let scene = scene();
    let m = &scene.model;
    for (body, mass) in [
        ("r_shoulder_pan_link", 25.799322),
        ("r_shoulder_lift_link", 2.74988),
        ("r_upper_arm_roll_link", 6.01769),
        ("r_elbow_flex_link", 1.90327),
        ("r_forearm_roll_link", 2.57968),
        ("r_wrist_flex_link", 0.61402),
        ("r_wrist_roll_link", 0.58007),
    ] {
        let b = m.name_to_id(MjtObjBase::mjOBJ_BODY, body).expect(body);
        assert!((m.body_mass()[b] - mass).abs() < 1e-6, "{body}: mass {}", m.body_mass()[b]);
    }
    for (joint, damping, armature) in [
        ("r_shoulder_pan_joint", 10.0, 0.0),
        ("r_shoulder_lift_joint", 10.0, 0.0),
        ("r_upper_arm_roll_joint", 0.1, 0.01),
        ("r_elbow_flex_joint", 1.0, 0.0),
        ("r_forearm_roll_joint", 0.1, 0.01),
        ("r_wrist_flex_joint", 0.1, 0.0),
        ("r_wrist_roll_joint", 0.1, 0.01),
    ] {
        let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, joint).expect(joint);
        let dof = m.jnt_dofadr()[j] as usize;
        assert!((m.dof_damping()[dof] - damping).abs() < 1e-9, "{joint}: damping");
        assert!((m.dof_armature()[dof] - armature).abs() < 1e-9, "{joint}: armature");
    }
}

#[test]
fn reach_at_the_zero_pose_matches_the_reference() {
    let scene = scene();
    let m = &scene.model;
    let mut data = MjData::new(m);
    data.forward();
    let pan = data.xpos()[m.name_to_id(MjtObjBase::mjOBJ_BODY, "r_shoulder_pan_link").expect("pan")];
    let wrist = data.xpos()[m.name_to_id(MjtObjBase::mjOBJ_BODY, "r_wrist_flex_link").expect("wrist")];
    let tool = data.site_xpos()[m.name_to_id(MjtObjBase::mjOBJ_SITE, "flange").expect("flange")];
    let horizontal = |p: [f64; 3]| ((p[0] - pan[0]).powi(2) + (p[1] - pan[1]).powi(2)).sqrt();
    assert!((horizontal(wrist) - 0.821).abs() < 0.005, "wrist reach {}", horizontal(wrist));
    assert!((horizontal(tool) - 1.001).abs() < 0.005, "tool reach {}", horizontal(tool));
    // The pan axis sits 0.79 to 1.12 m above the floor depending on torso lift.
    assert!((0.79..=1.12).contains(&pan[2]), "pan axis height {}", pan[2]);
}

#[test]
fn the_scene_has_its_instruments() {
    let scene = scene();
    let m = &scene.model;
    for site in ["ft_sensor", "spoon_tip", "mouth", "wrist_camera", "food"] {
        assert!(m.name_to_id(MjtObjBase::mjOBJ_SITE, site).is_some(), "site {site}");
    }
    for sensor in ["ft_force", "ft_torque"] {
        assert!(m.name_to_id(MjtObjBase::mjOBJ_SENSOR, sensor).is_some(), "sensor {sensor}");
    }
    assert_eq!(m.ffi().nu, 18, "7 arm, 6 head, 2 lip and 3 hand actuators");
}
