//! The robot's side of an execution. It decides from what a real robot has: its own
//! sensor readings as its log holds them ([`Observation`]), its plan, its commanded
//! joints and its kinematic model. It cannot reach the physics, the scene or the person:
//! none of them is in scope here, and a test (`tests/integration/honesty.rs`) fails if a
//! file of this module names them.
//!
//! A step of the robot: [`Controller::replan`] with the latest observation (every
//! physics step), [`Controller::see_mouth`] when the camera delivers a fresh pose,
//! [`Controller::tick`] at the 50 Hz control tick (inverse kinematics), and
//! [`Controller::servo`] for the joint targets of every physics step.

pub mod arm;
pub mod course;
pub mod plan;
pub mod planning;
pub mod scripted;
pub mod take_detector;
pub mod timing;

use crate::ik::Pose;
use arm::Arm;
use feedlab_dataset::Phase;
use nalgebra::Vector3;

/// What the robot senses at one instant, as its log holds it.
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    /// The robot's clock, s.
    pub t_s: f64,
    /// The F/T sensor's latest force, sensor frame, N.
    pub ft_n: [f64; 3],
    /// The camera's latest mouth estimate, world frame, m (`None` before the first).
    pub mouth_m: Option<Vector3<f64>>,
}

/// Faults of the robot's own loop that an anomaly injects, and the anomaly schedule the
/// robot's plan moves (both are world-side; the robot only calls these).
pub trait Faults {
    /// Whether the controller is frozen at `t_s`.
    fn frozen(&self, t_s: f64) -> bool;
    /// Error added to every mouth target, world frame, m.
    fn target_offset_m(&self) -> [f64; 3];
    /// The feeding motion starts `by_s` later than the scripted timing said.
    fn feeding_moved(&mut self, by_s: f64);
}

/// The feeding task: plans the spoon's path from observations.
pub trait Task: Send {
    /// Plans what comes next from the latest observation (every physics step).
    fn replan(&mut self, obs: &Observation, faults: &mut dyn Faults);
    /// A fresh mouth pose from the camera, in the phase the controller last ticked in.
    fn see_mouth(&mut self, phase: Phase, mouth_m: Vector3<f64>);
    /// The phase under way at `t_s`, once anything is planned.
    fn phase_at(&self, t_s: f64) -> Option<Phase>;
    /// The spoon pose to reach by `t_s` (the next control tick).
    fn pose_for(&mut self, t_s: f64) -> Option<Pose>;
    /// When the run ends, s (a bound until the robot has decided).
    fn end_s(&self) -> f64;
    /// How long the spoon was held at the mouth, s, once known.
    fn hold_s(&self) -> Option<f64>;
}

/// The robot: a task planning the spoon's path and the arm following it.
pub struct Controller<'m> {
    task: Box<dyn Task + 'm>,
    arm: Arm<'m>,
    phase: Phase,
}

impl<'m> Controller<'m> {
    /// A robot running `task` on `arm`.
    pub fn new(task: Box<dyn Task + 'm>, arm: Arm<'m>) -> Self {
        Controller { task, arm, phase: Phase::Scoop }
    }

    /// Plans from the latest observation.
    pub fn replan(&mut self, obs: &Observation, faults: &mut dyn Faults) {
        self.task.replan(obs, faults);
    }

    /// Takes in a fresh mouth pose from the camera.
    pub fn see_mouth(&mut self, fresh_m: Option<Vector3<f64>>) {
        if let Some(m) = fresh_m {
            self.task.see_mouth(self.phase, m);
        }
    }

    /// The control tick at physics step `step`, time `t_s`: solves the joint targets for
    /// the next tick unless the controller is frozen. Returns the IK residual, m.
    pub fn tick(&mut self, step: usize, t_s: f64, faults: &dyn Faults) -> Option<f64> {
        if let Some(phase) = self.task.phase_at(t_s) {
            self.phase = phase;
        }
        self.arm.start_tick(step);
        if faults.frozen(t_s) {
            return None;
        }
        let t_next = self.arm.next_tick_s(t_s);
        let pose = self.task.pose_for(t_next)?;
        Some(self.arm.solve(&pose))
    }

    /// Joint position targets at physics step `step`, rad.
    pub fn servo(&self, step: usize) -> [f64; 7] {
        self.arm.servo(step)
    }

    /// The phase the robot is in (as of its last tick).
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// When the run ends, s.
    pub fn end_s(&self) -> f64 {
        self.task.end_s()
    }

    /// How long the spoon was held at the mouth, s.
    pub fn hold_s(&self) -> Option<f64> {
        self.task.hold_s()
    }
}
