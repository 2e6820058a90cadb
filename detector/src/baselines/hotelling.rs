//! Hotelling's T² and the PCA T² + Q statistic: the multivariate-statistics baselines of
//! process monitoring, strong on multi-run industrial benchmarks. Both see each step on
//! its own (no time structure), on the shared preprocessing's channels; the mean and
//! covariance come from every step of the normal training sequences.
//!
//! - T²: (x − μ)ᵀ Σ⁻¹ (x − μ), with a small ridge so a channel that never moves does not
//!   make Σ singular.
//! - T² + Q: Σ's principal components that explain [`EXPLAINED`] of the variance give
//!   T²ₖ = Σⱼ tⱼ² / λⱼ, and the squared residual outside them Q (the SPE); the margin is
//!   T²ₖ / k + Q / E\[Q\], each divided by its mean on normal data, so neither dominates
//!   by scale (the alarm constant c is then chosen as for every method).

use super::{Baseline, BaselineConfig, prepare, sequences};
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Share of the variance the T² + Q model's components explain.
pub const EXPLAINED: f64 = 0.9;
/// Ridge added to Σ's diagonal, relative to its mean variance.
const RIDGE: f64 = 1e-6;

/// Mean and covariance of the normal training steps.
struct Moments {
    preprocessor: Preprocessor,
    mean: DVector<f64>,
    covariance: DMatrix<f64>,
}

fn moments(train: &[RawWindow], channels: &ChannelSet, config: &BaselineConfig) -> Result<Moments, DetectorError> {
    let prepared = prepare(train, &[], channels, config)?;
    let d = prepared.preprocessor.width();
    let rows: Vec<DVector<f64>> =
        prepared.train.iter().flatten().map(|row| DVector::from_iterator(d, row.iter().map(|&v| f64::from(v)))).collect();
    if rows.len() <= d {
        return Err(DetectorError::NotEnoughData(format!("Hotelling's T² needs more normal steps ({}) than channels ({d})", rows.len())));
    }
    let n = rows.len() as f64;
    let mean = rows.iter().fold(DVector::zeros(d), |acc, r| acc + r) / n;
    let mut covariance = rows.iter().fold(DMatrix::zeros(d, d), |acc, r| {
        let x = r - &mean;
        acc + &x * x.transpose()
    }) / (n - 1.0);
    let ridge = RIDGE * (covariance.trace() / d as f64).max(f64::MIN_POSITIVE);
    for i in 0..d {
        covariance[(i, i)] += ridge;
    }
    Ok(Moments { preprocessor: prepared.preprocessor, mean, covariance })
}

/// Per-step margins of `inputs` by `statistic` of the centred step.
fn margins_by(
    preprocessor: &Preprocessor,
    mean: &DVector<f64>,
    inputs: &[RawWindow],
    statistic: impl Fn(&DVector<f64>) -> f64,
) -> Result<Vec<StepMargins>, DetectorError> {
    let d = mean.len();
    Ok(sequences(preprocessor, inputs)?
        .into_iter()
        .zip(inputs)
        .map(|((time_s, rows), w)| StepMargins {
            execution_id: w.id,
            time_s,
            margin: rows.iter().map(|row| statistic(&(DVector::from_iterator(d, row.iter().map(|&v| f64::from(v))) - mean))).collect(),
        })
        .collect())
}

/// A fitted Hotelling T².
pub struct HotellingT2 {
    preprocessor: Preprocessor,
    mean: DVector<f64>,
    precision: DMatrix<f64>,
}

impl HotellingT2 {
    /// Fits the mean and inverse covariance on the normal training sequences.
    pub fn fit(train: &[RawWindow], channels: &ChannelSet, config: &BaselineConfig) -> Result<HotellingT2, DetectorError> {
        let m = moments(train, channels, config)?;
        let precision = m
            .covariance
            .cholesky()
            .ok_or_else(|| DetectorError::NotEnoughData("the training steps' covariance is not positive definite".into()))?
            .inverse();
        Ok(HotellingT2 { preprocessor: m.preprocessor, mean: m.mean, precision })
    }
}

impl Baseline for HotellingT2 {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        margins_by(&self.preprocessor, &self.mean, inputs, |x| (x.transpose() * &self.precision * x)[(0, 0)])
    }
}

/// A fitted PCA T² + Q.
pub struct PcaT2Q {
    preprocessor: Preprocessor,
    mean: DVector<f64>,
    /// The kept components as columns, and their variances.
    components: DMatrix<f64>,
    variances: DVector<f64>,
    /// E[Q] on normal data: the sum of the discarded variances.
    residual_mean: f64,
}

impl PcaT2Q {
    /// Fits the principal components on the normal training sequences.
    pub fn fit(train: &[RawWindow], channels: &ChannelSet, config: &BaselineConfig) -> Result<PcaT2Q, DetectorError> {
        let m = moments(train, channels, config)?;
        let eigen = SymmetricEigen::new(m.covariance);
        let mut order: Vec<usize> = (0..eigen.eigenvalues.len()).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let values: Vec<f64> = order.iter().map(|&i| eigen.eigenvalues[i].max(0.0)).collect();
        let total: f64 = values.iter().sum::<f64>().max(f64::MIN_POSITIVE);
        let d = values.len();
        // At least one component, and (with 2 or more channels) at least one left for Q.
        let mut k = 1;
        while k < d.saturating_sub(1) && values.iter().take(k).sum::<f64>() / total < EXPLAINED {
            k += 1;
        }
        let components =
            DMatrix::from_columns(&order.iter().take(k).map(|&i| eigen.eigenvectors.column(i).into_owned()).collect::<Vec<_>>());
        let variances = DVector::from_iterator(k, values.iter().take(k).map(|v| v.max(f64::MIN_POSITIVE)));
        let residual_mean = values.iter().skip(k).sum::<f64>().max(RIDGE * total / d as f64);
        Ok(PcaT2Q { preprocessor: m.preprocessor, mean: m.mean, components, variances, residual_mean })
    }

    /// How many components the model kept.
    pub fn components(&self) -> usize {
        self.variances.len()
    }
}

impl Baseline for PcaT2Q {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        let k = self.variances.len() as f64;
        margins_by(&self.preprocessor, &self.mean, inputs, |x| {
            let scores = self.components.transpose() * x;
            let t2: f64 = scores.iter().zip(self.variances.iter()).map(|(t, l)| t * t / l).sum();
            let q = (x - &self.components * &scores).norm_squared();
            t2 / k + q / self.residual_mean
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Windows of 2 correlated channels (b = a + noise), and one step that breaks the
    /// correlation without leaving either channel's range.
    fn windows(n: usize, broken: bool) -> Vec<RawWindow> {
        (0..n)
            .map(|i| {
                let values = (0..20)
                    .map(|t| {
                        let a = ((i * 20 + t) as f64 * 0.37).sin();
                        let noise = ((i * 20 + t) as f64 * 1.91).cos() * 0.02;
                        let b = if broken && t == 10 { -a } else { a + noise };
                        vec![a, b]
                    })
                    .collect();
                RawWindow { id: i as u32, times_s: (0..20).map(|t| t as f64).collect(), values }
            })
            .collect()
    }

    fn channels() -> ChannelSet {
        ChannelSet::of_columns("all", &["a".to_string(), "b".to_string()]).expect("channels")
    }

    fn config() -> BaselineConfig {
        BaselineConfig { steps: 20, ..BaselineConfig::default() }
    }

    #[test]
    fn a_broken_correlation_stands_out_though_each_channel_stays_in_range() {
        let train = windows(10, false);
        let test = windows(1, true);
        let t2 = HotellingT2::fit(&train, &channels(), &config()).expect("fit");
        let pca = PcaT2Q::fit(&train, &channels(), &config()).expect("fit");
        assert_eq!(pca.components(), 1, "one component explains the correlated pair");
        for (name, m) in [("T2", t2.margins(&test).expect("margins")), ("T2+Q", pca.margins(&test).expect("margins"))] {
            let margin = &m[0].margin;
            let others = margin.iter().enumerate().filter(|(t, _)| *t != 10).map(|(_, v)| *v).fold(0.0, f64::max);
            assert!(margin[10] > 20.0 * others, "{name}: broken step {} vs at most {others} elsewhere", margin[10]);
        }
    }

    #[test]
    fn normal_steps_average_near_the_statistics_expectation() {
        let train = windows(40, false);
        let t2 = HotellingT2::fit(&train, &channels(), &config()).expect("fit");
        let m = t2.margins(&train).expect("margins");
        let all: Vec<f64> = m.iter().flat_map(|s| s.margin.iter().copied()).collect();
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        // E[T²] on the fitting data is d (n - 1) / n: close to 2 channels.
        assert!((mean - 2.0).abs() < 0.05, "mean T² {mean}");
    }
}
