//! What the timing examples share: their numeric arguments, and the fastest and the
//! median time of repeated calls (the fastest is what a noisy machine hides least).

// Each example uses only some of these.
#![allow(dead_code)]
use std::time::{Duration, Instant};

/// The command line's numeric arguments, by position.
pub struct Args(Vec<usize>);

impl Args {
    pub fn read() -> Args {
        Args(std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect())
    }

    /// The `i`th, or `default`.
    pub fn get(&self, i: usize, default: usize) -> usize {
        self.0.get(i).copied().unwrap_or(default)
    }
}

/// Fastest and median milliseconds of `n` calls (at least one), `idle` apart (untimed).
pub fn time(n: usize, idle: Duration, mut call: impl FnMut()) -> (f64, f64) {
    let mut ms: Vec<f64> = (0..n.max(1))
        .map(|_| {
            std::thread::sleep(idle);
            let started = Instant::now();
            call();
            started.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    (ms[0], ms[ms.len() / 2])
}
