//! One feeding execution, recorded at 20 Hz. `build.rs` picks its parts once — the
//! robot's task (scripted or planning), its sensors (ideal or real), the person
//! (scripted or real), the clocks (exact or jittered) — and `Episode::run` steps them
//! through one fixed pipeline: robot plans from what it senses, sensors read the world,
//! at the control tick the robot commands the arm and the person and the anomaly act,
//! at the record tick the sample is logged, then the physics steps.

mod anomalies;
mod build;
mod people;
mod recorder;
mod sensors;
mod world;

pub use crate::controller::timing::TaskTiming;
pub use people::{PersonCommand, PersonModel, PersonView};
pub use sensors::{Occlusion, SensorSuite};

use crate::clock::Clock;
use crate::controller::Controller;
use crate::error::SimError;
use crate::microphone::Sound;
use crate::population::ExecutionSpec;
use crate::scene::{Scene, SceneIds};
use anomalies::Anomalies;
use feedlab_dataset::{Execution, ExecutionInfo, Sample};
use mujoco_rs::prelude::*;
use rand_chacha::ChaCha8Rng;
use recorder::Recorder;
use world::World;

/// Rates of the loops, as on the robot.
const CONTROL_HZ: f64 = 50.0;
const RECORD_HZ: f64 = feedlab_dataset::channels::SAMPLE_RATE_HZ;

/// What an [`Observer`] sees at each 20 Hz sample: the simulation state behind it.
pub struct SampleView<'a, 'm> {
    /// The sample just recorded.
    pub sample: &'a Sample,
    /// The simulation state at the sample.
    pub data: &'a MjData<&'m MjModel>,
    /// The scene's ids.
    pub ids: &'a SceneIds,
    /// The true mouth target, world frame, m.
    pub true_mouth_m: [f64; 3],
    /// The camera's mouth estimate, world frame, m.
    pub estimate_m: [f64; 3],
    /// The F/T force on the utensil, world frame, N.
    pub ft_force_world_n: [f64; 3],
}

/// A side channel that sees every sample as it is recorded (e.g. a Rerun logger).
pub trait Observer {
    /// Called once per 20 Hz sample.
    fn sample(&mut self, view: &SampleView<'_, '_>);

    /// Called before every physics step, with the controls and applied forces set
    /// (benchmarks replay these against bare `mj_step`).
    fn physics_step(&mut self, _data: &MjData<&MjModel>) {}
}

/// Where the arm is when an execution starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArmStart {
    /// At the robot's home pose: every execution of a scripted robot; of a planning
    /// robot's session, the first and any after an anomalous one (staged anomalies end
    /// with the run stopped and the arm put back at home, as an experimenter would: an arm
    /// left pressed into an obstacle or the table would make the rest of the session one
    /// long failure).
    Home,
    /// Where the session's previous, normal execution left it (a planning robot is not
    /// reset between the scoops of a session).
    At {
        /// The arm's joint angles, rad.
        q_rad: [f64; 7],
    },
}

/// A simulated execution and where it left the arm.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The recorded execution.
    pub execution: Execution,
    /// Where the session's next execution starts.
    pub end: ArmStart,
}

/// Simulates one execution from home and records it (a planning robot's later executions
/// of a session start where the previous one ended: [`crate::generate::simulate_one`]
/// simulates an execution as its dataset holds it).
pub fn simulate(scene: &Scene, spec: &ExecutionSpec) -> Result<Execution, SimError> {
    simulate_with(scene, spec, &TaskTiming::default(), None)
}

/// Simulates one execution from home with the given task timing, showing each sample to
/// `observer`.
pub fn simulate_with(
    scene: &Scene,
    spec: &ExecutionSpec,
    timing: &TaskTiming,
    observer: Option<&mut dyn Observer>,
) -> Result<Execution, SimError> {
    Ok(simulate_from(scene, spec, timing, ArmStart::Home, observer)?.execution)
}

/// Simulates one execution with its arm starting at `start` (ignored by a scripted
/// robot, which starts at home).
pub fn simulate_from(
    scene: &Scene,
    spec: &ExecutionSpec,
    timing: &TaskTiming,
    start: ArmStart,
    observer: Option<&mut dyn Observer>,
) -> Result<Simulated, SimError> {
    let draws = build::Draws::new(spec, timing);
    let model = build::model(scene, spec, &draws)?;
    let mut episode = Episode::build(scene, spec, &model, draws, start)?;
    episode.run(observer)?;
    Ok(episode.finish())
}

/// One execution's parts, built by [`build`].
struct Episode<'m> {
    world: World<'m>,
    controller: Controller<'m>,
    sensors: Box<dyn SensorSuite>,
    person: Box<dyn PersonModel>,
    anomalies: Anomalies,
    control_clock: Box<dyn Clock>,
    record_clock: Box<dyn Clock>,
    recorder: Recorder,
    /// The execution's main stream (seating, the person's tremor, the ideal camera, the microphone).
    rng: ChaCha8Rng,
    /// The anomaly's own stream.
    anomaly_rng: ChaCha8Rng,
    dt_s: f64,
    /// Whether the run's end was known when the anomaly was drawn (scripted timing).
    end_known_at_start: bool,
    info: ExecutionInfo,
}

impl Episode<'_> {
    /// The step pipeline, to the end of the run.
    fn run(&mut self, mut observer: Option<&mut dyn Observer>) -> Result<(), SimError> {
        let mut step = 0;
        while step < self.end_step() {
            let t = step as f64 * self.dt_s;
            let seen = self.sensors.observation(t, &self.world);
            self.controller.replan(&seen, &mut self.anomalies);
            let fresh = self.sensors.on_physics_step(t, &self.world, self.anomalies.occlusion(t));
            self.controller.see_mouth(fresh);
            if self.control_clock.due(step) {
                let residual = self.controller.tick(step, t, &self.anomalies);
                self.recorder.ik_residual(residual);
                self.act_person(t);
            }
            if self.record_clock.due(step) {
                let occlusion = self.anomalies.occlusion(t);
                let fresh = self.sensors.on_record_tick(&self.world, occlusion, &mut self.rng, &mut self.anomaly_rng);
                self.controller.see_mouth(fresh);
                self.record(t, observer.as_deref_mut())?;
            }
            self.world.command_arm(self.controller.servo(step));
            self.world.apply_food_forces(self.person.lips(), self.person.take_duration_s(), t);
            self.anomalies.forces(t, &mut self.world);
            if let Some(observer) = observer.as_deref_mut() {
                observer.physics_step(&self.world.data);
            }
            self.world.mj_step();
            step += 1;
        }
        Ok(())
    }

    /// The physics step the run ends at (it moves while a planning robot decides).
    fn end_step(&self) -> usize {
        (self.controller.end_s() / self.dt_s).round() as usize
    }

    /// The person acts on the spoon where it is, the anomaly changes what they and the
    /// world do, and the utensil's contacts are noted.
    fn act_person(&mut self, t: f64) {
        let tip_to_mouth_m = (self.world.tip_m() - self.world.mouth_m()).norm();
        let view = PersonView { tip_to_mouth_m, dt_s: 1.0 / CONTROL_HZ };
        let PersonCommand { mut head, mut lips } = self.person.act(t, &view, &mut self.rng);
        self.anomalies.person(t, &mut head, &mut lips);
        self.anomalies.world(t, &mut self.world);
        self.world.command_person(head, lips);
        let contact = self.world.sample_contacts();
        self.recorder.contacts(contact, self.controller.phase(), tip_to_mouth_m);
    }

    /// Logs the sample at `t`: the sounds of the buffer, the signals as the sensors give them.
    fn record<'o>(&mut self, t: f64, observer: Option<&mut (dyn Observer + 'o)>) -> Result<(), SimError> {
        let mut sounds: Vec<Sound> = Vec::with_capacity(3);
        self.world.sounds(&mut sounds);
        self.anomalies.sounds(t, &mut sounds);
        self.sensors.room_sounds(t, &mut sounds);
        sounds.extend(self.person.sound(t));
        let sound = self.sensors.hear(&sounds, &mut self.rng);
        let estimate_m = self.sensors.observation(t, &self.world).mouth_m;
        let mut signals = self.recorder.ideal_signals(&self.world, sound, estimate_m);
        self.sensors.measure(&mut signals);
        self.recorder.record(t, self.controller.phase(), signals, &self.world, estimate_m, observer)
    }

    /// The recorded execution and where the arm ended.
    fn finish(mut self) -> Simulated {
        if !self.end_known_at_start {
            self.anomalies.finish(self.end_step() as f64 * self.dt_s);
        }
        let mut behaviour = std::collections::BTreeMap::new();
        self.person.record(&mut behaviour);
        if let Some(hold) = self.controller.hold_s() {
            behaviour.insert("hold_s".to_string(), hold);
        }
        let label = self.anomalies.label();
        let end = if label.is_anomalous() { ArmStart::Home } else { ArmStart::At { q_rad: self.world.arm_q_rad() } };
        let execution = self.recorder.finish(&self.world, self.info, behaviour, label);
        Simulated { execution, end }
    }
}
