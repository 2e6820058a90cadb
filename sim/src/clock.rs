//! When the robot's loops tick, chosen when an execution is built. An exact clock ticks
//! every `period` physics steps; a real one wakes late by scheduling jitter and the odd
//! spike, so each tick lands on the first physics step at or after its late instant and
//! samples are stamped then.

use crate::realism::ClockSpec;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A loop's schedule on the physics steps.
pub trait Clock: Send {
    /// Whether the loop ticks at `step` (called for every step in order).
    fn due(&mut self, step: usize) -> bool;
}

/// Ticks exactly every `period` physics steps, from step 0.
#[derive(Debug, Clone)]
pub struct ExactClock {
    period_steps: usize,
    next_step: usize,
}

impl ExactClock {
    /// Ticks every `period_steps` steps.
    pub fn new(period_steps: usize) -> Self {
        ExactClock { period_steps: period_steps.max(1), next_step: 0 }
    }
}

impl Clock for ExactClock {
    fn due(&mut self, step: usize) -> bool {
        if step < self.next_step {
            return false;
        }
        self.next_step = (self.next_step + self.period_steps).max(step + 1);
        true
    }
}

/// Ticks every `period` steps nominally, each tick late by scheduling jitter and the odd
/// spike.
#[derive(Debug, Clone)]
pub struct JitteredClock {
    period_steps: usize,
    dt_s: f64,
    tick: u64,
    next_step: usize,
    spec: ClockSpec,
    rng: ChaCha8Rng,
}

impl JitteredClock {
    /// Ticks every `period_steps` steps of `dt_s` nominally, late by `spec`'s jitter drawn from `rng`.
    pub fn new(period_steps: usize, dt_s: f64, spec: ClockSpec, rng: ChaCha8Rng) -> Self {
        let mut clock = JitteredClock { period_steps: period_steps.max(1), dt_s, tick: 0, next_step: 0, spec, rng };
        clock.next_step = clock.step_of(0);
        clock
    }

    /// The step tick `k` lands on.
    fn step_of(&mut self, k: u64) -> usize {
        let nominal = k as usize * self.period_steps;
        let spec = &self.spec;
        let n: f64 = StandardNormal.sample(&mut self.rng);
        let spike = if self.rng.random::<f64>() < spec.spike_chance {
            self.rng.random_range(spec.spike_s[0]..=spec.spike_s[1].max(spec.spike_s[0]))
        } else {
            0.0
        };
        let late_s = (n * spec.jitter_s).abs() + spike;
        // On the physics step nearest the late instant, never as late as the next
        // nominal tick, so ticks stay in order.
        let late_steps = ((late_s / self.dt_s).round() as usize).min(self.period_steps - 1);
        nominal + late_steps
    }
}

impl Clock for JitteredClock {
    fn due(&mut self, step: usize) -> bool {
        if step < self.next_step {
            return false;
        }
        self.tick += 1;
        self.next_step = self.step_of(self.tick).max(step + 1);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::population::stream_rng;

    #[test]
    fn an_exact_clock_ticks_on_multiples_and_a_real_one_is_late_by_its_jitter() {
        let mut exact = ExactClock::new(25);
        let ticks: Vec<usize> = (0..1000).filter(|&s| exact.due(s)).collect();
        assert_eq!(ticks, (0..40).map(|k| k * 25).collect::<Vec<_>>());

        let spec = ClockSpec { jitter_s: 0.001, spike_chance: 0.02, spike_s: [0.01, 0.02], ..ClockSpec::default() };
        let mut real = JitteredClock::new(25, 0.002, spec, stream_rng(9, 9));
        let ticks: Vec<usize> = (0..2_500_000).filter(|&s| real.due(s)).collect();
        assert_eq!(ticks.len(), 100_000, "one tick per period");
        let late: Vec<usize> = ticks.iter().enumerate().map(|(k, &s)| s - k * 25).collect();
        // Spikes of 10–20 ms are 5–10 steps late; half-normal jitter of 1 ms rounds to 0 or 1 step.
        let spikes = late.iter().filter(|&&l| l >= 5).count() as f64 / late.len() as f64;
        assert!((spikes - 0.02).abs() < 0.003, "spike share {spikes}");
        let small = late.iter().filter(|&&l| l <= 2).count() as f64 / late.len() as f64;
        assert!(small > 0.95, "jitter within 2 steps in {small} of ticks");
    }
}
