//! RANDOM: flags a random share of executions; its sensitivity is that share.

use feedlab_dataset::Execution;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Baseline;
use crate::error::DetectorError;
use crate::method::StepMargins;

/// Draws one uniform number per execution; the alarm is placed at the end of the feeding
/// window, so that onset timing neither helps nor hurts it.
pub struct Random {
    seed: u64,
    min_alarm_steps: usize,
}

impl Random {
    /// A RANDOM detector drawing from `seed`.
    pub fn new(seed: u64, min_alarm_steps: usize) -> Random {
        Random { seed, min_alarm_steps }
    }
}

impl Baseline for Random {
    fn margins(&self, executions: &[Execution]) -> Result<Vec<StepMargins>, DetectorError> {
        Ok(executions
            .iter()
            .map(|e| {
                let id = e.info.execution_id;
                let u: f64 = ChaCha8Rng::seed_from_u64(self.seed ^ (u64::from(id) << 20)).random();
                let times: Vec<f64> = e.feeding_window().map(|s| s.time_s).collect();
                let n = times.len();
                let margin = (0..n).map(|k| if k + self.min_alarm_steps >= n { u } else { f64::NEG_INFINITY }).collect();
                StepMargins { execution_id: id, time_s: times, margin }
            })
            .collect())
    }
}
