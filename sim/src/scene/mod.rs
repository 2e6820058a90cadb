//! The MuJoCo feeding scene: the world from its MJCF (person, table, bowl, the hand and
//! obstacle anomalies use), the robot from its URDF and robot TOML, the utensil from the
//! scenario, assembled with MuJoCo's model editing API and compiled; then its parts
//! found by name, and what a scenario varies set (the person's seat, the utensil).

pub mod arm_model;
pub mod tissue;
pub mod utensil;

use crate::error::SimError;
use crate::population::Participant;
use crate::realism::{ContactsSpec, Part};
use crate::robot::{ARM_DOF, Robot, build};
use crate::scenario::UtensilSpec;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Stiffest neck spring the 2 ms step integrates stably with the head's armature, N m/rad.
pub const MAX_NECK_STIFFNESS_NM_PER_RAD: f64 = 4.0;
/// Largest bend of the softest utensil's neck, rad.
const MAX_NECK_TRAVEL_RAD: f64 = 0.6;
/// The person's head posture actuators.
pub const HEAD_ACTUATORS: [&str; 6] = ["head_x", "head_y", "head_z", "neck_yaw", "neck_pitch", "neck_roll"];

/// Ids of everything the simulator reads or drives.
#[derive(Debug, Clone)]
pub struct SceneIds {
    /// The site at the arm's base link: the frame the signals are given in.
    pub base_site: usize,
    /// The site at the arm's flange.
    pub flange_site: usize,
    /// qpos address of each arm joint.
    pub arm_qpos: [usize; 7],
    /// dof address of each arm joint.
    pub arm_dof: [usize; 7],
    /// Joint limits of each arm joint (`None` for continuous joints).
    pub arm_limits: [Option<[f64; 2]>; 7],
    /// Arm actuator ids.
    pub arm_actuators: [usize; 7],
    /// Head actuator ids.
    pub head_actuators: [usize; 6],
    /// Upper and lower lip actuator ids.
    pub lip_actuators: [usize; 2],
    /// The utensil body (handle; the F/T sensor's child side).
    pub utensil_body: usize,
    /// The utensil's head (bowl or tines), on its bending neck.
    pub utensil_head_body: usize,
    /// The utensil's neck joint.
    pub utensil_flex_joint: usize,
    /// The person's root body.
    pub person_body: usize,
    /// The bowl body.
    pub bowl_body: usize,
    /// Spoon tip, bowl, mouth, F/T, camera and food sites.
    pub spoon_tip: usize,
    /// Centre of the spoon's bowl.
    pub spoon_bowl: usize,
    /// The mouth target.
    pub mouth: usize,
    /// The wrist camera frame.
    pub camera: usize,
    /// The food volume in the bowl.
    pub food: usize,
    /// Utensil geoms (handle, bowl).
    pub utensil_geoms: [usize; 2],
    /// Lip geoms.
    pub lip_geoms: [usize; 2],
    /// sensordata address of the F/T force.
    pub ft_force_adr: usize,
    /// The F/T sensor site.
    pub ft_site: usize,
    /// The arm's collision geom the hand and obstacles aim at (the robot's `forearm`).
    pub forearm_geom: usize,
    /// The hand's three slide actuators (x, y, z).
    pub hand_actuators: [usize; 3],
    /// The hand's rest position, world frame, m.
    pub hand_rest_m: [f64; 3],
    /// Mocap index of the obstacle.
    pub obstacle_mocap: usize,
}

/// A loaded scene.
#[derive(Debug)]
pub struct Scene {
    /// The compiled model with its nominal values (and the nominal utensil).
    pub model: MjModel,
    /// The world's MJCF.
    pub path: PathBuf,
    /// The robot in it.
    pub robot: Robot,
    /// Ids of its parts.
    pub ids: SceneIds,
    /// Compiled variants of the model, one per utensil.
    pub variants: BTreeMap<String, MjModel>,
    /// The arm with each utensil alone, for the inverse kinematics ([`arm_model`]).
    arm_variants: BTreeMap<String, (MjModel, arm_model::IkIds)>,
    /// Where the scene seats a nominal person's mouth, world frame, m: the robot's
    /// prior before its camera has seen the face.
    pub nominal_mouth_m: [f64; 3],
    /// Soft tissue and the robot's own controller (`None`: rigid contacts, stiff servos).
    pub contacts: Option<ContactsSpec>,
}

fn id(model: &MjModel, path: &Path, kind: MjtObjBase, kind_name: &'static str, name: &str) -> Result<usize, SimError> {
    model.name_to_id(kind, name).ok_or_else(|| SimError::MissingElement {
        path: path.to_path_buf(),
        kind: kind_name,
        name: name.to_string(),
    })
}

fn mocap(model: &MjModel, path: &Path, name: &str) -> Result<usize, SimError> {
    let body = id(model, path, MjtObjBase::mjOBJ_BODY, "body", name)?;
    usize::try_from(model.body_mocapid()[body]).map_err(|_| SimError::MissingElement {
        path: path.to_path_buf(),
        kind: "mocap body",
        name: name.to_string(),
    })
}

/// The utensil of a scene loaded without a scenario: a 17 cm, 30 g spoon.
pub fn nominal_utensil() -> UtensilSpec {
    UtensilSpec { name: "nominal".into(), length_m: 0.17, mass_kg: 0.03, bowl_width_m: 0.036, stiffness_nm_per_rad: 4.0 }
}

/// A site's pose in the world.
pub fn world_from_site<M: mujoco_rs::wrappers::mj_model::traits::ModelType>(data: &MjData<M>, site: usize) -> Isometry3<f64> {
    let p = data.site_xpos()[site];
    let r = crate::ik::site_rotation(&data.site_xmat()[site]);
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), UnitQuaternion::from_rotation_matrix(&r))
}

impl Scene {
    /// Loads the scene a scenario names, with its robot and a compiled variant for each
    /// of its utensils.
    pub fn for_scenario(scenario: &crate::Scenario) -> Result<Scene, SimError> {
        let realism = &scenario.file.realism;
        let contacts = realism.is_real(Part::Contacts).then_some(realism.contacts);
        let mut scene = Scene::load_with(&scenario.scene_path, &scenario.robot_path, contacts)?;
        scene.prepare(&scenario.file.utensil)?;
        Ok(scene)
    }

    /// Loads the world's MJCF at `path` and the robot TOML at `robot_path`, assembles
    /// them with the nominal utensil and resolves the parts: the ideal scene, with rigid
    /// contacts and the robot file's stiff servos.
    pub fn load(path: &Path, robot_path: &Path) -> Result<Scene, SimError> {
        Scene::load_with(path, robot_path, None)
    }

    /// [`Scene::load`], with soft tissue and the robot's own joint controller when
    /// `contacts` is given.
    pub fn load_with(path: &Path, robot_path: &Path, contacts: Option<ContactsSpec>) -> Result<Scene, SimError> {
        let robot = Robot::load(robot_path)?;
        let model = assemble(path, &robot, &nominal_utensil(), contacts.as_ref())?;
        let ids = Scene::resolve(&model, path, &robot)?;
        let nominal_mouth_m = {
            let mut data = MjData::new(&model);
            data.forward();
            data.site_xpos()[ids.mouth]
        };
        Ok(Scene {
            model,
            path: path.to_path_buf(),
            robot,
            ids,
            variants: BTreeMap::new(),
            arm_variants: BTreeMap::new(),
            nominal_mouth_m,
            contacts,
        })
    }

    fn resolve(model: &MjModel, path: &Path, robot: &Robot) -> Result<SceneIds, SimError> {
        let body = |n| id(model, path, MjtObjBase::mjOBJ_BODY, "body", n);
        let site = |n| id(model, path, MjtObjBase::mjOBJ_SITE, "site", n);
        let geom = |n| id(model, path, MjtObjBase::mjOBJ_GEOM, "geom", n);
        let actuator = |n| id(model, path, MjtObjBase::mjOBJ_ACTUATOR, "actuator", n);
        let arm_model::IkIds { arm_qpos, arm_dof, arm_limits, .. } = arm_model::resolve(model, path, robot)?;
        let mut arm_actuators = [0; ARM_DOF];
        for (slot, joint) in arm_actuators.iter_mut().zip(&robot.chain.joints) {
            *slot = actuator(&joint.name)?;
        }
        let mut head_actuators = [0; 6];
        for (slot, name) in head_actuators.iter_mut().zip(HEAD_ACTUATORS) {
            *slot = actuator(name)?;
        }
        let ft = id(model, path, MjtObjBase::mjOBJ_SENSOR, "sensor", "ft_force")?;
        Ok(SceneIds {
            base_site: site(build::BASE_SITE)?,
            flange_site: site(build::FLANGE_SITE)?,
            arm_qpos,
            arm_dof,
            arm_limits,
            arm_actuators,
            head_actuators,
            lip_actuators: [actuator("upper_lip")?, actuator("lower_lip")?],
            utensil_body: body("utensil")?,
            utensil_head_body: body("utensil_head")?,
            utensil_flex_joint: id(model, path, MjtObjBase::mjOBJ_JOINT, "joint", "utensil_flex")?,
            person_body: body("person")?,
            bowl_body: body("bowl")?,
            spoon_tip: site("spoon_tip")?,
            spoon_bowl: site("spoon_bowl")?,
            mouth: site("mouth")?,
            camera: site("wrist_camera")?,
            food: site("food")?,
            utensil_geoms: [geom("utensil_handle")?, geom("utensil_bowl")?],
            lip_geoms: [geom("upper_lip")?, geom("lower_lip")?],
            ft_force_adr: model.sensor_adr()[ft] as usize,
            ft_site: site("ft_sensor")?,
            forearm_geom: geom(&robot.file.task.forearm)?,
            hand_actuators: [actuator("hand_x")?, actuator("hand_y")?, actuator("hand_z")?],
            hand_rest_m: model.body_pos()[body("hand")?],
            obstacle_mocap: mocap(model, path, "obstacle")?,
        })
    }

    /// A copy of the model set up for one execution: the utensil's compiled variant, with
    /// the person seated at the participant's mouth offset plus this execution's seating.
    pub fn configure(&self, participant: &Participant, seating_m: [f64; 3], utensil: &UtensilSpec) -> Result<MjModel, SimError> {
        let mut model = match self.variants.get(&utensil.name) {
            Some(m) => m.clone(),
            None => self.compile_variant(utensil)?,
        };
        // Stiffness and the person's seat need no recompilation: the person is a static
        // body, and stiffness does not change any collision bound.
        // A spring stiffer than MAX_NECK_STIFFNESS would ring faster than the 2 ms step can
        // follow; beyond it, the neck's travel shrinks instead (joint limits are solved
        // implicitly), so a metal fork stays all but rigid.
        let k = utensil.stiffness_nm_per_rad;
        let flex = self.ids.utensil_flex_joint;
        model.jnt_stiffness_mut()[flex] = k.min(MAX_NECK_STIFFNESS_NM_PER_RAD);
        let travel = MAX_NECK_TRAVEL_RAD * (MAX_NECK_STIFFNESS_NM_PER_RAD / k).min(1.0);
        model.jnt_range_mut()[flex] = [-travel, travel];
        // The person is a static body: moving it needs no recompilation. The torso
        // frame's axes are the world's, so torso offsets move it directly.
        let nominal = self.model.body_pos()[self.ids.person_body];
        model.body_pos_mut()[self.ids.person_body] = [
            nominal[0] + participant.mouth_offset_m[0] + seating_m[0],
            nominal[1] + participant.mouth_offset_m[1] + seating_m[1],
            nominal[2] + participant.mouth_offset_m[2] + seating_m[2],
        ];
        Ok(model)
    }

    /// Compiles the scene with `utensil`'s length, bowl width and mass. The utensil's
    /// geometry changes its collision bounds, so it goes through MuJoCo's compiler.
    pub fn compile_variant(&self, utensil: &UtensilSpec) -> Result<MjModel, SimError> {
        assemble(&self.path, &self.robot, utensil, self.contacts.as_ref())
    }

    /// Compiles a variant for each of `utensils` ahead of the executions that use it.
    pub fn prepare(&mut self, utensils: &[UtensilSpec]) -> Result<(), SimError> {
        for u in utensils {
            if !self.variants.contains_key(&u.name) {
                let model = self.compile_variant(u)?;
                self.variants.insert(u.name.clone(), model);
                let arm = arm_model::assemble_arm(&self.path, &self.robot, u)?;
                self.arm_variants.insert(u.name.clone(), arm);
            }
        }
        Ok(())
    }

    /// The arm with `utensil` alone, for the inverse kinematics, if prepared (the whole
    /// scene gives the same solutions, more slowly).
    pub fn ik_model(&self, utensil: &UtensilSpec) -> Option<(&MjModel, &arm_model::IkIds)> {
        self.arm_variants.get(&utensil.name).map(|(m, ids)| (m, ids))
    }

    /// What the arm's servos add to their position command per unit of commanded joint
    /// velocity, s: the robot's own controller damps the velocity *error* (its
    /// derivative gain over its proportional gain), the ideal servos the velocity.
    pub fn servo_lead_s(&self) -> [f64; ARM_DOF] {
        match self.contacts {
            Some(_) => self.robot.file.controller.lead_s(),
            None => [0.0; ARM_DOF],
        }
    }
}

/// The world's MJCF at `path` with `robot` and `utensil` added, compiled; with soft
/// tissue and the robot's own joint controller when `contacts` is given.
pub fn assemble(path: &Path, robot: &Robot, utensil: &UtensilSpec, contacts: Option<&ContactsSpec>) -> Result<MjModel, SimError> {
    let err = |message: String| SimError::Scene { path: path.to_path_buf(), message };
    let mut spec = MjSpec::from_xml(path).map_err(|e| err(e.to_string()))?;
    let gains = match contacts {
        Some(contacts) => {
            tissue::add_tissue(&mut spec, path, contacts)?;
            robot.file.controller.gains()
        }
        None => robot.file.servo.clone(),
    };
    let flange = build::add_arm(robot, &mut spec, path, &gains)?;
    utensil::add_utensil(&mut spec, path, robot, &flange, utensil)?;
    spec.compile().map_err(|e| err(e.to_string()))
}
