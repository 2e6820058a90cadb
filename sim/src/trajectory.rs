//! Cartesian spoon trajectories: timed segments between poses.

use crate::ik::Pose;
use feedlab_dataset::Phase;

/// How a segment moves along its path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// Minimum-jerk timing: smooth start and stop (scooping, transport).
    MinJerk,
    /// Constant speed along a straight line (the feeding approach and retreat).
    Linear,
}

/// A timed move from one pose to another.
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    /// Task phase the segment belongs to.
    pub phase: Phase,
    /// Start time, s.
    pub start_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Start pose.
    pub from: Pose,
    /// End pose.
    pub to: Pose,
    /// Timing profile.
    pub profile: Profile,
}

impl Segment {
    /// End time, s.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// The pose at time `t_s` (held at the ends).
    pub fn pose_at(&self, t_s: f64) -> Pose {
        let u = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        let s = match self.profile {
            Profile::MinJerk => u * u * u * (10.0 - 15.0 * u + 6.0 * u * u),
            Profile::Linear => u,
        };
        Pose { position_m: self.from.position_m.lerp(&self.to.position_m, s), rotation: self.from.rotation.slerp(&self.to.rotation, s) }
    }
}
