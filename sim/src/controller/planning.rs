//! The planning robot of the realistic simulator, as the study's system ran: moves at
//! bounded speed, approaches the mouth its camera sees now (re-targeting as the estimate
//! moves, at bounded speed and acceleration, and holding the last estimate while the
//! face is not seen), holds the spoon there until its F/T says the food is taken or a
//! timeout passes, then backs out.

use super::course::Course;
use super::plan::{level, move_s};
use super::take_detector::{Take, TakeDetector};
use super::timing::TaskTiming;
use super::{Faults, Observation, Task};
use crate::ik::Pose;
use crate::realism::PlanningSpec;
use feedlab_dataset::Phase;
use nalgebra::Vector3;

/// How much longer than the scripted timing a run may last before the simulation stops
/// it, on top of the dwell timeout, s (transport over a far bowl).
const PLANNING_SLACK_S: f64 = 10.0;
/// Largest acceleration of the approach's re-targeting, m/s² (\[EST\]: reaches the
/// approach speed in 0.2 s, as the study's Cartesian controller ramped).
pub const APPROACH_ACCEL_M_PER_S2: f64 = 0.25;
/// Distance to the target inside which the approach has arrived, m.
const ARRIVED_M: f64 = 0.001;
/// Distance from the mouth target inside which the spoon is at the lips, m (the lips are
/// about 2 cm in front of the mouth target).
const AT_LIPS_M: f64 = 0.03;
/// Longest step the approach's tracker integrates at once, s.
const MAX_TRACK_STEP_S: f64 = 0.05;

/// The commanded tip on its way to a moving target.
#[derive(Debug, Clone, Copy)]
pub struct Tracker {
    /// Commanded tip position, world, m.
    pub position_m: Vector3<f64>,
    velocity_m_per_s: Vector3<f64>,
    /// The target, world, m.
    pub goal_m: Vector3<f64>,
    t_s: f64,
    speed_m_per_s: f64,
    accel_m_per_s2: f64,
}

impl Tracker {
    /// A tracker at rest at `from_m` at `t_s`, aiming at `goal_m`.
    pub fn new(t_s: f64, from_m: Vector3<f64>, goal_m: Vector3<f64>, speed_m_per_s: f64, accel_m_per_s2: f64) -> Self {
        Tracker { position_m: from_m, velocity_m_per_s: Vector3::zeros(), goal_m, t_s, speed_m_per_s, accel_m_per_s2 }
    }

    /// Moves the commanded tip on to `t_s`: toward the goal at no more than the speed,
    /// changing velocity at no more than the acceleration, slowing to stop on the goal.
    pub fn advance_to(&mut self, t_s: f64) {
        let dt = (t_s - self.t_s).clamp(0.0, MAX_TRACK_STEP_S);
        self.t_s = t_s;
        let to_goal = self.goal_m - self.position_m;
        let d = to_goal.norm();
        let speed = self.speed_m_per_s.min((2.0 * self.accel_m_per_s2 * d).sqrt());
        let wanted = if d > 1e-9 { to_goal * (speed / d) } else { Vector3::zeros() };
        let change = wanted - self.velocity_m_per_s;
        let most = self.accel_m_per_s2 * dt;
        let change = if change.norm() > most { change * (most / change.norm()) } else { change };
        self.velocity_m_per_s += change;
        let step = self.velocity_m_per_s * dt;
        // Never past the goal: stop on it.
        if step.norm() >= d {
            self.position_m = self.goal_m;
            self.velocity_m_per_s = Vector3::zeros();
        } else {
            self.position_m += step;
        }
    }

    /// Whether the commanded tip is on the goal.
    pub fn arrived(&self) -> bool {
        (self.goal_m - self.position_m).norm() < ARRIVED_M
    }
}

#[derive(Debug)]
enum Stage {
    Course,
    Approach(Box<Approach>),
    Retreat,
}

/// The approach under way: the commanded tip, the take detector, when it arrived.
#[derive(Debug)]
struct Approach {
    tracker: Tracker,
    detector: TakeDetector,
    arrived_s: Option<f64>,
}

/// The feeding task planned from what the robot senses.
#[derive(Debug)]
pub struct PlanningTask {
    course: Course,
    timing: TaskTiming,
    spec: PlanningSpec,
    stage: Stage,
    hold_s: Option<f64>,
    end_s: f64,
}

impl PlanningTask {
    /// The task continuing `course` at `spec`'s speeds; `timing` gives the action latency
    /// before the retreat (its dwell) and bounds the run.
    pub fn new(course: Course, timing: TaskTiming, spec: PlanningSpec) -> Self {
        let end_s = timing.total_s() + spec.dwell_timeout_s + PLANNING_SLACK_S;
        PlanningTask { course, timing, spec, stage: Stage::Course, hold_s: None, end_s }
    }

    fn start_approach(&mut self, obs: &Observation, mouth_m: Vector3<f64>) {
        let from = self.course.approach_start().position_m;
        let tracker = Tracker::new(obs.t_s, from, mouth_m, self.spec.approach_speed_m_per_s, APPROACH_ACCEL_M_PER_S2);
        self.stage = Stage::Approach(Box::new(Approach { tracker, detector: TakeDetector::tared(obs.ft_n), arrived_s: None }));
    }

    /// Backs out from `at_m`, one action latency after deciding at `t_s`.
    fn retreat(&mut self, t_s: f64, arrived_s: f64, at_m: Vector3<f64>) {
        let plan = &mut self.course.plan;
        let hold_s = t_s - plan.end_s() + self.timing.dwell_s;
        let retreat_s = move_s(self.timing.standoff_m, self.spec.retreat_speed_m_per_s);
        plan.hold_then_retreat(level(at_m), hold_s, retreat_s, self.timing.standoff_m);
        self.hold_s = Some(t_s - arrived_s + self.timing.dwell_s);
        self.end_s = plan.end_s();
        self.stage = Stage::Retreat;
    }
}

impl Task for PlanningTask {
    fn replan(&mut self, obs: &Observation, faults: &mut dyn Faults) {
        let t = obs.t_s;
        match &mut self.stage {
            Stage::Course => {
                if let Some(mouth) = self.course.replan(obs, faults) {
                    self.start_approach(obs, mouth);
                }
            }
            Stage::Approach(a) => {
                let Approach { tracker, detector, arrived_s } = &mut **a;
                if faults.frozen(t) {
                    return;
                }
                // Re-targets on the camera until the spoon is at the mouth, then holds still.
                if let (Some(seen), None) = (obs.mouth_m, *arrived_s) {
                    tracker.goal_m = seen + Vector3::from(faults.target_offset_m());
                }
                if arrived_s.is_none() && tracker.arrived() {
                    *arrived_s = Some(t);
                }
                // Only a press at the lips counts (the last few centimetres of the approach
                // and the hold), not a bump on the way.
                let near = (tracker.goal_m - tracker.position_m).norm() < AT_LIPS_M;
                let take = if near { detector.update(t, obs.ft_n) } else { Take::Waiting };
                let Some(arrived) = *arrived_s else { return };
                if take == Take::Taken || t - arrived >= self.spec.dwell_timeout_s {
                    let at = tracker.position_m;
                    self.retreat(t, arrived, at);
                }
            }
            Stage::Retreat => {}
        }
    }

    fn see_mouth(&mut self, phase: Phase, mouth_m: Vector3<f64>) {
        self.course.see_mouth(phase, mouth_m);
    }

    fn phase_at(&self, t_s: f64) -> Option<Phase> {
        match self.stage {
            Stage::Approach(_) => Some(Phase::Approach),
            _ => self.course.plan.at(t_s).map(|s| s.phase),
        }
    }

    fn pose_for(&mut self, t_s: f64) -> Option<Pose> {
        match &mut self.stage {
            Stage::Approach(a) => {
                a.tracker.advance_to(t_s);
                Some(level(a.tracker.position_m))
            }
            _ => self.course.plan.at(t_s).map(|s| s.pose_at(t_s)),
        }
    }

    fn end_s(&self) -> f64 {
        self.end_s
    }

    fn hold_s(&self) -> Option<f64> {
        self.hold_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::plan::Plan;
    use crate::trajectory::Profile;

    struct NoFaults;

    impl Faults for NoFaults {
        fn frozen(&self, _: f64) -> bool {
            false
        }
        fn target_offset_m(&self) -> [f64; 3] {
            [0.0; 3]
        }
        fn feeding_moved(&mut self, _: f64) {}
    }

    const MOUTH_M: [f64; 3] = [0.6, 0.0, 1.1];
    const DT_S: f64 = 0.002;

    /// A planning robot whose scoop is a 0.5 s move ending 0.3 m in front of the mouth.
    fn task() -> PlanningTask {
        let lift = level(Vector3::from(MOUTH_M) - Vector3::new(0.3, 0.0, 0.0));
        let mut plan = Plan::default();
        plan.then(Phase::Scoop, 0.5, lift, lift, Profile::Linear);
        let timing = TaskTiming { transport_s: 1.0, pause_s: 0.5, ..TaskTiming::default() };
        let course = Course::new(plan, lift, &timing, Some(0.2), Vector3::from(MOUTH_M));
        PlanningTask::new(course, timing, PlanningSpec::default())
    }

    struct Run {
        /// (time, commanded tip) at every control tick.
        commanded: Vec<(f64, Vector3<f64>)>,
        /// When the retreat was decided, s.
        hold_s: Option<f64>,
        arrived_s: Option<f64>,
    }

    /// Runs the robot to `until_s` on sensed F/T `ft(t)` and mouth estimate `mouth(t)`.
    fn run(until_s: f64, ft: impl Fn(f64) -> [f64; 3], mouth: impl Fn(f64) -> Option<Vector3<f64>>) -> Run {
        let mut task = task();
        let mut commanded = Vec::new();
        let mut arrived_s = None;
        for step in 0..(until_s / DT_S) as usize {
            let t = step as f64 * DT_S;
            task.replan(&Observation { t_s: t, ft_n: ft(t), mouth_m: mouth(t) }, &mut NoFaults);
            if let (None, Stage::Approach(a)) = (arrived_s, &task.stage) {
                arrived_s = a.arrived_s;
            }
            if step % 10 != 0 {
                continue;
            }
            if let Some(pose) = task.pose_for(t + 10.0 * DT_S) {
                commanded.push((t, pose.position_m));
            }
        }
        Run { commanded, hold_s: task.hold_s(), arrived_s }
    }

    fn still(_: f64) -> Option<Vector3<f64>> {
        Some(Vector3::from(MOUTH_M))
    }

    #[test]
    fn with_the_ft_dead_the_robot_holds_until_its_timeout_and_with_a_take_it_leaves_after_it() {
        let timeout_s = PlanningSpec::default().dwell_timeout_s;
        let dead = run(20.0, |_| [0.0; 3], still);
        let latency_s = TaskTiming::default().dwell_s;
        let hold = dead.hold_s.expect("the robot backed out");
        assert!((hold - (timeout_s + latency_s)).abs() < 0.01, "held {hold} s with a dead F/T");
        // A 1 N lip press for 0.8 s from 0.3 s after arrival: it leaves RELEASE_S after the press.
        let arrived = dead.arrived_s.expect("arrived");
        let press = move |t: f64| {
            if (arrived + 0.3..arrived + 1.1).contains(&t) { [0.0, 0.0, -1.0] } else { [0.0; 3] }
        };
        let taken = run(20.0, press, still);
        let hold = taken.hold_s.expect("backed out");
        assert!((1.1 + latency_s..1.3 + latency_s).contains(&hold), "held {hold} s after a take");
    }

    #[test]
    fn with_the_camera_occluded_the_target_holds_at_the_last_estimate() {
        // The camera sees the mouth move 2 cm up during the approach, then nothing.
        let seen = |t: f64| {
            let up = (t - 2.5).clamp(0.0, 1.0) * 0.02;
            (t < 3.5).then(|| Vector3::from(MOUTH_M) + Vector3::z() * up)
        };
        let r = run(8.0, |_| [0.0; 3], seen);
        let arrived = r.arrived_s.expect("arrived");
        let (_, at) = r.commanded.iter().rev().find(|(t, _)| *t < arrived + 1.0).expect("ticks");
        let expected = Vector3::from(MOUTH_M) + Vector3::z() * 0.02;
        assert!((at - expected).norm() < 1e-3, "held at {at} instead of {expected}");
    }

    #[test]
    fn a_person_who_leans_3_cm_during_the_approach_is_reached_where_they_are() {
        let leaned = |t: f64| Some(Vector3::from(MOUTH_M) - Vector3::x() * ((t - 3.0).clamp(0.0, 1.0) * 0.03));
        let r = run(10.0, |_| [0.0; 3], leaned);
        let arrived = r.arrived_s.expect("arrived");
        let (_, at) = r.commanded.iter().find(|(t, _)| *t >= arrived).expect("ticks");
        let mouth = Vector3::from(MOUTH_M) - Vector3::x() * 0.03;
        assert!((at - mouth).norm() < 1e-3, "arrived at {at}, the mouth is at {mouth}");
        // At bounded speed and acceleration through the approach (from 1.75 s to arrival).
        let approach: Vec<_> = r.commanded.iter().filter(|(t, _)| (1.8..=arrived).contains(t)).collect();
        let velocities: Vec<Vector3<f64>> = approach.windows(2).map(|w| (w[1].1 - w[0].1) / (w[1].0 - w[0].0)).collect();
        let speed = PlanningSpec::default().approach_speed_m_per_s;
        let fastest = velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let at = velocities.iter().position(|v| v.norm() == fastest).unwrap_or(0);
        assert!(fastest <= speed + 1e-9, "moves at {fastest} m/s at {:?}", &approach[at..at + 3]);
        let accel = velocities.windows(2).map(|w| (w[1] - w[0]).norm() / 0.02).fold(0.0, f64::max);
        assert!(accel <= APPROACH_ACCEL_M_PER_S2 * 1.01, "accelerates at {accel} m/s²");
    }
}
