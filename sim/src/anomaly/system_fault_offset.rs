//! The robot's own error offsets its mouth target: a miss, or the spoon driven into the
//! face. Offsets of the original study, mapped from its mouth frame (x up, y side, z
//! depth) to ours (x depth, y side, z up); the magnitude scales them.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Span, normal, sign};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// A system fault's target offset: a miss or a collision.
pub struct SystemFaultOffset {
    name: &'static str,
    collides: bool,
}

/// The mouth target is offset by the robot's own error: a miss.
pub static UTENSIL_MISS_BY_SYSTEM_FAULT: SystemFaultOffset = SystemFaultOffset { name: "utensil_miss_by_system_fault", collides: false };
/// The mouth target offset drives the spoon into the face.
pub static UTENSIL_COLLISION_BY_SYSTEM_FAULT: SystemFaultOffset =
    SystemFaultOffset { name: "utensil_collision_by_system_fault", collides: true };

struct Offset {
    offset_m: [f64; 3],
}

impl SystemFaultOffset {
    /// The study's offset (up, side, depth) before scaling.
    fn draw_offset(&self, rng: &mut ChaCha8Rng) -> [f64; 3] {
        if !self.collides {
            if rng.random::<bool>() {
                [normal(rng, 0.02), sign(rng) * rng.random_range(0.06..=0.12), normal(rng, 0.02)]
            } else {
                [normal(rng, 0.04), normal(rng, 0.04), rng.random_range(-0.10..=-0.06)]
            }
        } else {
            match rng.random_range(0..3) {
                0 => [0.0, if rng.random::<bool>() { -0.03 } else { 0.04 }, 0.07],
                1 => [[-0.05, -0.04, -0.03][rng.random_range(0..3)], 0.0, 0.06],
                _ => [0.0, 0.0, rng.random_range(0.03..=0.08)],
            }
        }
    }
}

impl AnomalyType for SystemFaultOffset {
    fn name(&self) -> &'static str {
        self.name
    }
    fn magnitude_meaning(&self) -> &'static str {
        "offset_scale"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.0, 0.0], [0.0, 0.0], [1.0, 1.0])
    }
    fn span(&self) -> Span {
        Span::ToEndOfRun
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.3
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        let [up, side, depth] = self.draw_offset(rng);
        let offset_m = [depth * magnitude, side * magnitude, up * magnitude];
        Box::new(Offset { offset_m })
    }
}

impl Anomaly for Offset {
    fn params(&self) -> BTreeMap<String, f64> {
        let [x, y, z] = self.offset_m;
        BTreeMap::from([("offset_depth_m".to_string(), x), ("offset_side_m".to_string(), y), ("offset_up_m".to_string(), z)])
    }
    fn target_offset_m(&self) -> [f64; 3] {
        self.offset_m
    }
}
