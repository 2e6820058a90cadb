//! The course every feeding shares up to the approach: the scoop, the transport to a
//! pose in front of the mouth the camera sees, and the pause there, whose camera poses
//! give the mouth the approach aims at.

use super::plan::{Plan, level, move_s};
use super::timing::TaskTiming;
use super::{Faults, Observation};
use crate::ik::Pose;
use crate::trajectory::Profile;
use feedlab_dataset::Phase;
use nalgebra::Vector3;

/// The plan up to the approach, and what the camera saw during the pause.
#[derive(Debug)]
pub struct Course {
    /// The plan so far; the approach and retreat are appended to it.
    pub plan: Plan,
    /// Where the scoop ends.
    pub lift: Pose,
    standoff_m: f64,
    transport_s: f64,
    transport_speed_m_per_s: Option<f64>,
    pause_s: f64,
    scoop_end_s: f64,
    pause_end_s: f64,
    transport_planned: bool,
    mouth_chosen: bool,
    pause_observations: Vec<Vector3<f64>>,
    nominal_mouth_m: Vector3<f64>,
}

impl Course {
    /// The course after the scoop planned in `plan` (ending at `lift`): a transport (of
    /// `timing`'s duration, or as long as its distance needs at `transport_speed_m_per_s`),
    /// then `timing`'s pause at its standoff in front of the mouth, whose position is
    /// `nominal_mouth_m` until the camera has seen it.
    pub fn new(plan: Plan, lift: Pose, timing: &TaskTiming, transport_speed_m_per_s: Option<f64>, nominal_mouth_m: Vector3<f64>) -> Self {
        let scoop_end_s = plan.end_s();
        let pause_end_s = scoop_end_s + timing.transport_s + timing.pause_s;
        Course {
            plan,
            lift,
            standoff_m: timing.standoff_m,
            transport_s: timing.transport_s,
            transport_speed_m_per_s,
            pause_s: timing.pause_s,
            scoop_end_s,
            pause_end_s,
            transport_planned: false,
            mouth_chosen: false,
            pause_observations: Vec::new(),
            nominal_mouth_m,
        }
    }

    /// Plans the transport once the scoop is done; once the pause is over, returns the
    /// mouth target the approach aims at (the pause's mean camera pose, plus any fault
    /// offset), once.
    pub fn replan(&mut self, obs: &Observation, faults: &mut dyn Faults) -> Option<Vector3<f64>> {
        let t = obs.t_s;
        if !self.transport_planned && t >= self.scoop_end_s {
            self.transport_planned = true;
            let mouth = obs.mouth_m.unwrap_or(self.nominal_mouth_m);
            let pre = level(mouth - Vector3::x() * self.standoff_m);
            let transport_s =
                self.transport_speed_m_per_s.map_or(self.transport_s, |v| move_s((pre.position_m - self.lift.position_m).norm(), v));
            self.plan.then(Phase::Transport, transport_s, self.lift, pre, Profile::MinJerk);
            self.plan.then(Phase::Pause, self.pause_s, pre, pre, Profile::Linear);
            // The feeding motion starts when the pause ends: anomalies timed from it follow.
            let planned_s = self.plan.end_s();
            faults.feeding_moved(planned_s - self.pause_end_s);
            self.pause_end_s = planned_s;
        }
        if self.mouth_chosen || t < self.pause_end_s {
            return None;
        }
        self.mouth_chosen = true;
        let mouth = if self.pause_observations.is_empty() {
            obs.mouth_m.unwrap_or(self.nominal_mouth_m)
        } else {
            self.pause_observations.iter().sum::<Vector3<f64>>() / self.pause_observations.len() as f64
        };
        Some(mouth + Vector3::from(faults.target_offset_m()))
    }

    /// Keeps a fresh camera pose seen during the pause.
    pub fn see_mouth(&mut self, phase: Phase, mouth_m: Vector3<f64>) {
        if phase == Phase::Pause {
            self.pause_observations.push(mouth_m);
        }
    }

    /// Where the approach starts: the pause's pose.
    pub fn approach_start(&self) -> Pose {
        self.plan.last_pose().unwrap_or(self.lift)
    }
}
