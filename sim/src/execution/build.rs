//! Builds one execution from its spec: draws what is drawn before the run, configures
//! the model, and picks each realism part, ideal or real, once. This is the only place
//! that asks which parts are real.

use super::anomalies::Anomalies;
use super::people::{PersonModel, RealPerson, ScriptedPerson};
use super::recorder::Recorder;
use super::sensors::{IdealSensors, RealSensors, SensorSuite};
use super::world::{Food, World};
use super::{ArmStart, CONTROL_HZ, Episode, RECORD_HZ};
use crate::anomaly::DrawContext;
use crate::behaviour::{Behaviour, Take};
use crate::clock::{Clock, ExactClock, JitteredClock};
use crate::controller::arm::Arm;
use crate::controller::course::Course;
use crate::controller::plan::{BowlMap, Plan, ScoopTiming, ToBowl, plan_scoop};
use crate::controller::planning::PlanningTask;
use crate::controller::scripted::ScriptedTask;
use crate::controller::timing::TaskTiming;
use crate::controller::{Controller, Task};
use crate::error::SimError;
use crate::ik::{IkParams, IkSolver, Pose};
use crate::microphone::Microphone;
use crate::person::Person;
use crate::population::{ExecutionSpec, stream_rng};
use crate::realism::{Part, RealismSpec};
use crate::scene::{Scene, world_from_site};
use crate::sensors::{force_torque::ForceTorque, joint_effort::JointEffort, mouth_camera::MouthCamera, room::Room};
use feedlab_dataset::ExecutionInfo;
use mujoco_rs::prelude::*;
use nalgebra::{Isometry3, Point3, Vector3};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Random streams of the anomaly injections.
const ANOMALY_STREAM_BASE: u64 = 1 << 42;
/// Random streams of the sensor and behaviour models, 8 per execution: 0 F/T, 1 effort,
/// 2 camera, 3 room, 4 behaviour, 5 latencies, 6 and 7 the control and record clocks.
const REALISM_STREAM_BASE: u64 = 1 << 43;
/// Food always left in the bowl, m: the last scoops of a session scrape the bottom.
const MIN_FOOD_M: f64 = 0.004;

/// What is drawn before the model exists: the streams, the timing with its latencies,
/// the anomaly, the seating.
pub(super) struct Draws {
    pub rng: ChaCha8Rng,
    pub anomaly_rng: ChaCha8Rng,
    pub timing: TaskTiming,
    pub base_to_bowl_s: f64,
    pub anomalies: Anomalies,
    pub seating_m: [f64; 3],
}

fn realism_rng(spec: &ExecutionSpec, k: u64) -> ChaCha8Rng {
    stream_rng(spec.seed, REALISM_STREAM_BASE + 8 * u64::from(spec.execution_id) + k)
}

impl Draws {
    pub fn new(spec: &ExecutionSpec, timing: &TaskTiming) -> Draws {
        let mut rng = stream_rng(spec.seed, u64::from(spec.execution_id));
        // The anomaly's draws and effects have their own stream: before its onset, an
        // execution with an injection is the same execution without it.
        let mut anomaly_rng = stream_rng(spec.seed, ANOMALY_STREAM_BASE + u64::from(spec.execution_id));
        let realism = &spec.realism;
        let base_to_bowl_s = timing.to_bowl_s;
        let timing = if realism.is_real(Part::Clock) { timing.with_latencies(&realism.clock, &mut realism_rng(spec, 5)) } else { *timing };
        // A planning robot's timing follows from the task: the anomaly is drawn against the
        // scripted timing and moved when the feeding motion's start is known.
        let end_of_run_s = if realism.is_real(Part::Planning) { f64::INFINITY } else { timing.total_s() };
        let at = DrawContext { feeding_start_s: timing.feeding_start_s(), end_of_run_s };
        let anomalies = Anomalies::new(spec.anomaly.map(|(kind, ranges)| kind.draw(&ranges, &at, &mut anomaly_rng)));
        let extra_seat = anomalies.seat_offset_m();
        let session_seat = if realism.is_real(Part::People) { spec.session.seat_m } else { [0.0; 3] };
        let jitter = spec.participant.seating_jitter_m;
        let seating_m = [0, 1, 2].map(|i| {
            let n: f64 = StandardNormal.sample(&mut rng);
            n * jitter + extra_seat[i] + session_seat[i]
        });
        Draws { rng, anomaly_rng, timing, base_to_bowl_s, anomalies, seating_m }
    }
}

/// The execution's model: the scene configured for the participant, the seating, the
/// session's bowl (planning robot) and the joints' friction (real sensors).
pub(super) fn model(scene: &Scene, spec: &ExecutionSpec, draws: &Draws) -> Result<MjModel, SimError> {
    let realism = &spec.realism;
    let mut model = scene.configure(&spec.participant, draws.seating_m, &spec.utensil)?;
    if realism.is_real(Part::Planning) {
        // The session's bowl stands where it was put down (a static body: no recompile).
        let bowl = &mut model.body_pos_mut()[scene.ids.bowl_body];
        bowl[0] += spec.session.bowl_m[0];
        bowl[1] += spec.session.bowl_m[1];
    }
    if realism.is_real(Part::Sensors) {
        for (&dof, mu) in scene.ids.arm_dof.iter().zip(realism.joint_effort.coulomb_nm) {
            model.dof_frictionloss_mut()[dof] = mu;
        }
    }
    Ok(model)
}

impl<'m> Episode<'m> {
    /// The execution of `spec` on `model` (from [`model`]) with `draws`.
    pub(super) fn build(
        scene: &'m Scene,
        spec: &ExecutionSpec,
        model: &'m MjModel,
        draws: Draws,
        start: ArmStart,
    ) -> Result<Self, SimError> {
        let Draws { mut rng, anomaly_rng, timing, base_to_bowl_s, anomalies, .. } = draws;
        let realism = &spec.realism;
        let ids = scene.ids.clone();
        let mut data = MjData::new(model);
        let dt_s = model.opt().timestep;
        let control_every = (1.0 / (CONTROL_HZ * dt_s)).round() as usize;
        let record_every = (1.0 / (RECORD_HZ * dt_s)).round() as usize;
        let (control_clock, record_clock) = clocks(spec, control_every, record_every, dt_s);
        data.forward();
        // The signals' frame: the arm's base link (the PR2's torso).
        let world_from_base = world_from_site(&data, ids.base_site);
        let setup = RobotSetup { scene, spec, timing: &timing, base_to_bowl_s, world_from_base, control_every, dt_s, start };
        // The arm's own model when the scene has it (the same solutions, faster).
        let (ik_model, ik_ids) = scene.ik_model(&spec.utensil).map_or_else(|| (model, (&ids).into()), |(m, i)| (m, i.clone()));
        let ik = IkSolver::new(ik_model, ik_ids, IkParams::default(), scene.robot.file.task.rest_posture_rad);
        let (controller, settle_residual_m, mut food) = setup.robot(model, ik, &mut data);
        let (person, spoonful) = person(spec, &mut rng);
        food.mass_kg *= spoonful;
        let n_steps = (controller.end_s() / dt_s).round() as usize;
        let nominal_mouth_m = Vector3::from(scene.nominal_mouth_m);
        Ok(Episode {
            world: World::new(data, ids, food),
            controller,
            sensors: sensors(spec),
            person,
            anomalies,
            control_clock,
            record_clock,
            recorder: Recorder::new(spec.execution_id, world_from_base, nominal_mouth_m, settle_residual_m, n_steps / record_every + 1),
            rng,
            anomaly_rng,
            dt_s,
            end_known_at_start: !realism.is_real(Part::Planning),
            info: info(spec),
        })
    }
}

/// What the robot is built from.
struct RobotSetup<'a> {
    scene: &'a Scene,
    spec: &'a ExecutionSpec,
    timing: &'a TaskTiming,
    base_to_bowl_s: f64,
    world_from_base: Isometry3<f64>,
    control_every: usize,
    dt_s: f64,
    start: ArmStart,
}

impl RobotSetup<'_> {
    /// The robot (solving its joint targets with `ik`), its arm settled on its start pose in `data` (returns the IK residual of
    /// settling, m), and the food in the bowl the robot plans its scoop in.
    fn robot<'m>(&self, model: &'m MjModel, mut ik: IkSolver<'m>, data: &mut MjData<&'m MjModel>) -> (Controller<'m>, f64, Food) {
        let (scene, spec, ids) = (self.scene, self.spec, &self.scene.ids);
        let (q, settle) = self.start_joints(&mut ik);
        let qpos = data.qpos_mut();
        for (adr, v) in ids.arm_qpos.iter().zip(q) {
            qpos[*adr] = v;
        }
        let ctrl = data.ctrl_mut();
        for (a, v) in ids.arm_actuators.iter().zip(q) {
            ctrl[*a] = v;
        }
        data.forward();
        let start = ik.forward(&q);
        let food = food(model, spec, data, ids.food);
        let shoulder_m = (self.world_from_base * Point3::from(scene.robot.shoulder_m())).coords;
        let bowl = BowlMap { centre_m: food.centre_m, half_height_m: food.half_height_m };
        let task = feeding_task(scene, spec, self.timing, self.base_to_bowl_s, &bowl, shoulder_m, start);
        let limits = spec.realism.is_real(Part::Planning).then(|| velocity_limits(scene));
        let arm = Arm::new(ik, q, self.control_every, self.dt_s, scene.servo_lead_s(), limits);
        (Controller::new(task, arm), settle, food)
    }
}

impl RobotSetup<'_> {
    /// The arm's joints at the start (with the IK residual of reaching home, m): where
    /// the session's previous execution left a planning robot, else at home.
    fn start_joints(&self, ik: &mut IkSolver<'_>) -> ([f64; 7], f64) {
        if let (true, ArmStart::At { q_rad }) = (self.spec.realism.is_real(Part::Planning), self.start) {
            return (q_rad, 0.0);
        }
        let task = &self.scene.robot.file.task;
        let home_m = Vector3::from(task.home_m) + Vector3::x() * self.spec.utensil.length_m;
        let home = Pose { position_m: (self.world_from_base * Point3::from(home_m)).coords, rotation: self.world_from_base.rotation };
        let mut q = task.rest_posture_rad;
        let settle = ik.solve_for(&mut q, &home, 200);
        (q, settle)
    }
}

/// The food in the bowl: lower for each earlier scoop of a planning robot's session.
fn food(model: &MjModel, spec: &ExecutionSpec, data: &MjData<&MjModel>, site: usize) -> Food {
    let centre_m = Vector3::from(data.site_xpos()[site]);
    let mut food = Food::new(centre_m, model.site_size()[site], spec.food.mass_kg, spec.food.viscosity_ns_per_m);
    if spec.realism.is_real(Part::Planning) {
        let density = spec.realism.planning.food_density_kg_per_m3;
        let area_m2 = std::f64::consts::PI * food.radius_m * food.radius_m;
        let eaten_m = f64::from(spec.index_in_session) * spec.food.mass_kg / (density * area_m2);
        let drop_m = eaten_m.min(2.0 * food.half_height_m - MIN_FOOD_M).max(0.0);
        food.half_height_m -= drop_m / 2.0;
        food.centre_m.z -= drop_m / 2.0;
    }
    food
}

/// The feeding task: scripted timing, or planned from what the robot sees.
fn feeding_task(
    scene: &Scene,
    spec: &ExecutionSpec,
    timing: &TaskTiming,
    base_to_bowl_s: f64,
    bowl: &BowlMap,
    shoulder_m: Vector3<f64>,
    start: Pose,
) -> Box<dyn Task> {
    let planning = spec.realism.is_real(Part::Planning).then_some(spec.realism.planning);
    let start_latency_s = timing.to_bowl_s - base_to_bowl_s;
    let to_bowl =
        planning.map_or(ToBowl::Fixed(timing.to_bowl_s), |p| ToBowl::AtSpeed(start_latency_s.max(0.0), p.transport_speed_m_per_s));
    let scoop = ScoopTiming { to_bowl, dip_s: timing.dip_s, drag_s: timing.drag_s, lift_s: timing.lift_s };
    let mut plan = Plan::default();
    let lift = plan_scoop(&mut plan, bowl, shoulder_m, start, &scoop);
    let nominal_mouth_m = Vector3::from(scene.nominal_mouth_m);
    let course = Course::new(plan, lift, timing, planning.map(|p| p.transport_speed_m_per_s), nominal_mouth_m);
    match planning {
        None => Box::new(ScriptedTask::new(course, *timing)),
        Some(p) => Box::new(PlanningTask::new(course, *timing, p)),
    }
}

/// The joints' velocity limits the planning robot's controller keeps to, rad/s.
fn velocity_limits(scene: &Scene) -> [f64; 7] {
    std::array::from_fn(|i| scene.robot.chain.joints.get(i).map_or(f64::INFINITY, |j| j.velocity_rad_per_s))
}

/// The control and record loops' clocks: exact, or late by the clock's jitter.
fn clocks(spec: &ExecutionSpec, control_every: usize, record_every: usize, dt_s: f64) -> (Box<dyn Clock>, Box<dyn Clock>) {
    let realism = &spec.realism;
    if realism.is_real(Part::Clock) {
        (
            Box::new(JitteredClock::new(control_every, dt_s, realism.clock, realism_rng(spec, 6))),
            Box::new(JitteredClock::new(record_every, dt_s, realism.clock, realism_rng(spec, 7))),
        )
    } else {
        (Box::new(ExactClock::new(control_every)), Box::new(ExactClock::new(record_every)))
    }
}

/// The sensors: ideal, or the real measurement chains.
fn sensors(spec: &ExecutionSpec) -> Box<dyn SensorSuite> {
    let realism: &RealismSpec = &spec.realism;
    if !realism.is_real(Part::Sensors) {
        return Box::new(IdealSensors::default());
    }
    Box::new(RealSensors {
        ft: ForceTorque::new(realism.force_torque, realism_rng(spec, 0)),
        effort: JointEffort::new(realism.joint_effort, realism_rng(spec, 1)),
        camera: MouthCamera::new(realism.camera, realism_rng(spec, 2)),
        room: Room::new(realism.microphone, &spec.session, RECORD_HZ, realism_rng(spec, 3)),
        microphone: Microphone::new(0.0),
    })
}

/// The person, scripted or real, and the share of the nominal spoonful this take holds.
fn person(spec: &ExecutionSpec, rng: &mut ChaCha8Rng) -> (Box<dyn PersonModel>, f64) {
    let realism = &spec.realism;
    if !realism.is_real(Part::People) {
        return (Box::new(ScriptedPerson::new(Person::new(spec.participant.clone(), rng))), 1.0);
    }
    let traits = spec.participant.traits.times(spec.session.traits);
    let behaviour = Behaviour::new(realism.person, &realism.people, traits, realism_rng(spec, 4));
    let take: Take = behaviour.take();
    let person = Person::new(take.participant(&spec.participant), rng).with_retake(take.retake);
    (Box::new(RealPerson::new(person, behaviour, realism.microphone.sensitivity_dbfs)), take.spoonful)
}

/// The execution's facts known before it runs (the rest come from the recorder).
fn info(spec: &ExecutionSpec) -> ExecutionInfo {
    ExecutionInfo {
        execution_id: spec.execution_id,
        participant_id: spec.participant.id,
        set: spec.set.clone(),
        food: spec.food.name.clone(),
        utensil: spec.utensil.name.clone(),
        min_tip_mouth_distance_m: f64::INFINITY,
        max_contact_force_n: 0.0,
        lip_contact: false,
        max_ik_residual_m: 0.0,
        mujoco_warnings: 0,
        behaviour: Default::default(),
    }
}
