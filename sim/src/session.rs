//! Sessions: a participant's executions come in sessions of a few, each on its own day,
//! in its own room, sat a little differently.

use crate::population::stream_rng;
use crate::realism::RealismSpec;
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
    /// Scale of the participant's lip force in this session.
    pub lip_force_scale: f64,
}

impl Session {
    /// A session with no differences (a 35 dBA room, nothing else).
    pub fn nominal() -> Self {
        Session { room_dba: 35.0, hvac_dba: None, speech_per_s: 0.0, seat_m: [0.0; 3], lip_force_scale: 1.0 }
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
        let scale = uniform([1.0 - s.lip_force_variation, 1.0 + s.lip_force_variation]);
        let hvac_dba = (rng.random::<f64>() < m.hvac_chance).then_some(hvac_level);
        let seat_m = [0; 3].map(|_| {
            let n: f64 = StandardNormal.sample(&mut rng);
            n * s.seat_m
        });
        Session { room_dba, hvac_dba, speech_per_s, seat_m, lip_force_scale: scale }
    }
}
