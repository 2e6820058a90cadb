//! RANDOM: flags a random share of executions (or of steps); its sensitivity is that share.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Baseline;
use crate::channels::RawWindow;
use crate::error::DetectorError;
use crate::method::StepMargins;

/// Draws one uniform number per window, placing the alarm at its end so that onset
/// timing neither helps nor hurts it; or, for point-wise studies, one per step.
pub struct Random {
    seed: u64,
    min_alarm_steps: usize,
    per_step: bool,
}

impl Random {
    /// A RANDOM detector drawing from `seed`.
    pub fn new(seed: u64, min_alarm_steps: usize, per_step: bool) -> Random {
        Random { seed, min_alarm_steps, per_step }
    }
}

impl Baseline for Random {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        Ok(inputs
            .iter()
            .map(|w| {
                let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ (u64::from(w.id) << 20));
                let n = w.times_s.len();
                let margin = if self.per_step {
                    (0..n).map(|_| rng.random()).collect()
                } else {
                    let u: f64 = rng.random();
                    (0..n).map(|k| if k + self.min_alarm_steps >= n { u } else { f64::NEG_INFINITY }).collect()
                };
                StepMargins { execution_id: w.id, time_s: w.times_s.clone(), margin }
            })
            .collect())
    }
}
