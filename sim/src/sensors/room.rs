//! What the wrist microphone hears besides the task: its own self-noise, the session's
//! room tone and ventilation, and bursts of distant speech; and the noise floor the
//! study's audio node subtracted (a factor times the mean RMS of the session's first
//! buffers, so the published energy can go negative).

use crate::microphone::Sound;
use crate::realism::{MicrophoneSpec, dba_to_counts};
use crate::session::Session;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// One execution's acoustic background.
#[derive(Debug, Clone)]
pub struct Room {
    steady_counts: f64,
    floor_counts: f64,
    speech_per_buffer: f64,
    spec: MicrophoneSpec,
    speech: Option<Burst>,
    rng: ChaCha8Rng,
}

#[derive(Debug, Clone, Copy)]
struct Burst {
    until_s: f64,
    since_s: f64,
    counts: f64,
}

impl Room {
    /// The background of `session`, heard in buffers at `buffer_hz`, drawing bursts from `rng`.
    pub fn new(spec: MicrophoneSpec, session: &Session, buffer_hz: f64, rng: ChaCha8Rng) -> Self {
        let s = spec.sensitivity_dbfs;
        let steady = [Some(spec.self_noise_dba), Some(session.room_dba), session.hvac_dba]
            .into_iter()
            .flatten()
            .map(|l| dba_to_counts(l, s).powi(2))
            .sum::<f64>()
            .sqrt();
        Room {
            steady_counts: steady,
            floor_counts: spec.floor_factor * steady,
            speech_per_buffer: session.speech_per_s / buffer_hz,
            spec,
            speech: None,
            rng,
        }
    }

    /// The background's sounds during the buffer at `t_s`.
    pub fn sounds(&mut self, t_s: f64) -> Vec<Sound> {
        let mut out = vec![Sound::Noise { rms: self.steady_counts }];
        if self.speech.is_some_and(|b| t_s >= b.until_s) {
            self.speech = None;
        }
        let start = self.rng.random::<f64>() < self.speech_per_buffer;
        let (level, length) = (draw(&mut self.rng, self.spec.speech_dba), draw(&mut self.rng, self.spec.speech_s));
        if self.speech.is_none() && start {
            let counts = dba_to_counts(level, self.spec.sensitivity_dbfs);
            self.speech = Some(Burst { until_s: t_s + length, since_s: t_s, counts });
        }
        if let Some(b) = self.speech {
            // Syllables at about 4 Hz, as the study's own speech anomaly.
            let syllables = (std::f64::consts::PI * 3.7 * (t_s - b.since_s)).sin().abs();
            out.push(Sound::Noise { rms: b.counts * (0.25 + 0.75 * syllables) });
        }
        out
    }

    /// The floor the audio node subtracts, counts.
    pub fn floor_counts(&self) -> f64 {
        self.floor_counts
    }
}

fn draw(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo { rng.random_range(lo..=hi) } else { lo }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::microphone::Microphone;
    use crate::population::stream_rng;

    #[test]
    fn a_quiet_session_reads_near_minus_the_floor_margin_and_speech_comes_at_its_rate() {
        let spec = MicrophoneSpec::default();
        let session = Session { room_dba: 55.0, hvac_dba: None, speech_per_s: 0.05, ..Session::nominal() };
        let mut room = Room::new(spec, &session, 20.0, stream_rng(4, 4));
        let mut mic = Microphone::new(0.0);
        let mut rng = stream_rng(4, 5);
        let (mut quiet, mut bursts, mut in_burst) = (Vec::new(), 0, false);
        for k in 0..200_000 {
            let sounds = room.sounds(k as f64 / 20.0);
            let talking = sounds.len() > 1;
            bursts += usize::from(talking && !in_burst);
            in_burst = talking;
            if !talking && k < 20_000 {
                quiet.push(mic.buffer_energy(&sounds, &mut rng) * 32_768.0);
            }
        }
        let mean = quiet.iter().sum::<f64>() / quiet.len() as f64;
        let expected = (dba_to_counts(55.0, -26.0).powi(2) + dba_to_counts(29.0, -26.0).powi(2)).sqrt();
        assert!((mean - expected).abs() < 0.03 * expected, "room tone {mean} counts vs {expected}");
        assert!((room.floor_counts() - 1.2 * expected).abs() < 1e-9);
        // 10,000 s at 0.05 bursts/s (less the time spent talking): about 450.
        assert!((350..=550).contains(&bursts), "{bursts} bursts");
    }
}
