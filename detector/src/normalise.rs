//! Per-series normalisation of imported data. Runs of a test rig or a plant each have
//! their own operating point and sensor offsets; scaled once over all training rows,
//! those run-to-run offsets swamp the anomalies. Standardising each series by the
//! statistics of its own file's training rows removes them before any method sees the
//! data — one mechanism for the LSTM-VAE's preprocessing and every baseline, which then
//! scale the standardised channels as they always do.
//!
//! [`whiten`] goes one step further for a set of channels: it decorrelates them by the
//! covariance of the same training rows (ZCA whitening, so each channel stays closest to
//! its sensor). Runs whose sensors mix the process with run-specific gains then share
//! one frame in which the process and the sensor noise both have unit variance, and a
//! pooled model of the dynamics no longer has to learn every run's mixing.

use feedlab_dataset::series::{Series, TEST_SET, TRAIN_SET};
use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How series are standardised before a point-wise study.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalise {
    /// Per-series when every test series has training rows of its own file, else pooled.
    #[default]
    Auto,
    /// Each series by its own file's training rows (the pooled ones where it has none).
    PerSeries,
    /// Every series by the statistics of all training rows.
    Pooled,
}

/// What was done, for the report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NormalisationReport {
    /// `per-series` or `pooled`: the mode applied (after `auto` chose).
    pub applied: String,
    /// Test series standardised by their own file's training rows.
    pub own_statistics: usize,
    /// Files of test series that had no training rows of their own, standardised by the
    /// pooled statistics instead (per-series mode only).
    pub pooled_fallback: Vec<String>,
}

/// Mean and standard deviation per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Moments {
    mean: Vec<f64>,
    std: Vec<f64>,
}

impl Moments {
    fn of<'a>(rows: impl Iterator<Item = &'a Vec<f64>> + Clone, width: usize) -> Option<Moments> {
        let n = rows.clone().count();
        if n < 2 {
            return None;
        }
        let mut mean = vec![0.0; width];
        for row in rows.clone() {
            mean.iter_mut().zip(row).for_each(|(m, v)| *m += v / n as f64);
        }
        let mut var = vec![0.0; width];
        for row in rows {
            var.iter_mut().zip(row).zip(&mean).for_each(|((s, v), m)| *s += (v - m).powi(2) / (n - 1) as f64);
        }
        // A channel that never moves in training keeps its units (divided by 1).
        let std = var.into_iter().map(|v| if v.sqrt() > 1e-12 { v.sqrt() } else { 1.0 }).collect();
        Some(Moments { mean, std })
    }

    fn apply(&self, series: &Series) -> Series {
        Series { values: series.values.iter().map(|row| self.row(row)).collect(), ..series.clone() }
    }

    fn row(&self, row: &[f64]) -> Vec<f64> {
        row.iter().zip(&self.mean).zip(&self.std).map(|((v, m), s)| (v - m) / s).collect()
    }
}

/// Standardises `series` (a dataset's training and test series) per `mode`.
///
/// # Examples
/// ```
/// use feedlab_dataset::series::Series;
/// use feedlab_detector::normalise::{Normalise, normalise};
/// let run = |id, set: &str, offset: f64| Series {
///     series_id: id,
///     file: "run-a.csv".into(),
///     set: set.into(),
///     time_s: vec![0.0, 1.0, 2.0],
///     values: vec![vec![offset], vec![offset + 1.0], vec![offset + 2.0]],
///     anomalous: vec![false; 3],
///     change_point: vec![false; 3],
/// };
/// let (out, report) = normalise(&[run(0, "train", 100.0), run(1, "test", 100.0)], Normalise::Auto);
/// assert_eq!(report.applied, "per-series");
/// assert_eq!(out[1].values, vec![vec![-1.0], vec![0.0], vec![1.0]]);
/// ```
pub fn normalise(series: &[Series], mode: Normalise) -> (Vec<Series>, NormalisationReport) {
    let width = series.first().and_then(|s| s.values.first()).map_or(0, Vec::len);
    let statistics = Statistics::fit(series, |rows| Moments::of(rows.iter().copied(), width));
    let per_series = match mode {
        // Per series only when there are test runs and each has its own training rows: a
        // dataset of training series alone says nothing of how later runs begin.
        Normalise::Auto => {
            let mut test = series.iter().filter(|s| s.set == TEST_SET).peekable();
            test.peek().is_some() && test.all(|s| statistics.own.contains_key(s.file.as_str()))
        }
        Normalise::PerSeries => true,
        Normalise::Pooled => false,
    };
    let mut report =
        NormalisationReport { applied: if per_series { "per-series" } else { "pooled" }.into(), ..NormalisationReport::default() };
    for s in series.iter().filter(|s| per_series && s.set == TEST_SET) {
        if statistics.own.contains_key(s.file.as_str()) {
            report.own_statistics += 1;
        } else if !report.pooled_fallback.contains(&s.file) {
            report.pooled_fallback.push(s.file.clone());
        }
    }
    let out = series.iter().map(|s| statistics.of(s, per_series).map_or_else(|| s.clone(), |m| m.apply(s))).collect();
    (out, report)
}

/// Whitens `columns` of `series` (already standardised by [`normalise`], whose `report`
/// says per-series or pooled): each series' columns are centred and multiplied by the
/// inverse square root of their covariance over the same training rows its
/// standardisation used. The other columns are left alone; a direction in which those rows do not vary (an
/// eigenvalue below 1e-9 of the largest) keeps its scale.
///
/// # Examples
/// ```
/// use feedlab_dataset::series::Series;
/// use feedlab_detector::normalise::{Normalise, normalise, whiten};
/// // Two channels that move together in training, with a little noise of their own.
/// let values: Vec<Vec<f64>> = (0..200).map(|i| {
///     let (p, e) = ((i as f64 * 0.3).sin(), 0.01 * ((i * 7919 % 13) as f64 - 6.0));
///     vec![p + e, p - e]
/// }).collect();
/// let run = |id, set: &str, values: Vec<Vec<f64>>| Series {
///     series_id: id, file: "run-a.csv".into(), set: set.into(),
///     time_s: (0..values.len()).map(|i| i as f64).collect(),
///     anomalous: vec![false; values.len()], change_point: vec![false; values.len()], values,
/// };
/// // A test step that breaks the correlation, and one that follows it.
/// let data = [run(0, "train", values), run(1, "test", vec![vec![0.6, 0.2], vec![0.4, 0.4]])];
/// let (standardised, report) = normalise(&data, Normalise::Auto);
/// let white = whiten(&standardised, &[0, 1], &report);
/// let size = |r: &Vec<f64>| r.iter().map(|v| v * v).sum::<f64>();
/// assert!(size(&white[1].values[0]) > 20.0 * size(&white[1].values[1]), "{:?}", white[1].values);
/// ```
pub fn whiten(series: &[Series], columns: &[usize], report: &NormalisationReport) -> Vec<Series> {
    let statistics = Statistics::fit(series, |rows| Whitening::of(rows, columns));
    let per_series = report.applied == "per-series";
    series.iter().map(|s| statistics.of(s, per_series).map_or_else(|| s.clone(), |w| w.apply(s))).collect()
}

/// A transform fitted on each file's own training rows (files too short to fit on have
/// none) and on all of them.
struct Statistics<'a, T> {
    own: BTreeMap<&'a str, T>,
    pooled: Option<T>,
}

impl<'a, T> Statistics<'a, T> {
    fn fit(series: &'a [Series], fit: impl Fn(&[&Vec<f64>]) -> Option<T>) -> Statistics<'a, T> {
        let mut by_file: BTreeMap<&str, Vec<&Vec<f64>>> = BTreeMap::new();
        for s in series.iter().filter(|s| s.set == TRAIN_SET) {
            by_file.entry(s.file.as_str()).or_default().extend(&s.values);
        }
        let own = by_file.iter().filter_map(|(f, rows)| Some((*f, fit(rows)?))).collect();
        // In the series' order, as the pooled sums always were.
        let all: Vec<&Vec<f64>> = series.iter().filter(|s| s.set == TRAIN_SET).flat_map(|s| s.values.iter()).collect();
        Statistics { own, pooled: fit(&all) }
    }

    /// The transform of `s`: per series its file's own (the pooled one where it has
    /// none), else the pooled one.
    fn of(&self, s: &Series, per_series: bool) -> Option<&T> {
        if per_series { self.own.get(s.file.as_str()).or(self.pooled.as_ref()) } else { self.pooled.as_ref() }
    }
}

/// ZCA whitening of some columns: `x[columns] ← W x[columns]`, W = Σ^(-1/2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Whitening {
    columns: Vec<usize>,
    mean: Vec<f64>,
    /// W by rows.
    matrix: Vec<Vec<f64>>,
}

impl Whitening {
    fn of(rows: &[&Vec<f64>], columns: &[usize]) -> Option<Whitening> {
        let (n, d) = (rows.len(), columns.len());
        if n < 2 || d == 0 {
            return None;
        }
        let pick = |r: &Vec<f64>| DMatrix::from_iterator(d, 1, columns.iter().map(|&c| r[c]));
        let mean = rows.iter().fold(DMatrix::zeros(d, 1), |acc, r| acc + pick(r)) / n as f64;
        let covariance = rows.iter().fold(DMatrix::zeros(d, d), |acc, r| {
            let x = pick(r) - &mean;
            acc + &x * x.transpose()
        }) / (n - 1) as f64;
        let eigen = SymmetricEigen::new(covariance);
        let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
        let scale = eigen.eigenvalues.map(|l| if l > 1e-9 * largest { 1.0 / l.sqrt() } else { 1.0 });
        let matrix = &eigen.eigenvectors * DMatrix::from_diagonal(&scale) * eigen.eigenvectors.transpose();
        let matrix = (0..d).map(|i| (0..d).map(|j| matrix[(i, j)]).collect()).collect();
        Some(Whitening { columns: columns.to_vec(), mean: mean.iter().copied().collect(), matrix })
    }

    fn apply(&self, series: &Series) -> Series {
        Series { values: series.values.iter().map(|row| self.row(row)).collect(), ..series.clone() }
    }

    fn row(&self, row: &[f64]) -> Vec<f64> {
        let mut out = row.to_vec();
        for (&c, weights) in self.columns.iter().zip(&self.matrix) {
            out[c] = self.columns.iter().zip(weights).zip(&self.mean).map(|((&k, w), m)| w * (row[k] - m)).sum();
        }
        out
    }
}

/// One run's transform as [`normalise`] and [`whiten`] apply it: standardised by the mean
/// and standard deviation of the run's training rows, then (with whitening) decorrelated
/// by their covariance. Fitted on the rows a study's per-series normalisation used, in
/// the input's channel order, it gives the study's values bit for bit, so a stream can
/// build it from a run's first rows (`feedlab detect --baseline-rows`) or carry a study's
/// pooled one in a checkpoint.
///
/// # Examples
/// ```
/// use feedlab_detector::normalise::RunTransform;
/// let rows: Vec<Vec<f64>> = (0..100).map(|i| vec![10.0 + (i % 7) as f64, -3.0 + (i % 5) as f64]).collect();
/// let run = RunTransform::fit(&rows, true).expect("enough rows");
/// let x = run.apply(&[13.0, -1.0]);
/// assert!(x.iter().all(|v| v.is_finite() && v.abs() < 3.0), "{x:?}");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunTransform {
    moments: Moments,
    whitening: Option<Whitening>,
}

impl RunTransform {
    /// The transform of training `rows` (at least 2, each of the same width), whitened or
    /// not.
    pub fn fit(rows: &[Vec<f64>], whiten: bool) -> Option<RunTransform> {
        let width = rows.first().map_or(0, Vec::len);
        let moments = Moments::of(rows.iter(), width)?;
        let whitening = if whiten {
            let standardised: Vec<Vec<f64>> = rows.iter().map(|r| moments.row(r)).collect();
            let columns: Vec<usize> = (0..width).collect();
            Some(Whitening::of(&standardised.iter().collect::<Vec<_>>(), &columns)?)
        } else {
            None
        };
        Some(RunTransform { moments, whitening })
    }

    /// Channels it transforms.
    pub fn width(&self) -> usize {
        self.moments.mean.len()
    }

    /// One row transformed.
    pub fn apply(&self, row: &[f64]) -> Vec<f64> {
        let standardised = self.moments.row(row);
        match &self.whitening {
            Some(w) => w.row(&standardised),
            None => standardised,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(id: u32, file: &str, set: &str, values: Vec<f64>) -> Series {
        let n = values.len();
        Series {
            series_id: id,
            file: file.into(),
            set: set.into(),
            time_s: (0..n).map(|i| i as f64).collect(),
            values: values.into_iter().map(|v| vec![v, 2.0 * v]).collect(),
            anomalous: vec![false; n],
            change_point: vec![false; n],
        }
    }

    #[test]
    fn each_run_is_centred_on_its_own_training_rows_and_a_run_without_any_falls_back() {
        let data = vec![
            series(0, "a", TRAIN_SET, vec![10.0, 11.0, 12.0]),
            series(1, "b", TRAIN_SET, vec![-5.0, -4.0, -3.0]),
            series(2, "a", TEST_SET, vec![11.0, 11.0]),
            series(3, "b", TEST_SET, vec![-4.0, -2.0]),
            series(4, "c", TEST_SET, vec![0.0]),
        ];
        let (auto, report) = normalise(&data, Normalise::Auto);
        assert_eq!(report.applied, "pooled", "file c has no training rows: auto pools");
        let gap = auto[2].values[0][0] - auto[3].values[0][0];
        assert!((gap - 15.0 / auto_std(&data)).abs() < 1e-12, "pooled keeps the offsets: {gap}");
        let (per, report) = normalise(&data, Normalise::PerSeries);
        assert_eq!((report.own_statistics, report.pooled_fallback.clone()), (2, vec!["c".to_string()]));
        assert_eq!(per[2].values[0], vec![0.0, 0.0], "a's test row at a's training mean");
        assert_eq!(per[3].values[1], vec![2.0, 2.0], "b's spike in b's standard deviations");
        assert_eq!(per[2].anomalous, data[2].anomalous, "labels and times are kept");
        let (_, report) = normalise(&data[..2], Normalise::Auto);
        assert_eq!(report.applied, "pooled", "training series alone: no run is known to begin with its own");
    }

    #[test]
    fn whitening_gives_each_runs_training_rows_unit_covariance_and_leaves_other_columns() {
        // Two runs mixing one process into channels 0 and 1 with their own gains; channel 2
        // is not whitened.
        let run = |id, file: &str, set: &str, gain: f64, rows: usize| {
            let mut s = series(id, file, set, vec![0.0; rows]);
            s.values = (0..rows)
                .map(|i| {
                    let (p, e) = ((i as f64 * 0.37).sin(), ((i * 7919 % 17) as f64 - 8.0) * 0.01);
                    vec![p + e, gain * p - e, i as f64]
                })
                .collect();
            s
        };
        let data = vec![
            run(0, "a", TRAIN_SET, 1.0, 300),
            run(1, "b", TRAIN_SET, -0.5, 300),
            run(2, "a", TEST_SET, 1.0, 10),
            run(3, "b", TEST_SET, -0.5, 10),
        ];
        let (standardised, report) = normalise(&data, Normalise::Auto);
        let white = whiten(&standardised, &[0, 1], &report);
        for s in white.iter().filter(|s| s.set == TRAIN_SET) {
            let n = s.values.len() as f64;
            let mean = |c: usize| s.values.iter().map(|r| r[c]).sum::<f64>() / n;
            let cov = |a: usize, b: usize| s.values.iter().map(|r| (r[a] - mean(a)) * (r[b] - mean(b))).sum::<f64>() / (n - 1.0);
            assert!(mean(0).abs() < 1e-9 && mean(1).abs() < 1e-9, "centred");
            for (a, b, want) in [(0, 0, 1.0), (1, 1, 1.0), (0, 1, 0.0)] {
                assert!((cov(a, b) - want).abs() < 1e-9, "file {}: cov({a}, {b}) = {}", s.file, cov(a, b));
            }
            assert_eq!(
                s.values.iter().map(|r| r[2]).collect::<Vec<_>>(),
                standardised[s.series_id as usize].values.iter().map(|r| r[2]).collect::<Vec<_>>(),
                "channel 2 kept"
            );
        }
        // Pooled: the two runs' different mixing no longer whitens either exactly.
        let (pooled, report) = normalise(&data, Normalise::Pooled);
        let white = whiten(&pooled, &[0, 1], &report);
        let corr = white[0].values.iter().map(|r| r[0] * r[1]).sum::<f64>() / 299.0;
        assert!(corr.abs() > 0.1, "run a alone is not decorrelated by the pooled covariance: {corr}");
    }

    #[test]
    fn a_direction_without_training_variance_keeps_its_scale() {
        let data = vec![series(0, "a", TRAIN_SET, vec![1.0, 2.0, 3.0, 4.0]), series(1, "a", TEST_SET, vec![5.0])];
        // Channel 1 is twice channel 0: their difference never varies.
        let (standardised, report) = normalise(&data, Normalise::Auto);
        let white = whiten(&standardised, &[0, 1], &report);
        assert!(white.iter().flat_map(|s| s.values.iter().flatten()).all(|v| v.is_finite() && v.abs() < 10.0), "{white:?}");
    }

    fn auto_std(data: &[Series]) -> f64 {
        let rows: Vec<f64> = data.iter().filter(|s| s.set == TRAIN_SET).flat_map(|s| s.values.iter().map(|r| r[0])).collect();
        let mean = rows.iter().sum::<f64>() / rows.len() as f64;
        (rows.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (rows.len() - 1) as f64).sqrt()
    }
}
