//! How a real person moves while asked to sit still, on top of the scripted person of
//! [`crate::person`]: wandering head motion, breathing, the odd posture correction,
//! chewing the last spoonful, a lean toward the spoon in the last second before it
//! arrives, and takes that differ from one another.

use crate::microphone::Sound;
use crate::population::Participant;
use crate::realism::{PersonSpec, dba_to_counts};
use crate::traits::{PeopleSpec, Traits};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::{PI, TAU};

/// Vertical head motion while chewing, amplitude, m ([EST]: the jaw moves the head a little).
const CHEWING_HEAD_M: f64 = 0.001;
/// How long a posture correction takes, s ([EST]).
const CORRECTION_S: f64 = 0.5;
/// How long leaning toward the spoon takes at most, s (the "last second").
pub const LEAN_S: f64 = 1.0;

/// How the person takes this spoonful.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Take {
    /// This take's value of each trait: the person's own, times the session's and the
    /// take's factors.
    pub traits: Traits,
    /// The lips close a second time.
    pub retake: bool,
    /// Scale of the spoonful's mass.
    pub spoonful: f64,
    /// Still chewing until, s.
    pub chewing_until_s: f64,
}

impl Take {
    /// The participant as they behave in this take.
    pub fn participant(&self, p: &Participant) -> Participant {
        Participant {
            lip_force_n: self.traits.lip_force_n(),
            take_delay_s: self.traits.acceptance_s(),
            take_duration_s: self.traits.take_s(),
            ..p.clone()
        }
    }
}

/// What the person does about the approaching spoon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lean {
    /// Leans toward it (it is due within the last second and not yet at the lips).
    Toward,
    /// Holds still (it is at the lips).
    Hold,
    /// Sits back (no spoon coming, or the food is taken).
    Back,
}

#[derive(Debug, Clone, Copy)]
struct Correction {
    from_m: [f64; 3],
    to_m: [f64; 3],
    start_s: f64,
}

/// The person's unscripted motion during one execution.
#[derive(Debug, Clone)]
pub struct Behaviour {
    spec: PersonSpec,
    take: Take,
    motion_rms_m: f64,
    wander_m: [f64; 3],
    breathing_hz: f64,
    breathing_phase: f64,
    correction: Correction,
    lean_m: f64,
    rng: ChaCha8Rng,
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo { rng.random_range(lo..=hi) } else { lo }
}

impl Behaviour {
    /// Draws this execution's take and motion for a person whose traits in this session
    /// are `session` (their own values times the session's factors).
    pub fn new(spec: PersonSpec, people: &PeopleSpec, session: Traits, mut rng: ChaCha8Rng) -> Self {
        let take = Take {
            traits: session.times(Traits::execution(people, &mut rng)),
            retake: rng.random::<f64>() < spec.retake_chance,
            spoonful: uniform(&mut rng, spec.spoonful),
            chewing_until_s: uniform(&mut rng, spec.chewing_s),
        };
        let motion_rms_m = take.traits.head_motion_m();
        // Start the wander in its stationary distribution.
        let wander_m = [0; 3].map(|_| gauss(&mut rng) * motion_rms_m);
        let breathing_hz = uniform(&mut rng, spec.breathing_hz);
        let breathing_phase = rng.random::<f64>() * TAU;
        let correction = Correction { from_m: [0.0; 3], to_m: [0.0; 3], start_s: f64::NEG_INFINITY };
        Behaviour { spec, take, motion_rms_m, wander_m, breathing_hz, breathing_phase, correction, lean_m: 0.0, rng }
    }

    /// This execution's take.
    pub fn take(&self) -> Take {
        self.take
    }

    /// Head offsets (x, y, z in m; yaw, pitch, roll in rad) at `t_s`, advanced by `dt_s`.
    pub fn head_offset(&mut self, t_s: f64, dt_s: f64, lean: Lean) -> [f64; 6] {
        let a = (-dt_s / self.spec.head_motion_time_s).exp();
        let drive = (1.0 - a * a).sqrt() * self.motion_rms_m;
        for w in &mut self.wander_m {
            *w = a * *w + drive * gauss(&mut self.rng);
        }
        if self.rng.random::<f64>() < self.spec.corrections_per_s * dt_s {
            let now = self.correction_at(t_s);
            let to_m = std::array::from_fn(|i| now[i] + gauss(&mut self.rng) * self.spec.correction_m);
            self.correction = Correction { from_m: now, to_m, start_s: t_s };
        }
        let most_m = self.take.traits.lean_m();
        let step = most_m * dt_s / LEAN_S;
        self.lean_m = match lean {
            Lean::Toward => (self.lean_m + step).min(most_m),
            Lean::Hold => self.lean_m,
            Lean::Back => (self.lean_m - step).max(0.0),
        };
        let correction = self.correction_at(t_s);
        let breathing = self.spec.breathing_m * (TAU * self.breathing_hz * t_s + self.breathing_phase).sin();
        let chewing =
            if t_s < self.take.chewing_until_s { CHEWING_HEAD_M * (TAU * self.take.traits.chewing_hz() * t_s).sin() } else { 0.0 };
        [
            self.wander_m[0] + correction[0] + breathing - self.lean_m,
            self.wander_m[1] + correction[1],
            self.wander_m[2] + correction[2] + chewing,
            0.0,
            0.0,
            0.0,
        ]
    }

    fn correction_at(&self, t_s: f64) -> [f64; 3] {
        let c = &self.correction;
        let s = ((t_s - c.start_s) / CORRECTION_S).clamp(0.0, 1.0);
        let s = s * s * (3.0 - 2.0 * s);
        std::array::from_fn(|i| c.from_m[i] + (c.to_m[i] - c.from_m[i]) * s)
    }

    /// The chewing sound at `t_s`, counts at a microphone of `sensitivity_dbfs`.
    pub fn sound(&self, t_s: f64, sensitivity_dbfs: f64) -> Option<Sound> {
        (t_s < self.take.chewing_until_s).then(|| {
            let bite = (PI * self.take.traits.chewing_hz() * t_s).sin().abs();
            Sound::Noise { rms: dba_to_counts(self.spec.chewing_dba, sensitivity_dbfs) * bite }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::population::stream_rng;

    #[test]
    fn head_motion_wanders_with_the_specified_rms_and_the_lean_is_bounded() {
        let spec = PersonSpec { corrections_per_s: 0.0, breathing_m: 0.0, chewing_s: [0.0, 0.0], ..PersonSpec::default() };
        let fixed = |median| crate::traits::TraitSpec { median, cv: 0.0, icc: 0.5, session_share: 0.5 };
        let people = PeopleSpec { head_motion_m: fixed(0.003), ..PeopleSpec::default() };
        let mut b = Behaviour::new(spec, &people, Traits([1.6, 0.3, 0.8, 1.5, 0.03, 0.003]), stream_rng(7, 7));
        let ys: Vec<f64> = (0..200_000).map(|k| b.head_offset(k as f64 * 0.02, 0.02, Lean::Back)[1]).collect();
        let rms = (ys.iter().map(|y| y * y).sum::<f64>() / ys.len() as f64).sqrt();
        assert!((rms - 0.003).abs() < 0.0003, "head motion rms {rms}");
        // Leaning for 2 s reaches the take's lean and no further; sitting back undoes it.
        let x0 = b.head_offset(4000.0, 0.02, Lean::Back)[0];
        let lean = b.take().traits.lean_m();
        let xs: Vec<f64> = (1..=100).map(|k| b.head_offset(4000.0 + 0.02 * k as f64, 0.02, Lean::Toward)[0]).collect();
        let leaned = x0 - xs[99];
        assert!((leaned - lean).abs() < 0.01, "leaned {leaned} m of {lean}");
    }
}
