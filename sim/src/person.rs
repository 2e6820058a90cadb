//! The simulated person: head posture with sway and tremor, and lips that close on
//! the spoon to take the food.

use crate::population::Participant;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::TAU;

/// Radius around the mouth inside which the person starts taking the food, m.
pub const TAKE_RADIUS_M: f64 = 0.025;
/// The lower lip's force as a share of the upper lip's.
const LOWER_LIP_SHARE: f64 = 0.5;
/// Tremor correlation time, s (tremor is a few-hertz, band-limited wobble).
const TREMOR_TIME_S: f64 = 0.08;

/// What the lips are doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lips {
    /// Open, waiting for the spoon.
    Waiting,
    /// The spoon arrived at `since_s`; the lips close after the take delay.
    Arrived {
        /// Arrival time, s.
        since_s: f64,
    },
    /// Closed on the spoon since `since_s`.
    Closed {
        /// Closing time, s.
        since_s: f64,
    },
    /// Food taken; the lips stay relaxed.
    Done,
}

/// The person's behaviour during one execution.
#[derive(Debug, Clone)]
pub struct Person {
    participant: Participant,
    sway_phase: [f64; 3],
    sway_ratio: [f64; 3],
    tremor: [f64; 3],
    lips: Lips,
    retakes: u32,
}

impl Person {
    /// A person acting as `participant`, with this execution's random phases.
    pub fn new(participant: Participant, rng: &mut ChaCha8Rng) -> Self {
        let sway_phase = [rng.random::<f64>() * TAU, rng.random::<f64>() * TAU, rng.random::<f64>() * TAU];
        // Incommensurate frequencies per axis so that sway never repeats exactly.
        let sway_ratio = [1.0, 0.73 + 0.1 * rng.random::<f64>(), 1.31 + 0.1 * rng.random::<f64>()];
        Person { participant, sway_phase, sway_ratio, tremor: [0.0; 3], lips: Lips::Waiting, retakes: 0 }
    }

    /// The same person, closing the lips on the spoon a second time if `retake`.
    pub fn with_retake(mut self, retake: bool) -> Self {
        self.retakes = u32::from(retake);
        self
    }

    /// Head actuator targets at `t_s`: translation x, y, z (m), then yaw, pitch, roll (rad).
    pub fn head_targets(&mut self, t_s: f64, dt_s: f64, rng: &mut ChaCha8Rng) -> [f64; 6] {
        let p = &self.participant;
        let a = (-dt_s / TREMOR_TIME_S).exp();
        let drive = (1.0 - a * a).sqrt() * p.tremor_rad;
        for v in &mut self.tremor {
            let n: f64 = StandardNormal.sample(rng);
            *v = a * *v + drive * n;
        }
        let sway = |i: usize| p.head_sway_m * (TAU * p.head_sway_hz * self.sway_ratio[i] * t_s + self.sway_phase[i]).sin();
        [sway(0), sway(1), 0.5 * sway(2), p.head_yaw_rad + self.tremor[0], p.head_pitch_rad + self.tremor[1], self.tremor[2]]
    }

    /// Lip forces (upper, lower) in N at `t_s`, given the spoon tip's distance to the
    /// true mouth: the person takes the food from a spoon that has come close, whatever
    /// the robot meant. Also reports whether the lips are closed.
    pub fn lip_forces(&mut self, t_s: f64, tip_to_mouth_m: f64) -> ([f64; 2], bool) {
        let p = &self.participant;
        self.lips = match self.lips {
            Lips::Waiting if tip_to_mouth_m < TAKE_RADIUS_M => Lips::Arrived { since_s: t_s },
            Lips::Arrived { since_s } if t_s - since_s >= p.take_delay_s => Lips::Closed { since_s: t_s },
            Lips::Closed { since_s } if t_s - since_s >= p.take_duration_s => Lips::Done,
            // A second go at a spoon still at the lips, after the usual delay.
            Lips::Done if self.retakes > 0 && tip_to_mouth_m < TAKE_RADIUS_M => {
                self.retakes -= 1;
                Lips::Arrived { since_s: t_s }
            }
            other => other,
        };
        match self.lips {
            // The upper lip presses the food off the spoon; the lower lip only supports it.
            Lips::Closed { .. } => ([-p.lip_force_n, LOWER_LIP_SHARE * p.lip_force_n], true),
            _ => ([0.0, 0.0], false),
        }
    }

    /// How long the lips take to take the food off the spoon, s.
    pub fn take_duration_s(&self) -> f64 {
        self.participant.take_duration_s
    }

    /// Current lip state.
    pub fn lips(&self) -> Lips {
        self.lips
    }
}
