//! The robot's Cartesian plan: timed segments of the spoon tip, and the scoop planned
//! from where the bowl stands.

use crate::ik::Pose;
use crate::trajectory::{Profile, Segment};
use feedlab_dataset::Phase;
use nalgebra::{UnitQuaternion, Vector3};

/// Shortest move the planner commands, s: below it the 50 Hz controller's ramps and the
/// servos' lag dominate the motion.
const MIN_MOVE_S: f64 = 0.5;

/// What the robot knows of the bowl: where it stands on the table and how high the food
/// is in it (it put the bowl there and counts its own scoops).
#[derive(Debug, Clone, Copy)]
pub struct BowlMap {
    /// Centre of the food, world frame, m.
    pub centre_m: Vector3<f64>,
    /// Half the food's depth, m.
    pub half_height_m: f64,
}

/// The task's segments, each starting where the last one ended.
#[derive(Debug, Default)]
pub struct Plan {
    segments: Vec<Segment>,
}

impl Plan {
    /// Appends a move from `from` to `to` lasting `duration_s`.
    pub fn then(&mut self, phase: Phase, duration_s: f64, from: Pose, to: Pose, profile: Profile) {
        let start_s = self.end_s();
        self.segments.push(Segment { phase, start_s, duration_s, from, to, profile });
    }

    /// When the last segment ends, s.
    pub fn end_s(&self) -> f64 {
        self.segments.last().map_or(0.0, Segment::end_s)
    }

    /// Holds `at` for `hold_s` (if any), then backs out `standoff_m` along the world's x
    /// axis in `retreat_s`. Returns when the retreat starts.
    pub fn hold_then_retreat(&mut self, at: Pose, hold_s: f64, retreat_s: f64, standoff_m: f64) -> f64 {
        if hold_s > 0.0 {
            self.then(Phase::Approach, hold_s, at, at, Profile::Linear);
        }
        let start_s = self.end_s();
        self.then(Phase::Retreat, retreat_s, at, level(at.position_m - Vector3::x() * standoff_m), Profile::Linear);
        start_s
    }

    /// Where the last segment ends.
    pub fn last_pose(&self) -> Option<Pose> {
        self.segments.last().map(|s| s.to)
    }

    /// The segment under way at `t_s` (the last one once all are done).
    pub fn at(&self, t_s: f64) -> Option<&Segment> {
        self.segments.iter().find(|s| t_s < s.end_s()).or(self.segments.last())
    }
}

/// A level spoon pointing along the world's x axis (toward the person), its tip at `position_m`.
pub fn level(position_m: Vector3<f64>) -> Pose {
    Pose { position_m, rotation: UnitQuaternion::identity() }
}

fn yaw(angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle)
}

fn pitched(heading: f64, pitch: f64) -> UnitQuaternion<f64> {
    // Positive pitch tips the spoon's tip down.
    yaw(heading) * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
}

/// How long a move of `distance_m` takes at `speed_m_per_s`.
pub fn move_s(distance_m: f64, speed_m_per_s: f64) -> f64 {
    (distance_m / speed_m_per_s).max(MIN_MOVE_S)
}

/// How long the move to the bowl takes.
#[derive(Debug, Clone, Copy)]
pub enum ToBowl {
    /// A scripted duration, s.
    Fixed(f64),
    /// A start latency, s, then as long as the distance needs at a speed, m/s.
    AtSpeed(f64, f64),
}

/// The scoop's durations: the move to the bowl, then dip, drag and lift.
#[derive(Debug, Clone, Copy)]
pub struct ScoopTiming {
    /// The move from the start to above the bowl.
    pub to_bowl: ToBowl,
    /// Dipping in, s.
    pub dip_s: f64,
    /// Dragging through the food, s.
    pub drag_s: f64,
    /// Lifting out, s.
    pub lift_s: f64,
}

/// Plans the scoop from the bowl's place: above the bowl, dip in tip-down, drag through
/// the food, lift. Returns the lifted pose.
pub fn plan_scoop(plan: &mut Plan, bowl: &BowlMap, shoulder_m: Vector3<f64>, start: Pose, timing: &ScoopTiming) -> Pose {
    let surface_z = bowl.centre_m.z + bowl.half_height_m;
    let to_bowl = bowl.centre_m - shoulder_m;
    let heading = to_bowl.y.atan2(to_bowl.x);
    let dir = Vector3::new(heading.cos(), heading.sin(), 0.0);
    let at = |v: Vector3<f64>, rotation| Pose { position_m: v, rotation };
    let in_food = |along: f64, depth: f64| (bowl.centre_m + dir * along).xy().push(surface_z - depth);
    let above = at(bowl.centre_m - dir * 0.01 + Vector3::z() * (surface_z - bowl.centre_m.z + 0.08), yaw(heading));
    let dip = at(in_food(-0.005, 0.006), pitched(heading, 0.7));
    let drag = at(in_food(0.045, 0.005), pitched(heading, 0.3));
    let lift = at(drag.position_m + Vector3::z() * 0.10, yaw(heading));
    let to_bowl_s = match timing.to_bowl {
        ToBowl::Fixed(s) => s,
        ToBowl::AtSpeed(latency_s, v) => latency_s + move_s((above.position_m - start.position_m).norm(), v),
    };
    plan.then(Phase::Scoop, to_bowl_s, start, above, Profile::MinJerk);
    plan.then(Phase::Scoop, timing.dip_s, above, dip, Profile::MinJerk);
    plan.then(Phase::Scoop, timing.drag_s, dip, drag, Profile::MinJerk);
    plan.then(Phase::Scoop, timing.lift_s, drag, lift, Profile::MinJerk);
    lift
}
