//! Uneven sampling made even: signals interpolated linearly, labels held from the last
//! sample at or before each grid time, change points moved to the next grid time.

/// Parsed rows of one file (or one part of it), in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct Rows {
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// One row of channel values per sample.
    pub values: Vec<Vec<f64>>,
    /// Per-sample anomaly label.
    pub anomalous: Vec<bool>,
    /// Per-sample change-point flag.
    pub change_point: Vec<bool>,
}

/// Relative deviation of an interval from the nominal one that still counts as even.
pub const EVEN_TOLERANCE: f64 = 0.01;

/// Whether every interval of `time_s` is within [`EVEN_TOLERANCE`] of `1 / rate_hz`.
pub fn is_even(time_s: &[f64], rate_hz: f64) -> bool {
    let dt = 1.0 / rate_hz;
    time_s.windows(2).all(|w| ((w[1] - w[0]) - dt).abs() <= EVEN_TOLERANCE * dt)
}

/// The median interval of `time_s` as a rate, Hz, rounded to a microhertz so that
/// decimal timestamps give round rates (`None` for fewer than 2 samples).
pub fn median_rate_hz(time_s: &[f64]) -> Option<f64> {
    let mut dts: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    if dts.is_empty() {
        return None;
    }
    dts.sort_by(f64::total_cmp);
    Some((1e6 / dts[dts.len() / 2]).round() / 1e6)
}

/// `rows` on the grid `t0 + k / rate_hz` up to the last sample.
///
/// # Examples
/// ```
/// use feedlab_dataset::import::resample::{Rows, resample};
/// let rows = Rows {
///     time_s: vec![0.0, 0.25, 1.25],
///     values: vec![vec![0.0], vec![1.0], vec![5.0]],
///     anomalous: vec![false, true, false],
///     change_point: vec![false, true, false],
/// };
/// let even = resample(&rows, 2.0);
/// assert_eq!(even.time_s, vec![0.0, 0.5, 1.0]);
/// assert_eq!(even.values, vec![vec![0.0], vec![2.0], vec![4.0]]);
/// assert_eq!(even.anomalous, vec![false, true, true]);
/// assert_eq!(even.change_point, vec![false, true, false]);
/// ```
pub fn resample(rows: &Rows, rate_hz: f64) -> Rows {
    let n = rows.time_s.len();
    let t0 = rows.time_s[0];
    let t_end = rows.time_s[n - 1];
    let dt = 1.0 / rate_hz;
    let steps = ((t_end - t0) / dt + 1e-9).floor() as usize + 1;
    let mut out = Rows {
        time_s: Vec::with_capacity(steps),
        values: Vec::with_capacity(steps),
        anomalous: Vec::new(),
        change_point: vec![false; steps],
    };
    let mut j = 0;
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        while j + 1 < n && rows.time_s[j + 1] <= t {
            j += 1;
        }
        let value = if j + 1 < n {
            let (ta, tb) = (rows.time_s[j], rows.time_s[j + 1]);
            let w = (t - ta) / (tb - ta);
            rows.values[j].iter().zip(&rows.values[j + 1]).map(|(a, b)| a + (b - a) * w).collect()
        } else {
            rows.values[j].clone()
        };
        out.time_s.push(t);
        out.values.push(value);
        out.anomalous.push(rows.anomalous[j]);
    }
    for i in (0..n).filter(|&i| rows.change_point[i]) {
        let k = ((rows.time_s[i] - t0) / dt - 1e-9).ceil().max(0.0) as usize;
        if let Some(flag) = out.change_point.get_mut(k.min(steps - 1)) {
            *flag = true;
        }
    }
    out
}
