//! The person's head moves into the approaching spoon.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment, sign, unit};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The type.
pub struct UtensilCollisionByUser;

/// A head shift of `shift_m` along `direction`, ramped over `ramp_s` (shared with the miss by the user).
pub(super) struct HeadShift {
    pub shift_m: f64,
    pub direction: [f64; 3],
    pub ramp_s: f64,
}

impl AnomalyType for UtensilCollisionByUser {
    fn name(&self) -> &'static str {
        "utensil_collision_by_user"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "head_shift_m"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([1.2, 2.4], [0.8, 2.0], [0.02, 0.05])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.005
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        let side = rng.random_range(-1.0..=1.0);
        let up = sign(rng);
        Box::new(HeadShift { shift_m: magnitude, direction: unit([0.0, side, up]), ramp_s: 0.35 })
    }
}

impl Anomaly for HeadShift {
    fn head_offset(&self, now: Moment) -> [f64; 6] {
        let e = now.envelope(self.ramp_s) * self.shift_m;
        let d = self.direction;
        [d[0] * e, d[1] * e, d[2] * e, 0.0, 0.0, 0.0]
    }
}
