//! The person lunges at the spoon and bites it.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// The type.
pub struct AggressiveEating;

struct Lunge {
    lunge_m: f64,
    bite_force_n: f64,
}

impl AnomalyType for AggressiveEating {
    fn name(&self) -> &'static str {
        "aggressive_eating"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "lunge_m"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([2.2, 3.2], [0.5, 1.2], [0.015, 0.05])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.002
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        // Below the gross range's smallest lunge (15 mm) the bite weakens with the lunge.
        let scale = (magnitude / 0.015).min(1.0);
        let bite_force_n = rng.random_range(4.0..=9.0) * (0.25 + 0.75 * scale);
        Box::new(Lunge { lunge_m: magnitude, bite_force_n })
    }
}

impl Anomaly for Lunge {
    fn params(&self) -> BTreeMap<String, f64> {
        BTreeMap::from([("bite_force_n".to_string(), self.bite_force_n)])
    }
    /// A lunge toward the robot (-x) with the head dipping onto the spoon.
    fn head_offset(&self, now: Moment) -> [f64; 6] {
        let e = now.envelope(0.12) * self.lunge_m;
        let toward = [-1.0, 0.0, -0.15];
        [toward[0] * e, toward[1] * e, toward[2] * e, 0.0, 0.15 * now.envelope(0.12), 0.0]
    }
    fn lip_override(&self, now: Moment) -> Option<[f64; 2]> {
        (now.active() && now.t_s >= now.window.onset_s + 0.1).then_some([-self.bite_force_n, self.bite_force_n])
    }
}
