//! Per-series normalisation of imported data. Runs of a test rig or a plant each have
//! their own operating point and sensor offsets; scaled once over all training rows,
//! those run-to-run offsets swamp the anomalies. Standardising each series by the
//! statistics of its own file's training rows removes them before any method sees the
//! data — one mechanism for the LSTM-VAE's preprocessing and every baseline, which then
//! scale the standardised channels as they always do.

use feedlab_dataset::series::{Series, TEST_SET, TRAIN_SET};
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
#[derive(Debug, Clone, PartialEq)]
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
        let values = series
            .values
            .iter()
            .map(|row| row.iter().zip(&self.mean).zip(&self.std).map(|((v, m), s)| (v - m) / s).collect())
            .collect();
        Series { values, ..series.clone() }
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
    let train = || series.iter().filter(|s| s.set == TRAIN_SET);
    let mut by_file: BTreeMap<&str, Vec<&Vec<f64>>> = BTreeMap::new();
    for s in train() {
        by_file.entry(s.file.as_str()).or_default().extend(&s.values);
    }
    let own: BTreeMap<&str, Moments> = by_file.iter().filter_map(|(f, rows)| Some((*f, Moments::of(rows.iter().copied(), width)?))).collect();
    let pooled = Moments::of(train().flat_map(|s| s.values.iter()), width);
    let test_files: Vec<&str> = series.iter().filter(|s| s.set == TEST_SET).map(|s| s.file.as_str()).collect();
    let per_series = match mode {
        Normalise::Auto => test_files.iter().all(|f| own.contains_key(f)),
        Normalise::PerSeries => true,
        Normalise::Pooled => false,
    };
    let mut report = NormalisationReport { applied: if per_series { "per-series" } else { "pooled" }.into(), ..NormalisationReport::default() };
    let out = series
        .iter()
        .map(|s| {
            let moments = if per_series { own.get(s.file.as_str()).or(pooled.as_ref()) } else { pooled.as_ref() };
            if per_series && s.set == TEST_SET {
                if own.contains_key(s.file.as_str()) {
                    report.own_statistics += 1;
                } else if !report.pooled_fallback.contains(&s.file) {
                    report.pooled_fallback.push(s.file.clone());
                }
            }
            moments.map_or_else(|| s.clone(), |m| m.apply(s))
        })
        .collect();
    (out, report)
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
    }

    fn auto_std(data: &[Series]) -> f64 {
        let rows: Vec<f64> = data.iter().filter(|s| s.set == TRAIN_SET).flat_map(|s| s.values.iter().map(|r| r[0])).collect();
        let mean = rows.iter().sum::<f64>() / rows.len() as f64;
        (rows.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (rows.len() - 1) as f64).sqrt()
    }
}
