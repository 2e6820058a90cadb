//! The arm controller stops updating mid-motion.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment};
use crate::realism::AnomalyMagnitudes;
use crate::scenario::Range;
use rand_chacha::ChaCha8Rng;

/// The type.
pub struct SystemFreeze;

struct Freeze;

impl AnomalyType for SystemFreeze {
    fn name(&self) -> &'static str {
        "system_freeze"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "unused"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.3, 5.0], [0.5, 3.0], [0.0, 0.0])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.0
    }
    /// Graded freezes are as short as 0.1 s.
    fn ranges(&self, magnitudes: AnomalyMagnitudes) -> AnomalyRanges {
        let gross = self.gross_ranges();
        match magnitudes {
            AnomalyMagnitudes::Gross => gross,
            AnomalyMagnitudes::Graded => AnomalyRanges { duration_s: Range { lo: 0.1, hi: gross.duration_s.hi }, ..gross },
        }
    }
    fn draw(&self, _magnitude: f64, _at: &DrawContext, _rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        Box::new(Freeze)
    }
}

impl Anomaly for Freeze {
    fn frozen(&self, now: Moment) -> bool {
        now.active()
    }
}
