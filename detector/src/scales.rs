//! Point-wise margins at several time scales, combined into one.
//!
//! A one-step margin finds a short spike but not a small sustained shift, whose steps are
//! each within the noise; a causal moving mean over many steps finds the shift but
//! washes out the spike. So a point-wise study scores each margin series at several
//! scales (the steps of a causal moving mean, [`crate::pointwise::smooth`]), puts each in
//! common units — 0 at its held-out median, 1 at its held-out `threshold_quantile` — and
//! takes the largest. c is then chosen on the combined held-out margins, so the promise
//! is for the combination, not per scale. It is the idea of a Shewhart chart run with a
//! moving-average chart (an alarm if either fires), calibrated jointly.

use serde::{Deserialize, Serialize};

use crate::pointwise::quantile;

/// The scales used when a study names none: 1, 4, 16, … steps, up to a quarter of a
/// chunk (so a held-out chunk, whose moving means restart with it, has three quarters of
/// its steps at the full length).
///
/// # Examples
/// ```
/// use feedlab_detector::scales::default_scales;
/// assert_eq!(default_scales(64), vec![1, 4, 16]);
/// assert_eq!(default_scales(50), vec![1, 4]);
/// assert_eq!(default_scales(8), vec![1]);
/// ```
pub fn default_scales(chunk_steps: usize) -> Vec<usize> {
    std::iter::successors(Some(1usize), |s| Some(s * 4)).take_while(|&s| s == 1 || s <= chunk_steps / 4).collect()
}

/// Whether `steps` are valid scales of chunks of `chunk_steps`: at least one, increasing,
/// each from 1 to the chunk length; otherwise what is wrong.
pub fn check_steps(steps: &[usize], chunk_steps: usize) -> Result<(), String> {
    if steps.is_empty() || steps.iter().any(|&k| k == 0 || k > chunk_steps) || steps.windows(2).any(|w| w[0] >= w[1]) {
        return Err(format!("must be increasing steps from 1 to the chunk length {chunk_steps}, at least one, got {steps:?}"));
    }
    Ok(())
}

/// One scale of a margin: the length of its causal moving mean, and the affine map
/// that puts it in common units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scale {
    /// Steps of the causal moving mean (1: the margin as scored).
    pub steps: usize,
    /// Held-out median of the smoothed margin (subtracted).
    pub centre: f64,
    /// Held-out `threshold_quantile` less the median (divided by).
    pub spread: f64,
}

impl Scale {
    /// A margin at this scale in common units.
    pub fn apply(&self, margin: f64) -> f64 {
        (margin - self.centre) / self.spread
    }
}

/// Fits each scale's map on its held-out margins (`normal[i]` for `steps[i]`). A single
/// scale keeps the detector's own units (centre 0, spread 1), so its c reads as before;
/// a spread that is not positive (a constant held-out margin) is taken as 1.
pub fn fit(steps: &[usize], normal: &[Vec<f64>], threshold_quantile: f64) -> Vec<Scale> {
    if steps.len() == 1 {
        return vec![Scale { steps: steps[0], centre: 0.0, spread: 1.0 }];
    }
    steps
        .iter()
        .zip(normal)
        .map(|(&steps, normal)| {
            let centre = quantile(normal, 0.5);
            let spread = quantile(normal, threshold_quantile) - centre;
            let ok = centre.is_finite() && spread.is_finite() && spread > 0.0;
            Scale { steps, centre: if ok { centre } else { 0.0 }, spread: if ok { spread } else { 1.0 } }
        })
        .collect()
}

/// The combined margin of one step from its margin at each scale: the largest in common
/// units, NaN only when every scale's is.
pub fn combine(scales: &[Scale], per_scale: impl IntoIterator<Item = f64>) -> f64 {
    scales.iter().zip(per_scale).map(|(s, m)| s.apply(m)).filter(|m| !m.is_nan()).fold(f64::NAN, f64::max)
}

/// Combines pools of margins: `per_scale[i][t]` is margin `t` at scale `i`.
pub fn combine_pool(scales: &[Scale], per_scale: &[Vec<f64>]) -> Vec<f64> {
    let n = per_scale.first().map_or(0, Vec::len);
    (0..n).map(|t| combine(scales, per_scale.iter().map(|s| s[t]))).collect()
}

/// Combines whole margin series: `per_scale[i][j]` is series `j` at scale `i`.
pub fn combine_series(scales: &[Scale], per_scale: &[Vec<Vec<f64>>]) -> Vec<Vec<f64>> {
    let Some(first) = per_scale.first() else { return Vec::new() };
    (0..first.len()).map(|j| (0..first[j].len()).map(|t| combine(scales, per_scale.iter().map(|s| s[j][t]))).collect()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_scale_keeps_its_units_and_several_meet_at_the_quantile() {
        let normal: Vec<f64> = (0..101).map(f64::from).collect();
        let one = fit(&[4], std::slice::from_ref(&normal), 0.99);
        assert_eq!(one, vec![Scale { steps: 4, centre: 0.0, spread: 1.0 }]);
        assert_eq!(combine(&one, [7.5]), 7.5);
        let wide: Vec<f64> = normal.iter().map(|v| 10.0 * v - 3.0).collect();
        let two = fit(&[1, 16], &[normal.clone(), wide.clone()], 0.99);
        // Each scale's own quantile maps to 1 and its median to 0.
        assert!((two[0].apply(quantile(&normal, 0.99)) - 1.0).abs() < 1e-12);
        assert!((two[1].apply(quantile(&wide, 0.99)) - 1.0).abs() < 1e-12);
        assert!(two[1].apply(quantile(&wide, 0.5)).abs() < 1e-12);
        // The larger in common units wins.
        assert_eq!(combine(&two, [50.0, 997.0]), two[1].apply(997.0));
        assert_eq!(combine(&two, [99.0, 0.0]), two[0].apply(99.0));
    }

    #[test]
    fn nan_is_skipped_unless_every_scale_is_nan_and_a_flat_pool_gets_unit_spread() {
        let flat = vec![2.0; 10];
        let scales = fit(&[1, 4], &[flat.clone(), vec![0.0, 1.0, 2.0, 3.0]], 0.9);
        assert_eq!((scales[0].centre, scales[0].spread), (0.0, 1.0));
        assert_eq!(combine(&scales, [f64::NAN, 3.0]), scales[1].apply(3.0));
        assert!(combine(&scales, [f64::NAN, f64::NAN]).is_nan());
        let series = combine_series(&scales, &[vec![vec![1.0, f64::NAN]], vec![vec![0.0, 2.0]]]);
        assert_eq!(series, vec![vec![combine(&scales, [1.0, 0.0]), scales[1].apply(2.0)]]);
        assert_eq!(combine_pool(&scales, &[vec![1.0, f64::NAN], vec![0.0, 2.0]]), series[0]);
    }

    /// Noise margins with a lasting shift of 0.8 σ and a one-step spike of 6 σ: one
    /// scale misses most of the shift, the default scales find several times as much of
    /// it (measured: 0.075 against 0.44 of its 200 steps; the 16-step mean needs some
    /// steps to rise) and still the spike, each at a c chosen on held-out noise alone.
    #[test]
    fn several_scales_find_a_small_lasting_shift_and_keep_a_spike() {
        use crate::pointwise::smooth;
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut noise = |n: usize| -> Vec<f64> { (0..n).map(|_| StandardNormal.sample(&mut rng)).collect() };
        // Held out: 60 chunks of 64 normal steps, smoothed chunk by chunk as a study does.
        let held_out: Vec<Vec<f64>> = (0..60).map(|_| noise(64)).collect();
        let mut test = noise(1200);
        test[300..500].iter_mut().for_each(|m| *m += 0.8);
        test[900] += 6.0;
        let detect = |steps: &[usize]| {
            let normal: Vec<Vec<f64>> = steps.iter().map(|&k| held_out.iter().flat_map(|m| smooth(m, k)).collect()).collect();
            let maps = fit(steps, &normal, 0.99);
            let c = quantile(&combine_pool(&maps, &normal), 0.99);
            let per_scale: Vec<Vec<Vec<f64>>> = steps.iter().map(|&k| vec![smooth(&test, k)]).collect();
            let alarms: Vec<bool> = combine_series(&maps, &per_scale)[0].iter().map(|&m| m > c).collect();
            let shift = alarms[300..500].iter().filter(|&&a| a).count() as f64 / 200.0;
            let quiet = alarms[..300].iter().chain(&alarms[600..900]).filter(|&&a| a).count() as f64 / 600.0;
            (shift, alarms[900], quiet)
        };
        let (one, several) = (detect(&[1]), detect(&default_scales(64)));
        assert!(
            one.0 < 0.2 && several.0 > 0.3 && several.0 > 3.0 * one.0,
            "share of the shift found: one scale {}, several {}",
            one.0,
            several.0
        );
        assert!(one.1 && several.1, "the spike is found either way");
        assert!(several.2 < 0.03, "quiet steps stay near the 1% promised: {}", several.2);
    }

    #[test]
    fn default_scales_grow_by_four_up_to_a_quarter_chunk() {
        assert_eq!(default_scales(4), vec![1]);
        assert_eq!(default_scales(16), vec![1, 4]);
        assert_eq!(default_scales(256), vec![1, 4, 16, 64]);
    }
}
