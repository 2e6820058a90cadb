//! The scripted robot of the ideal simulator: every phase lasts what [`TaskTiming`]
//! says; the approach goes straight to the mouth seen during the pause, and the retreat
//! starts after the scripted dwell.

use super::course::Course;
use super::plan::level;
use super::timing::TaskTiming;
use super::{Faults, Observation, Task};
use crate::ik::Pose;
use crate::trajectory::Profile;
use feedlab_dataset::Phase;
use nalgebra::Vector3;

/// The feeding task on a fixed schedule.
#[derive(Debug)]
pub struct ScriptedTask {
    course: Course,
    timing: TaskTiming,
}

impl ScriptedTask {
    /// The task continuing `course` with `timing`'s approach, dwell and retreat.
    pub fn new(course: Course, timing: TaskTiming) -> Self {
        ScriptedTask { course, timing }
    }
}

impl Task for ScriptedTask {
    fn replan(&mut self, obs: &Observation, faults: &mut dyn Faults) {
        let Some(mouth) = self.course.replan(obs, faults) else {
            return;
        };
        let pre = self.course.approach_start();
        let target = level(mouth);
        let t = &self.timing;
        let plan = &mut self.course.plan;
        plan.then(Phase::Approach, t.approach_s, pre, target, Profile::Linear);
        plan.hold_then_retreat(target, t.dwell_s, t.retreat_s, t.standoff_m);
    }

    fn see_mouth(&mut self, phase: Phase, mouth_m: Vector3<f64>) {
        self.course.see_mouth(phase, mouth_m);
    }

    fn phase_at(&self, t_s: f64) -> Option<Phase> {
        self.course.plan.at(t_s).map(|s| s.phase)
    }

    fn pose_for(&mut self, t_s: f64) -> Option<Pose> {
        self.course.plan.at(t_s).map(|s| s.pose_at(t_s))
    }

    fn end_s(&self) -> f64 {
        self.timing.total_s()
    }

    fn hold_s(&self) -> Option<f64> {
        None
    }
}
