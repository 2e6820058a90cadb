//! The person speaks or makes noise.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment};
use crate::microphone::Sound;
use rand_chacha::ChaCha8Rng;

/// The type.
pub struct SoundFromUser;

struct Voice {
    rms_counts: f64,
}

impl AnomalyType for SoundFromUser {
    fn name(&self) -> &'static str {
        "sound_from_user"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "voice_rms_counts"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.3, 5.5], [0.4, 1.5], [150.0, 2500.0])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        10.0
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, _rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        Box::new(Voice { rms_counts: magnitude })
    }
}

impl Anomaly for Voice {
    /// Speech: broadband noise modulated at a syllable rate of about 4 Hz.
    fn sound(&self, now: Moment) -> Option<Sound> {
        let since = now.t_s - now.window.onset_s;
        let syllables = (std::f64::consts::PI * 3.7 * since).sin().abs();
        now.active().then_some(Sound::Noise { rms: self.rms_counts * (0.25 + 0.75 * syllables) })
    }
}
