//! The wrist microphone: 16-bit audio at 44.1 kHz, reduced to the RMS of each
//! 1,024-frame buffer as in the study.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::TAU;

/// Audio sampling rate, Hz.
pub const AUDIO_RATE_HZ: f64 = 44_100.0;
/// Frames per buffer.
pub const BUFFER_FRAMES: usize = 1024;
/// Full scale of 16-bit audio.
const FULL_SCALE: f64 = 32_768.0;

/// A sound heard during one buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sound {
    /// A struck object: a decaying tone with amplitude in 16-bit counts.
    Impact {
        /// Peak amplitude, counts.
        amplitude: f64,
        /// Tone frequency, Hz.
        frequency_hz: f64,
        /// Decay time, s.
        decay_s: f64,
    },
    /// Broadband noise (scraping, voices, the environment), RMS in counts.
    Noise {
        /// RMS amplitude, counts.
        rms: f64,
    },
}

/// The microphone and its noise floor.
#[derive(Debug, Clone)]
pub struct Microphone {
    floor_counts: f64,
    buffer: Vec<f64>,
}

impl Microphone {
    /// A microphone whose background noise has RMS `floor_counts`.
    pub fn new(floor_counts: f64) -> Self {
        Microphone { floor_counts: floor_counts.max(0.0), buffer: vec![0.0; BUFFER_FRAMES] }
    }

    /// Synthesises one buffer with `sounds` on top of the floor and returns its
    /// normalised RMS (the `sound_energy` signal).
    pub fn buffer_energy(&mut self, sounds: &[Sound], rng: &mut ChaCha8Rng) -> f64 {
        // Independent Gaussian sources add in variance: draw the floor and all broadband
        // noise as one source.
        let noise_var: f64 = sounds
            .iter()
            .map(|s| match s {
                Sound::Noise { rms } => rms * rms,
                Sound::Impact { .. } => 0.0,
            })
            .sum();
        let sd = (self.floor_counts * self.floor_counts + noise_var).sqrt();
        for v in &mut self.buffer {
            let n: f64 = StandardNormal.sample(rng);
            *v = sd * n;
        }
        for sound in sounds {
            if let Sound::Impact { amplitude, frequency_hz, decay_s } = *sound {
                for (i, v) in self.buffer.iter_mut().enumerate() {
                    let t = i as f64 / AUDIO_RATE_HZ;
                    *v += amplitude * (-t / decay_s).exp() * (TAU * frequency_hz * t).sin();
                }
            }
        }
        let sum_sq: f64 = self
            .buffer
            .iter()
            .map(|v| {
                // 16-bit quantisation with clipping, as a real sound card does.
                let q = v.round().clamp(-FULL_SCALE, FULL_SCALE - 1.0);
                q * q
            })
            .sum();
        (sum_sq / BUFFER_FRAMES as f64).sqrt() / FULL_SCALE
    }
}
