//! A hand covers the face: the camera's mouth estimate goes stale or jumps to the hand.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment, normal, unit};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// The type.
pub struct FaceOcclusion;

struct Occlusion {
    jump_m: f64,
    direction: [f64; 3],
}

impl Occlusion {
    fn jumps(&self) -> bool {
        self.jump_m > 0.01
    }
}

impl AnomalyType for FaceOcclusion {
    fn name(&self) -> &'static str {
        "face_occlusion"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "estimate_jump_m"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.3, 5.0], [0.6, 2.0], [0.0, 0.12])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.0
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        let direction = unit([normal(rng, 0.3), normal(rng, 1.0), normal(rng, 1.0)]);
        Box::new(Occlusion { jump_m: magnitude, direction })
    }
}

impl Anomaly for Occlusion {
    fn params(&self) -> BTreeMap<String, f64> {
        BTreeMap::from([("estimate_jumps".to_string(), if self.jumps() { 1.0 } else { 0.0 })])
    }
    fn occlusion(&self, now: Moment) -> Option<Option<[f64; 3]>> {
        now.active().then(|| self.jumps().then(|| self.direction.map(|d| d * self.jump_m)))
    }
}
