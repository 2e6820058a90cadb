//! The scripted durations of the feeding task's phases.

use crate::realism::ClockSpec;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Durations of the task's phases, following the study's feeding motion.
#[derive(Debug, Clone, Copy)]
pub struct TaskTiming {
    /// Home to above the bowl, s.
    pub to_bowl_s: f64,
    /// Dipping into the food, s.
    pub dip_s: f64,
    /// Dragging the spoon through the food, s.
    pub drag_s: f64,
    /// Lifting the spoonful, s.
    pub lift_s: f64,
    /// Moving to the pre-feeding pose, s.
    pub transport_s: f64,
    /// Pausing in front of the mouth, s.
    pub pause_s: f64,
    /// Straight-line approach to the mouth, s.
    pub approach_s: f64,
    /// Straight-line retreat, s.
    pub retreat_s: f64,
    /// Distance of the pre-feeding pose in front of the mouth, and of the retreat, m.
    pub standoff_m: f64,
    /// Holding the spoon at the mouth before the retreat starts, s.
    pub dwell_s: f64,
}

impl Default for TaskTiming {
    fn default() -> Self {
        TaskTiming {
            to_bowl_s: 1.5,
            dip_s: 1.2,
            drag_s: 1.2,
            lift_s: 0.8,
            transport_s: 5.0,
            pause_s: 1.0,
            approach_s: 3.0,
            retreat_s: 4.0,
            standoff_m: 0.15,
            dwell_s: 0.0,
        }
    }
}

impl TaskTiming {
    /// Start of the feeding motion (the approach), s.
    pub fn feeding_start_s(&self) -> f64 {
        self.to_bowl_s + self.dip_s + self.drag_s + self.lift_s + self.transport_s + self.pause_s
    }

    /// Duration of the whole execution, s.
    pub fn total_s(&self) -> f64 {
        self.feeding_start_s() + self.approach_s + self.dwell_s + self.retreat_s
    }

    /// This timing with each motion started late by an action latency drawn from `rng`:
    /// the first motion, the approach (after the pause) and the retreat (after a dwell).
    pub fn with_latencies(&self, spec: &ClockSpec, rng: &mut ChaCha8Rng) -> TaskTiming {
        let [lo, hi] = spec.action_latency_s;
        let mut latency = || {
            if hi > lo { rng.random_range(lo..=hi) } else { lo }
        };
        TaskTiming { to_bowl_s: self.to_bowl_s + latency(), pause_s: self.pause_s + latency(), dwell_s: self.dwell_s + latency(), ..*self }
    }
}
