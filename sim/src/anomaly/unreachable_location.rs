//! The mouth is where the arm cannot reach it comfortably: the person sits farther away.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Window, unit};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The type.
pub struct UnreachableLocation;

struct FarSeat {
    window: Window,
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
    fn graded_magnitude_lo(&self) -> f64 {
        0.10
    }
    fn draw(&self, _window: Window, magnitude: f64, at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        // Farther away and often higher or to the side as well, from the start of the run.
        let direction = unit([1.0, rng.random_range(-0.5..=0.3), rng.random_range(-0.2..=0.8)]);
        let window = Window { onset_s: 0.0, end_s: at.end_of_run_s };
        Box::new(FarSeat { window, offset_m: direction.map(|d| d * magnitude) })
    }
}

impl Anomaly for FarSeat {
    fn window(&self) -> Window {
        self.window
    }
    fn window_mut(&mut self) -> &mut Window {
        &mut self.window
    }
    /// Where the person sits does not move with the robot's plan.
    fn retime(&mut self, _by_s: f64) {}
    fn finish(&mut self, end_of_run_s: f64) {
        self.window.end_s = end_of_run_s;
    }
    fn seat_offset_m(&self) -> [f64; 3] {
        self.offset_m
    }
}
