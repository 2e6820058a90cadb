//! Wu & Keogh's triviality test: can a single statistic of a single channel over the
//! feeding window tell an anomaly type from normal executions? The candidates are, per
//! raw signal, its max and min (as recorded and relative to the window's first sample),
//! range, standard deviation, largest step-to-step change, the largest moving standard
//! deviation over 5, 10 and 20 samples, and the largest and mean deviation from the
//! nominal median profile at the same progress (of the fold's training normals).

use super::selection::Table;
use crate::preprocess::resample;
use feedlab_dataset::Execution;
use feedlab_dataset::channels::{N_SIGNALS, SIGNALS};

/// Steps the progress profile is resampled to.
const PROFILE_STEPS: usize = 100;
/// Moving-window lengths of the moving standard deviation, samples.
const MOVING: [usize; 3] = [5, 10, 20];

/// The fold-free part of the candidates: per execution, its feeding window's signals.
pub struct Windows {
    /// Per execution: the window resampled to [`PROFILE_STEPS`] steps by progress, per channel.
    profiles: Vec<Vec<Vec<f64>>>,
    /// Fold-free candidates: names and values per execution.
    names: Vec<String>,
    values: Vec<Vec<f64>>,
}

impl Windows {
    /// Reads the feeding windows of `executions`.
    pub fn new(executions: &[Execution]) -> Self {
        let rows: Vec<Vec<[f64; 17]>> = executions.iter().map(|e| e.feeding_window().map(|s| s.signals).collect()).collect();
        let profiles = executions
            .iter()
            .zip(&rows)
            .map(|(e, r)| {
                let times: Vec<f64> = e.feeding_window().map(|s| s.time_s).collect();
                let values: Vec<Vec<f64>> = r.iter().map(|x| x.to_vec()).collect();
                let res =
                    if values.len() >= 2 { resample(&times, &values, PROFILE_STEPS) } else { vec![vec![f64::NAN; 17]; PROFILE_STEPS] };
                (0..17).map(|c| res.iter().map(|row| row[c]).collect()).collect()
            })
            .collect();
        let mut names = Vec::new();
        for ch in SIGNALS.iter() {
            for stat in ["max", "min", "max_from_start", "min_from_start", "range", "std", "max_abs_diff"] {
                names.push(format!("{stat}({})", ch.name));
            }
            for w in MOVING {
                names.push(format!("max_moving_std_{w}({})", ch.name));
            }
        }
        let values = rows.iter().map(|r| fold_free(r)).collect();
        Windows { profiles, names, values }
    }

    /// The candidates for the fold holding out `held_out`: the fold-free ones and the
    /// deviations from the median profile of the other participants' normal executions.
    pub fn table(&self, executions: &[Execution], held_out: u32) -> Table {
        let normals: Vec<usize> = (0..executions.len())
            .filter(|&i| executions[i].info.participant_id != held_out && !executions[i].label.is_anomalous())
            .collect();
        let median: Vec<Vec<f64>> = (0..17)
            .map(|c| (0..PROFILE_STEPS).map(|k| median(normals.iter().map(|&i| self.profiles[i][c][k]).collect())).collect())
            .collect();
        let mut names = self.names.clone();
        for ch in SIGNALS.iter() {
            names.push(format!("max_dev_from_median({})", ch.name));
            names.push(format!("mean_dev_from_median({})", ch.name));
        }
        let values = (0..executions.len())
            .map(|i| {
                let mut v = self.values[i].clone();
                for (profile, median) in self.profiles[i].iter().zip(&median).take(N_SIGNALS) {
                    let dev: Vec<f64> = profile.iter().zip(median).take(PROFILE_STEPS).map(|(p, m)| (p - m).abs()).collect();
                    v.push(dev.iter().copied().fold(f64::NEG_INFINITY, f64::max));
                    v.push(dev.iter().sum::<f64>() / PROFILE_STEPS as f64);
                }
                v
            })
            .collect();
        Table { names, values }
    }
}

/// The fold-free statistics of one window, in the order of [`Windows::new`]'s names.
fn fold_free(rows: &[[f64; 17]]) -> Vec<f64> {
    let mut out = Vec::with_capacity(17 * 10);
    for c in 0..17 {
        let x: Vec<f64> = rows.iter().map(|r| r[c]).collect();
        if x.is_empty() {
            out.extend([f64::NAN; 10]);
            continue;
        }
        let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = x.iter().copied().fold(f64::INFINITY, f64::min);
        let diff = x.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
        out.extend([max, min, max - x[0], min - x[0], max - min, std(&x), diff]);
        for w in MOVING {
            out.push(x.windows(w.min(x.len())).map(std).fold(0.0, f64::max));
        }
    }
    out
}

fn std(x: &[f64]) -> f64 {
    let n = x.len().max(1) as f64;
    let mean = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}
