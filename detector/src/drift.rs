//! Channels that drift while their training rows are recorded. A per-step detector
//! judges each row against the training rows; a channel that moves through its range
//! during them (a rig's temperature warming up) puts every later row outside what they
//! showed, whatever happens to the process, and its false alarms swamp the anomalies.
//! A point-wise study leaves such channels out of its `all` input by default
//! (`[pointwise] drifting = "exclude"`) and says which, with their drift.

use feedlab_dataset::series::Series;
use serde::{Deserialize, Serialize};

/// What a study does with drifting channels.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Drifting {
    /// Left out of the `all` input (an input that names its channels keeps them).
    #[default]
    Exclude,
    /// Kept.
    Keep,
}

/// How far a channel drifts across one series: the rise of its least-squares line over
/// the series' rows, in the rows' standard deviations (0 for a constant channel or a
/// series of fewer than 3 rows).
///
/// # Examples
/// ```
/// use feedlab_detector::drift::rise_in_sd;
/// let ramp: Vec<f64> = (0..100).map(f64::from).collect();
/// let noise: Vec<f64> = (0..100).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
/// assert!(rise_in_sd(&ramp) > 3.0);
/// assert!(rise_in_sd(&noise) < 0.1);
/// ```
pub fn rise_in_sd(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 3 {
        return 0.0;
    }
    let nf = n as f64;
    let t_mean = (nf - 1.0) / 2.0;
    let x_mean = values.iter().sum::<f64>() / nf;
    let (mut sxy, mut stt, mut sxx) = (0.0, 0.0, 0.0);
    for (i, &x) in values.iter().enumerate() {
        let (dt, dx) = (i as f64 - t_mean, x - x_mean);
        sxy += dt * dx;
        stt += dt * dt;
        sxx += dx * dx;
    }
    let sd = (sxx / (nf - 1.0)).sqrt();
    if sd <= 1e-12 { 0.0 } else { (sxy / stt * nf / sd).abs() }
}

/// Each of `columns`' drift over the training series `train`: the median over the
/// series of [`rise_in_sd`].
pub fn drift_of_columns(train: &[&Series], columns: &[usize]) -> Vec<f64> {
    columns
        .iter()
        .map(|&c| {
            let mut rises: Vec<f64> = train.iter().map(|s| rise_in_sd(&s.values.iter().map(|r| r[c]).collect::<Vec<_>>())).collect();
            rises.sort_by(f64::total_cmp);
            match rises.len() {
                0 => 0.0,
                n if n % 2 == 1 => rises[n / 2],
                n => (rises[n / 2 - 1] + rises[n / 2]) / 2.0,
            }
        })
        .collect()
}

/// A channel left out, and its drift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriftingChannel {
    /// Channel name.
    pub channel: String,
    /// Its drift ([`drift_of_columns`]).
    pub rise_sd: f64,
}
