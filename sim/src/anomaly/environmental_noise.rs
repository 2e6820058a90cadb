//! A loud sound from the environment: a door, a dropped object.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment};
use crate::microphone::Sound;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// The type.
pub struct EnvironmentalNoise;

struct Bang {
    peak_counts: f64,
    tone_hz: f64,
}

impl AnomalyType for EnvironmentalNoise {
    fn name(&self) -> &'static str {
        "environmental_noise"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "peak_counts"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.3, 5.5], [0.05, 0.5], [800.0, 12000.0])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        30.0
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        Box::new(Bang { peak_counts: magnitude, tone_hz: rng.random_range(150.0..=900.0) })
    }
}

impl Anomaly for Bang {
    fn params(&self) -> BTreeMap<String, f64> {
        BTreeMap::from([("tone_hz".to_string(), self.tone_hz)])
    }
    /// A loud, decaying ring.
    fn sound(&self, now: Moment) -> Option<Sound> {
        let w = now.window;
        let decay = (-(now.t_s - w.onset_s) / (w.end_s - w.onset_s).max(0.05)).exp();
        now.active().then_some(Sound::Impact { amplitude: self.peak_counts * decay, frequency_hz: self.tone_hz, decay_s: 0.04 })
    }
}
