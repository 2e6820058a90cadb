//! The between-participant share of nominal variation: the one-way intra-class
//! correlation ICC(1) of per-execution descriptors of the normal executions, grouped by
//! participant. 0: participants are alike and every execution varies; 1: each
//! participant repeats exactly and only people differ.

use feedlab_dataset::Execution;
use feedlab_dataset::channels::index;
use std::collections::BTreeMap;

/// The descriptors, each a function of one execution's feeding window.
pub const DESCRIPTORS: [&str; 9] = [
    "duration_s",
    "feeding_window_s",
    "hold_at_mouth_s",
    "peak_force_n",
    "closest_spoon_mouth_m",
    "peak_joint1_torque_nm",
    "mean_mouth_x_m",
    "mean_mouth_y_m",
    "mean_mouth_z_m",
];

/// The value of descriptor `name` for `e` (NaN for an empty window).
pub fn descriptor(e: &Execution, name: &str) -> f64 {
    let w: Vec<&feedlab_dataset::Sample> = e.feeding_window().collect();
    let Some(first) = w.first() else { return f64::NAN };
    let max = |f: &dyn Fn(&feedlab_dataset::Sample) -> f64| w.iter().map(|s| f(s)).fold(f64::NEG_INFINITY, f64::max);
    let mean = |c: usize| w.iter().map(|s| s.signals[c]).sum::<f64>() / w.len() as f64;
    let f0 = &first.signals[index::FORCE..index::FORCE + 3];
    match name {
        "duration_s" => e.samples.last().map_or(f64::NAN, |l| l.time_s) - e.samples[0].time_s,
        "feeding_window_s" => w.len() as f64 * SAMPLE_PERIOD_S,
        "hold_at_mouth_s" => {
            let still = w.windows(2).filter(|p| {
                let d2: f64 = (0..3).map(|i| (p[1].signals[index::SPOON + i] - p[0].signals[index::SPOON + i]).powi(2)).sum();
                d2.sqrt() < HOLD_SPEED_M_PER_S * (p[1].time_s - p[0].time_s)
            });
            still.count() as f64 * SAMPLE_PERIOD_S
        }
        "peak_force_n" => max(&|s| (0..3).map(|i| (s.signals[index::FORCE + i] - f0[i]).powi(2)).sum::<f64>().sqrt()),
        "closest_spoon_mouth_m" => {
            -max(&|s| -(0..3).map(|i| (s.signals[index::SPOON + i] - s.signals[index::MOUTH + i]).powi(2)).sum::<f64>().sqrt())
        }
        "peak_joint1_torque_nm" => max(&|s| s.signals[index::TORQUE].abs()),
        "mean_mouth_x_m" => mean(index::MOUTH),
        "mean_mouth_y_m" => mean(index::MOUTH + 1),
        "mean_mouth_z_m" => mean(index::MOUTH + 2),
        _ => f64::NAN,
    }
}

/// The dataset's sample period, s.
const SAMPLE_PERIOD_S: f64 = 1.0 / feedlab_dataset::channels::SAMPLE_RATE_HZ;
/// Below this spoon speed the robot counts as holding the spoon still, m/s (a tenth of
/// the approach's 0.05 m/s).
const HOLD_SPEED_M_PER_S: f64 = 0.005;

/// The between-person coefficient of variation: the spread of the participants' means
/// over their grand mean; `None` with fewer than 2 groups or a grand mean of zero.
pub fn between_cv(values: &[(u32, f64)]) -> Option<f64> {
    let mut groups: BTreeMap<u32, (f64, usize)> = BTreeMap::new();
    for &(p, v) in values.iter().filter(|(_, v)| v.is_finite()) {
        let g = groups.entry(p).or_default();
        g.0 += v;
        g.1 += 1;
    }
    let means: Vec<f64> = groups.values().map(|(sum, n)| sum / *n as f64).collect();
    if means.len() < 2 {
        return None;
    }
    let grand = means.iter().sum::<f64>() / means.len() as f64;
    let var = means.iter().map(|m| (m - grand).powi(2)).sum::<f64>() / (means.len() - 1) as f64;
    (grand.abs() > 0.0).then(|| var.sqrt() / grand.abs())
}

/// ICC(1) of `values` grouped by participant; `None` with fewer than 2 groups or no
/// within-group replication.
pub fn icc1(values: &[(u32, f64)]) -> Option<f64> {
    let mut groups: BTreeMap<u32, Vec<f64>> = BTreeMap::new();
    for &(p, v) in values.iter().filter(|(_, v)| v.is_finite()) {
        groups.entry(p).or_default().push(v);
    }
    let g = groups.len();
    let n: usize = groups.values().map(Vec::len).sum();
    if g < 2 || n <= g {
        return None;
    }
    let grand = groups.values().flatten().sum::<f64>() / n as f64;
    let (mut ssb, mut ssw) = (0.0, 0.0);
    for v in groups.values() {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        ssb += v.len() as f64 * (m - grand).powi(2);
        ssw += v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
    }
    // A descriptor that does not vary (every execution of the ideal simulator lasts the
    // same time) has no share to split; rounding in the means would otherwise make one up.
    let scale = grand.abs().max(1.0) * 1e-9;
    if ssb + ssw <= scale * scale * n as f64 {
        return None;
    }
    let (msb, msw) = (ssb / (g - 1) as f64, ssw / (n - g) as f64);
    let sizes_sq: f64 = groups.values().map(|v| (v.len() * v.len()) as f64).sum();
    let k0 = (n as f64 - sizes_sq / n as f64) / (g - 1) as f64;
    let denominator = msb + (k0 - 1.0) * msw;
    (denominator > 0.0).then(|| (msb - msw) / denominator)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn between_cv_is_the_spread_of_the_group_means() {
        // Group means 1 and 3: grand mean 2, SD of the means √2.
        let v = [(0, 0.5), (0, 1.5), (1, 3.0), (1, 3.0)];
        assert!((between_cv(&v).expect("cv") - 2f64.sqrt() / 2.0).abs() < 1e-12);
        assert_eq!(between_cv(&[(0, 1.0), (0, 2.0)]), None);
    }

    #[test]
    fn icc_is_one_for_pure_group_effects_below_zero_without_them_and_matches_a_hand_computed_case() {
        let pure: Vec<(u32, f64)> = (0..30).map(|i| (i % 3, (i % 3) as f64)).collect();
        assert_eq!(icc1(&pure), Some(1.0));
        // Two groups of two, {1, 3} and {5, 7}, grand mean 4: SSB = 2·2² + 2·2² = 16 over
        // 1 degree of freedom, SSW = 4 × 1² = 4 over 2, so MSB = 16, MSW = 2; k0 = 2 →
        // ICC = (16 − 2) / (16 + 2) = 7/9.
        let v = [(0, 1.0), (0, 3.0), (1, 5.0), (1, 7.0)];
        assert!((icc1(&v).expect("icc") - 7.0 / 9.0).abs() < 1e-12);
        // No group effect: same values in every group → MSB = 0 → negative ICC.
        let none = [(0, 1.0), (0, 3.0), (1, 1.0), (1, 3.0)];
        assert!(icc1(&none).expect("icc") < 0.0);
        // A constant has no ICC, whatever rounding does to its group means.
        let constant: Vec<(u32, f64)> = (0..193).map(|i| (i % 8, 17.65)).collect();
        assert_eq!(icc1(&constant), None);
    }
}
