//! Confidence intervals by the bootstrap over participants: the folds of a
//! leave-one-person-out study are people, and executions of one person are not
//! independent, so a resample draws whole participants with replacement and pools their
//! executions. Seeded, so the same results give the same intervals; paired, so two
//! methods (or a baseline and a new run) scored on the same participants are compared on
//! the same resamples.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::DetectorError;

/// Bootstrap settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BootstrapConfig {
    /// Resamples of the participants.
    pub resamples: usize,
    /// Coverage of the intervals.
    pub confidence: f64,
    /// Seed of the resampling.
    pub seed: u64,
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        BootstrapConfig { resamples: 1000, confidence: 0.95, seed: 2018 }
    }
}

impl BootstrapConfig {
    /// Checks the settings.
    pub fn check(&self) -> Result<(), DetectorError> {
        if self.resamples < 100 {
            return Err(DetectorError::param("evaluation.bootstrap.resamples", format!("must be at least 100, got {}", self.resamples)));
        }
        if !(self.confidence > 0.5 && self.confidence < 1.0) {
            return Err(DetectorError::param("evaluation.bootstrap.confidence", format!("must be in (0.5, 1), got {}", self.confidence)));
        }
        Ok(())
    }
}

/// A two-sided confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower bound.
    #[serde(with = "crate::json_f64")]
    pub lo: f64,
    /// Upper bound.
    #[serde(with = "crate::json_f64")]
    pub hi: f64,
}

impl Interval {
    /// The interval that says nothing (too few resamples gave a value).
    pub const UNKNOWN: Interval = Interval { lo: f64::NAN, hi: f64::NAN };

    /// Whether `v` lies inside.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{:.3}, {:.3}]", self.lo, self.hi)
    }
}

/// The resamples: each a list of participant indices `0..participants`, drawn with
/// replacement.
pub fn resamples(participants: usize, config: &BootstrapConfig) -> Vec<Vec<usize>> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    (0..config.resamples).map(|_| (0..participants).map(|_| rng.random_range(0..participants.max(1))).collect()).collect()
}

/// The percentile interval of `estimates` (NaNs, from resamples in which the statistic
/// is undefined, are left out; fewer than half defined gives [`Interval::UNKNOWN`]).
pub fn percentile_interval(estimates: &[f64], confidence: f64) -> Interval {
    let mut v: Vec<f64> = estimates.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() || v.len() * 2 < estimates.len() {
        return Interval::UNKNOWN;
    }
    v.sort_by(f64::total_cmp);
    let alpha = (1.0 - confidence) / 2.0;
    Interval { lo: quantile(&v, alpha), hi: quantile(&v, 1.0 - alpha) }
}

/// Linear-interpolation quantile of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let x = q * (sorted.len() - 1) as f64;
    let (i, frac) = (x.floor() as usize, x - x.floor());
    match sorted.get(i + 1) {
        Some(next) if frac > 0.0 => sorted[i] + frac * (next - sorted[i]),
        _ => sorted[i],
    }
}

/// The interval of `statistic` over participant resamples: `statistic` gets the
/// multiset of participant indices of one resample.
pub fn interval(participants: usize, config: &BootstrapConfig, statistic: impl Fn(&[usize]) -> f64) -> Interval {
    let estimates: Vec<f64> = resamples(participants, config).iter().map(|r| statistic(r)).collect();
    percentile_interval(&estimates, config.confidence)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resamples_are_seeded_and_draw_with_replacement() {
        let c = BootstrapConfig { resamples: 200, ..BootstrapConfig::default() };
        let a = resamples(5, &c);
        assert_eq!(a, resamples(5, &c));
        assert_ne!(a, resamples(5, &BootstrapConfig { seed: 1, ..c.clone() }));
        assert!(a.iter().all(|r| r.len() == 5 && r.iter().all(|&p| p < 5)));
        assert!(
            a.iter().any(|r| {
                let mut s = r.clone();
                s.sort();
                s.dedup();
                s.len() < 5
            }),
            "never a repeat"
        );
    }

    #[test]
    fn percentile_interval_of_known_values() {
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        let i = percentile_interval(&v, 0.9);
        assert!((i.lo - 5.0).abs() < 1e-9 && (i.hi - 95.0).abs() < 1e-9, "{i:?}");
        let mostly_nan = [f64::NAN, f64::NAN, 1.0];
        assert!(percentile_interval(&mostly_nan, 0.95).lo.is_nan());
    }
}
