//! Thresholds on a per-step anomaly score: the state-based one of Park et al. (an RBF
//! SVR from the latent state to the expected score, plus a constant c) and the fixed one
//! (c alone), with the alarm rule that turns steps into an execution-level decision.

use linfa::Dataset;
use linfa::traits::{Fit, Predict};
use linfa_svm::Svm;
use ndarray::{Array1, ArrayView1};
use serde::{Deserialize, Serialize};

use std::sync::OnceLock;

use crate::error::DetectorError;
use crate::lstm_vae::ThresholdConfig;
use crate::rbf_sum::RbfSum;
use crate::sampling::{records, subsample};

/// The expected score as a function of the latent state. The SVR is fitted on
/// standardised scores, so its epsilon and C mean the same for 4 channels as for 17.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateThreshold {
    svr: Svm<f64, f64>,
    /// Mean of the scores it was fitted on.
    pub score_mean: f64,
    /// Their standard deviation (1 when they are all equal).
    pub score_std: f64,
    /// Latent dimensions it expects.
    pub latent: usize,
    /// Steps it was fitted on.
    pub fitted_points: usize,
    /// Steps that were available (more than `fitted_points` when subsampled).
    pub available_points: usize,
    /// The SVR laid out for evaluation, made on first use.
    #[serde(skip)]
    prepared: Prepared,
}

/// [`RbfSum`] of the SVR, derived from it: equal for equal SVRs, never saved.
#[derive(Debug, Clone, Default)]
struct Prepared(OnceLock<Option<RbfSum>>);

impl PartialEq for Prepared {
    fn eq(&self, _: &Prepared) -> bool {
        true
    }
}

impl StateThreshold {
    /// Fits the SVR on `(z, score)` pairs of normal steps, subsampling evenly at random
    /// (with `seed`) to `svr_max_points`.
    pub fn fit(z: &[Vec<f32>], scores: &[f32], config: &ThresholdConfig, seed: u64) -> Result<StateThreshold, DetectorError> {
        let n = z.len().min(scores.len());
        if n < 2 {
            return Err(DetectorError::NotEnoughData("the state-based threshold needs at least 2 normal steps".into()));
        }
        let latent = z[0].len();
        let chosen = subsample(n, config.svr_max_points, seed);
        let records = records(z, &chosen, latent);
        let raw: Vec<f64> = chosen.iter().map(|&i| scores[i] as f64).collect();
        if raw.iter().any(|v| !v.is_finite()) {
            return Err(DetectorError::NotEnoughData("the state-based threshold got non-finite scores of normal steps".into()));
        }
        let score_mean = raw.iter().sum::<f64>() / raw.len() as f64;
        let variance = raw.iter().map(|v| (v - score_mean).powi(2)).sum::<f64>() / raw.len() as f64;
        let score_std = if variance > 0.0 { variance.sqrt() } else { 1.0 };
        let targets: Array1<f64> = raw.iter().map(|v| (v - score_mean) / score_std).collect();
        let svr = Svm::<f64, f64>::params()
            .c_svr(config.svr_c, Some(config.svr_epsilon))
            // linfa's Gaussian kernel is exp(-|a - b|^2 / eps): eps = 1 / gamma.
            .gaussian_kernel(1.0 / config.svr_gamma)
            .fit(&Dataset::new(records, targets))
            .map_err(|e| DetectorError::Svr(e.to_string()))?;
        Ok(StateThreshold {
            svr,
            score_mean,
            score_std,
            latent,
            fitted_points: chosen.len(),
            available_points: n,
            prepared: Prepared::default(),
        })
    }

    /// The expected score at latent state `z`.
    pub fn expected(&self, z: &[f32]) -> f64 {
        let z: Vec<f64> = z.iter().map(|&v| v as f64).collect();
        // linfa's own evaluation only if its model could not be laid out (it always can
        // for the Gaussian SVR fitted here; the values are the same).
        let value = match self.prepared.0.get_or_init(|| RbfSum::of(&self.svr, self.latent).ok()) {
            Some(sum) => sum.predict(&z),
            None => self.svr.predict(ArrayView1::from(&z[..])),
        };
        self.score_mean + self.score_std * value
    }

    /// [`StateThreshold::expected`] by linfa's `predict`, for tests.
    #[cfg(test)]
    fn expected_by_linfa(&self, z: &[f32]) -> f64 {
        let z: Vec<f64> = z.iter().map(|&v| v as f64).collect();
        self.score_mean + self.score_std * self.svr.predict(ArrayView1::from(&z[..]))
    }
}

/// Which threshold an alarm compares the score with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdKind {
    /// eta_t = SVR(z_t) + c.
    StateBased,
    /// eta = c.
    Fixed,
}

/// Per-step margins: the score minus its threshold without the constant c (SVR(z_t) for
/// the state-based threshold, nothing for the fixed one).
pub fn margins(kind: ThresholdKind, score: &[f64], expected: &[f64]) -> Vec<f64> {
    match kind {
        ThresholdKind::StateBased => score.iter().zip(expected).map(|(s, e)| s - e).collect(),
        ThresholdKind::Fixed => score.to_vec(),
    }
}

/// Counts over-threshold steps and raises the alarm at the `min_steps`-th.
#[derive(Debug, Clone, PartialEq)]
pub struct AlarmCounter {
    min_steps: usize,
    over: usize,
    alarm_step: Option<usize>,
    step: usize,
}

impl AlarmCounter {
    /// A counter that raises the alarm at the `min_steps`-th step over the threshold.
    pub fn new(min_steps: usize) -> AlarmCounter {
        AlarmCounter { min_steps, over: 0, alarm_step: None, step: 0 }
    }

    /// Records one step; returns whether the alarm is raised (now or before).
    pub fn push(&mut self, score: f64, threshold: f64) -> bool {
        if score > threshold {
            self.over += 1;
            if self.over >= self.min_steps && self.alarm_step.is_none() {
                self.alarm_step = Some(self.step);
            }
        }
        self.step += 1;
        self.alarm_step.is_some()
    }

    /// The step at which the alarm was raised, if it was.
    pub fn alarm_step(&self) -> Option<usize> {
        self.alarm_step
    }
}

/// The execution-level statistic of an alarm rule: the `min_steps`-th largest margin
/// (score minus its threshold without c). An execution raises the alarm for constant c
/// exactly when this exceeds c, so sweeping c over it traces the whole ROC curve.
///
/// # Examples
/// ```
/// use feedlab_detector::threshold::alarm_statistic;
/// assert_eq!(alarm_statistic(&[1.0, 5.0, 3.0], 2), 3.0);
/// assert_eq!(alarm_statistic(&[1.0], 2), f64::NEG_INFINITY);
/// assert!(alarm_statistic(&[f64::NAN, 1.0, 2.0], 2).is_nan());
/// ```
pub fn alarm_statistic(margins: &[f64], min_steps: usize) -> f64 {
    if margins.iter().any(|v| v.is_nan()) {
        return f64::NAN;
    }
    let mut sorted = margins.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    sorted.get(min_steps.saturating_sub(1)).copied().unwrap_or(f64::NEG_INFINITY)
}

/// The smallest c (among the statistics themselves) for which at most `rate` of the
/// executions with `statistics` raise the alarm.
pub fn c_for_false_alarm_rate(statistics: &[f64], rate: f64) -> f64 {
    let mut sorted: Vec<f64> = statistics.iter().copied().filter(|s| s.is_finite()).collect();
    if sorted.is_empty() {
        return 0.0;
    }
    sorted.sort_by(|a, b| b.total_cmp(a));
    // Alarms fire for statistics strictly above c: allow `k` of them.
    let k = (rate * statistics.len() as f64).floor() as usize;
    sorted[k.min(sorted.len() - 1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The laid-out SVR gives linfa's value within float rounding (1e-13 of the sum of
    /// the terms' magnitudes, which bounds it) at fitted, nearby and far states, before
    /// and after a save and load, and the same bits after the load.
    #[test]
    fn the_prepared_svr_equals_linfa() {
        let value = |i: usize| ((i * 7919 + 13) % 997) as f32 / 997.0 - 0.5;
        let z: Vec<Vec<f32>> = (0..300).map(|i| (0..3).map(|k| 2.0 * value(3 * i + k)).collect()).collect();
        let scores: Vec<f32> = z.iter().map(|z| z[0] * z[0] - 0.5 * z[1] + 0.1 * z[2].sin()).collect();
        let fitted = StateThreshold::fit(&z, &scores, &ThresholdConfig::default(), 7).expect("fit");
        let loaded: StateThreshold = serde_json::from_str(&serde_json::to_string(&fitted).expect("save")).expect("load");
        assert_eq!(loaded, fitted);
        let probes: Vec<Vec<f32>> =
            z.iter().take(50).cloned().chain((0..50).map(|i| (0..3).map(|k| 5.0 * value(i + 101 * k)).collect())).collect();
        let scale = fitted.score_std * (fitted.svr.alpha.iter().map(|a| a.abs()).sum::<f64>() + fitted.svr.rho.abs());
        for p in &probes {
            let (linfa, got) = (fitted.expected_by_linfa(p), fitted.expected(p));
            assert!((got - linfa).abs() <= 1e-13 * (scale + fitted.score_mean.abs()), "at {p:?}: {got} vs linfa's {linfa}");
            assert_eq!(loaded.expected(p).to_bits(), got.to_bits(), "loaded, at {p:?}");
        }
        assert!(fitted.prepared.0.get().is_some_and(Option::is_some), "the SVR was laid out");
    }
}
