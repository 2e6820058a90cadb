//! The study's 4 hand-engineered features, computed from the raw signals of the
//! feeding window (Park et al. 2018; offsets from the window's first 4 samples).

use crate::channels::{N_FEATURES, N_SIGNALS, index};

/// Samples whose mean is the offset removed from a feature.
const OFFSET_SAMPLES: usize = 4;

/// Computes the 4 features for each sample of a feeding window.
///
/// `times_s` and `signals` are the window's samples in order. Returns one feature
/// vector per sample: sound energy, 1st joint torque minus its first-4 mean, the
/// accumulated force (trapezoidal integral of |force - first-4 mean| in N s), and
/// the spoon-mouth distance minus its first-4 mean.
///
/// # Examples
/// ```
/// use feedlab_dataset::features::compute;
/// let times = [0.0, 0.05, 0.10, 0.15, 0.20];
/// let mut signals = vec![[0.0; 17]; 5];
/// signals[4][1] = 2.0; // a 2 N force step on x at the last sample
/// let f = compute(&times, &signals);
/// assert!((f[4][2] - 0.05).abs() < 1e-12); // half of 2 N over 0.05 s
/// ```
pub fn compute(times_s: &[f64], signals: &[[f64; N_SIGNALS]]) -> Vec<[f64; N_FEATURES]> {
    let n = signals.len().min(times_s.len());
    if n == 0 {
        return Vec::new();
    }
    let k = OFFSET_SAMPLES.min(n) as f64;
    let head = &signals[..OFFSET_SAMPLES.min(n)];
    let torque0 = head.iter().map(|s| s[index::TORQUE]).sum::<f64>() / k;
    let mut force0 = [0.0; 3];
    for s in head {
        for (f0, v) in force0.iter_mut().zip(&s[index::FORCE..index::FORCE + 3]) {
            *f0 += v / k;
        }
    }
    let distance = |s: &[f64; N_SIGNALS]| (0..3).map(|i| (s[index::MOUTH + i] - s[index::SPOON + i]).powi(2)).sum::<f64>().sqrt();
    let distance0 = head.iter().map(distance).sum::<f64>() / k;
    let force_dev = |s: &[f64; N_SIGNALS]| (0..3).map(|i| (s[index::FORCE + i] - force0[i]).powi(2)).sum::<f64>().sqrt();

    let mut out = Vec::with_capacity(n);
    let mut accumulated = 0.0;
    for i in 0..n {
        if i > 0 {
            let dt = times_s[i] - times_s[i - 1];
            accumulated += 0.5 * (force_dev(&signals[i]) + force_dev(&signals[i - 1])) * dt;
        }
        let s = &signals[i];
        out.push([s[index::SOUND], s[index::TORQUE] - torque0, accumulated, distance(s) - distance0]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_come_from_the_first_four_samples() {
        let times: Vec<f64> = (0..6).map(|i| i as f64 * 0.05).collect();
        let mut signals = vec![[0.0; N_SIGNALS]; 6];
        for (i, s) in signals.iter_mut().enumerate() {
            s[index::TORQUE] = 1.0 + i as f64;
            s[index::MOUTH] = 0.3;
        }
        let f = compute(&times, &signals);
        // torque mean of the first 4 = 2.5
        assert!((f[0][1] + 1.5).abs() < 1e-12);
        assert!((f[5][1] - 3.5).abs() < 1e-12);
        // constant distance: zero after offset removal; constant force: nothing accumulates
        assert!(f.iter().all(|v| v[3].abs() < 1e-12 && v[2].abs() < 1e-12));
    }

    #[test]
    fn empty_window_gives_no_features() {
        assert!(compute(&[], &[]).is_empty());
    }
}
