//! The mouth is where the arm cannot reach it comfortably: the person sits farther away.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Span, unit};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The type.
pub struct UnreachableLocation;

struct FarSeat {
    offset_m: [f64; 3],
}

impl AnomalyType for UnreachableLocation {
    fn name(&self) -> &'static str {
        "unreachable_location"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "extra_distance_m"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.0, 0.0], [0.0, 0.0], [0.18, 0.38])
    }
    fn span(&self) -> Span {
        Span::WholeRun
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.10
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        // Farther away and often higher or to the side as well, from the start of the run.
        let direction = unit([1.0, rng.random_range(-0.5..=0.3), rng.random_range(-0.2..=0.8)]);
        Box::new(FarSeat { offset_m: direction.map(|d| d * magnitude) })
    }
}

impl Anomaly for FarSeat {
    fn seat_offset_m(&self) -> [f64; 3] {
        self.offset_m
    }
}
