//! Sessions: a participant's executions come in sessions of a few, each on its own day,
//! in its own room, sat a little differently, the bowl put down in another spot, and the
//! person a little different from their usual self.

use crate::population::stream_rng;
use crate::realism::RealismSpec;
use crate::traits::Traits;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Random streams of sessions.
const SESSION_STREAM_BASE: u64 = 1 << 44;

/// What is shared by the executions of one session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Session {
    /// Room tone, dBA.
    pub room_dba: f64,
    /// Ventilation level, dBA, when it runs.
    pub hvac_dba: Option<f64>,
    /// Distant speech bursts per second.
    pub speech_per_s: f64,
    /// Extra seat offset of the session, torso frame, m.
    pub seat_m: [f64; 3],
    /// This session's factor on each of the participant's traits.
    pub traits: Traits,
    /// Where the bowl stands on the table, offset from its nominal place, m (x, y).
    pub bowl_m: [f64; 2],
}

impl Session {
    /// A session with no differences (a 35 dBA room, nothing else).
    pub fn nominal() -> Self {
        Session { room_dba: 35.0, hvac_dba: None, speech_per_s: 0.0, seat_m: [0.0; 3], traits: Traits::ONE, bowl_m: [0.0; 2] }
    }

    /// Draws session `index` of `participant` in set `set_index` from the scenario's seed.
    pub fn draw(spec: &RealismSpec, seed: u64, set_index: usize, participant: u32, index: u32) -> Self {
        let stream = SESSION_STREAM_BASE + ((set_index as u64) << 32) + (u64::from(participant) << 16) + u64::from(index);
        let mut rng = stream_rng(seed, stream);
        let m = &spec.microphone;
        let s = &spec.session;
        let mut uniform = |[lo, hi]: [f64; 2]| if hi > lo { rng.random_range(lo..=hi) } else { lo };
        let room_dba = uniform(m.room_dba);
        let hvac_level = uniform(m.hvac_dba);
        let speech_per_s = uniform(m.speech_per_s);
        let hvac_dba = (rng.random::<f64>() < m.hvac_chance).then_some(hvac_level);
        let seat_m = [0; 3].map(|_| {
            let n: f64 = StandardNormal.sample(&mut rng);
            n * s.seat_m
        });
        let traits = Traits::session(&spec.people, &mut rng);
        let bowl_m = [0; 2].map(|_| {
            let n: f64 = StandardNormal.sample(&mut rng);
            n * s.bowl_m
        });
        Session { room_dba, hvac_dba, speech_per_s, seat_m, traits, bowl_m }
    }
}
