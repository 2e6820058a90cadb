//! The nominal band: the bar a learnt detector must clear. Per step of the resampled
//! feeding window, the mean and standard deviation of every channel over the normal
//! training executions; a step's margin is the largest |z| over channels. Nothing is
//! learnt beyond those two moments.

use super::{Baseline, BaselineConfig, prepare, sequences};
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;

/// Smallest spread a step's band may have, in the [0, 1]-scaled units of the
/// preprocessing: a channel that never moves in training would otherwise give an
/// infinite z for any change (1% of the channel's training range).
const MIN_SPREAD: f64 = 0.01;

/// A fitted nominal band.
pub struct NominalBand {
    preprocessor: Preprocessor,
    /// Mean per step and channel.
    mean: Vec<Vec<f64>>,
    /// Standard deviation per step and channel (at least [`MIN_SPREAD`]).
    spread: Vec<Vec<f64>>,
}

impl NominalBand {
    /// Fits the band on the normal training windows (pre-training data is not used: the
    /// band is of this study's task and people).
    pub fn fit(train: &[RawWindow], channels: &ChannelSet, config: &BaselineConfig) -> Result<NominalBand, DetectorError> {
        let prepared = prepare(train, &[], channels, config)?;
        let n = prepared.train.len() as f64;
        let width = prepared.preprocessor.width();
        let mut mean = vec![vec![0.0; width]; config.steps];
        let mut spread = vec![vec![0.0; width]; config.steps];
        for seq in &prepared.train {
            for (t, row) in seq.iter().enumerate() {
                for (c, &v) in row.iter().enumerate() {
                    mean[t][c] += f64::from(v) / n;
                }
            }
        }
        for seq in &prepared.train {
            for (t, row) in seq.iter().enumerate() {
                for (c, &v) in row.iter().enumerate() {
                    spread[t][c] += (f64::from(v) - mean[t][c]).powi(2) / (n - 1.0);
                }
            }
        }
        for s in spread.iter_mut().flatten() {
            *s = s.sqrt().max(MIN_SPREAD);
        }
        Ok(NominalBand { preprocessor: prepared.preprocessor, mean, spread })
    }
}

impl Baseline for NominalBand {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        let scaled = sequences(&self.preprocessor, inputs)?;
        Ok(scaled
            .into_iter()
            .zip(inputs)
            .map(|((time_s, rows), w)| {
                let margin = rows
                    .iter()
                    .enumerate()
                    .map(|(t, row)| {
                        // Past the training length, the band of its last step.
                        let t = t.min(self.mean.len() - 1);
                        row.iter()
                            .enumerate()
                            .map(|(c, &v)| ((f64::from(v) - self.mean[t][c]) / self.spread[t][c]).abs())
                            .fold(0.0, f64::max)
                    })
                    .collect();
                StepMargins { execution_id: w.id, time_s, margin }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::Source;

    fn window(id: u32, level: f64) -> RawWindow {
        let times_s: Vec<f64> = (0..20).map(|k| k as f64 * 0.05).collect();
        let values = times_s.iter().map(|t| vec![level + t, 1.0]).collect();
        RawWindow { id, times_s, values }
    }

    #[test]
    fn a_window_inside_the_band_scores_low_and_one_outside_scores_its_z() {
        let channels =
            ChannelSet { label: "two".into(), names: vec!["a".into(), "b".into()], sources: vec![Source::Column(0), Source::Column(1)] };
        let train: Vec<RawWindow> = (0..50).map(|i| window(i, (i % 5) as f64 * 0.1)).collect();
        let config = BaselineConfig { steps: 20, ..BaselineConfig::default() };
        let band = NominalBand::fit(&train, &channels, &config).expect("fits");
        let inside = band.margins(&[window(100, 0.2)]).expect("scores");
        let outside = band.margins(&[window(101, 2.0)]).expect("scores");
        assert!(inside[0].margin.iter().all(|&m| m < 1.0), "{:?}", inside[0].margin);
        assert!(outside[0].margin.iter().all(|&m| m > 10.0), "{:?}", outside[0].margin);
    }
}
