//! The person moves the head away: the spoon arrives where the mouth was.

use super::utensil_collision_by_user::HeadShift;
use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, unit};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The type.
pub struct UtensilMissByUser;

impl AnomalyType for UtensilMissByUser {
    fn name(&self) -> &'static str {
        "utensil_miss_by_user"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "head_withdrawal_m"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([1.0, 2.5], [1.5, 3.0], [0.04, 0.10])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.01
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        let side = rng.random_range(-0.7..=0.7);
        let up = rng.random_range(-0.3..=0.5);
        Box::new(HeadShift { shift_m: magnitude, direction: unit([1.0, side, up]), ramp_s: 0.45 })
    }
}
