//! The Gaussian heads' element-wise arithmetic on the host: a variance from its raw head
//! output (softplus plus the floor), the per-row negative log-likelihood, and their
//! gradients. One definition serves scoring (`host_step`) and training (`gaussian_op`),
//! so the NLL that training minimises is the score that scoring computes, to the bit.
//!
//! The loops use `vector_math`'s branch-free softplus, ln and exp and are compiled per
//! instruction set (`multiversion`): libm's `log1pf`, `expf` and `logf`, a call per value
//! through burn's tensor operations, were 11% of LSTM-VAE training at T 140 (perf).

use super::model::LN_2PI;
use crate::multiversion::multiversion;
use crate::vector_math;

/// The slope of softplus, σ(r), as exp(r − softplus(r)): relative accuracy everywhere,
/// with no 1 − e⁻ʳ cancellation far below zero.
#[inline(always)]
fn softplus_slope(r: f32) -> f32 {
    vector_math::exp(r - vector_math::softplus(r))
}

#[inline(always)]
fn variance_body(raw: &mut [f32], min_variance: f32) {
    for r in raw.iter_mut() {
        *r = vector_math::softplus(*r) + min_variance;
    }
}

multiversion!(
    /// softplus(raw) + min_variance of every value, in place.
    pub(crate) variance => variance_body(raw: &mut [f32], min_variance: f32)
);

#[inline(always)]
fn variance_backward_body(raw: &[f32], d_variance: &mut [f32]) {
    for (g, &r) in d_variance.iter_mut().zip(raw) {
        *g *= softplus_slope(r);
    }
}

multiversion!(
    /// The gradient of [`variance`] with respect to `raw`: `d_variance` (the output's
    /// gradient) is overwritten by it.
    pub(crate) variance_backward => variance_backward_body(raw: &[f32], d_variance: &mut [f32])
);

/// −log N(x; mean, softplus(raw) + min_variance) of every row of `width` channels (`x`,
/// `mean` and `raw` hold the same rows), into `out`, one per row; `raw` is overwritten.
/// Inlined into the host model's step loop, and compiled on its own as [`nll_rows`].
/// Each channel's term is computed in f32, as burn's forward pass does; the terms, a few
/// units each and of both signs, are summed in f64.
#[inline(always)]
pub(crate) fn nll_rows_body(x: &[f32], mean: &[f32], raw: &mut [f32], width: usize, min_variance: f32, out: &mut [f32]) {
    variance_body(raw, min_variance);
    for ((v, x), m) in raw.iter_mut().zip(x).zip(mean) {
        let e = x - m;
        *v = e * e / *v + vector_math::ln(*v);
    }
    for (terms, out) in raw.chunks_exact(width).zip(out) {
        *out = (0.5 * (terms.iter().map(|&t| f64::from(t)).sum::<f64>() + width as f64 * LN_2PI)) as f32;
    }
}

multiversion!(
    /// The NLL of every row (see `nll_rows_body`); `raw` is overwritten.
    pub(crate) nll_rows => nll_rows_body(x: &[f32], mean: &[f32], raw: &mut [f32], width: usize, min_variance: f32, out: &mut [f32])
);

/// Gradients of [`nll_rows`] given each row's output gradient `d_out`: with
/// v = softplus(raw) + min_variance and e = x − mean, d mean = −g·e/v, d x = g·e/v and
/// d raw = g·(1/v − e²/v²)/2 · σ(raw). `d_x` only where a caller wants it.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn nll_rows_backward_body(
    x: &[f32],
    mean: &[f32],
    raw: &[f32],
    width: usize,
    min_variance: f32,
    d_out: &[f32],
    d_mean: &mut [f32],
    d_raw: &mut [f32],
) {
    for (row, &g) in d_out.iter().enumerate() {
        let span = row * width..(row + 1) * width;
        let (x, mean, raw) = (&x[span.clone()], &mean[span.clone()], &raw[span.clone()]);
        let (d_mean, d_raw) = (&mut d_mean[span.clone()], &mut d_raw[span]);
        for c in 0..width {
            let inv = 1.0 / (vector_math::softplus(raw[c]) + min_variance);
            let a = (x[c] - mean[c]) * inv;
            d_mean[c] = -g * a;
            d_raw[c] = g * 0.5 * (inv - a * a) * softplus_slope(raw[c]);
        }
    }
}

multiversion!(nll_rows_backward_into => nll_rows_backward_body(x: &[f32], mean: &[f32], raw: &[f32], width: usize, min_variance: f32, d_out: &[f32], d_mean: &mut [f32], d_raw: &mut [f32]));

/// What [`nll_rows_backward`] returns: the gradients of the mean and the raw variance
/// (the gradient of `x` is the mean's negated).
#[derive(Debug)]
pub(crate) struct NllGrads {
    pub mean: Vec<f32>,
    pub raw: Vec<f32>,
}

/// Gradients of [`nll_rows`] for the output gradient `d_out` (one per row).
pub(crate) fn nll_rows_backward(x: &[f32], mean: &[f32], raw: &[f32], width: usize, min_variance: f32, d_out: &[f32]) -> NllGrads {
    let mut grads = NllGrads { mean: vec![0.0; x.len()], raw: vec![0.0; x.len()] };
    nll_rows_backward_into(x, mean, raw, width, min_variance, d_out, &mut grads.mean, &mut grads.raw);
    grads
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic gradients of the NLL and of the variance equal central differences
    /// in f64 of the same functions, at values across softplus's range (far below zero,
    /// near it, far above).
    #[test]
    fn gradients_equal_finite_differences() {
        let width = 3;
        let x = [0.3f32, -1.2, 2.0, 0.0, 0.5, -0.7];
        let mean = [0.1f32, -0.4, 1.1, 0.2, -0.5, -0.6];
        let raw = [-6.0f32, -0.3, 0.0, 0.8, 3.0, 9.0];
        let min_variance = 1e-3;
        let d_out = [0.7f32, -1.3];
        let nll_f64 = |mean: &[f64], raw: &[f64]| -> f64 {
            (0..x.len())
                .map(|i| {
                    let v = (1.0 + raw[i].exp()).ln() + f64::from(min_variance);
                    let e = f64::from(x[i]) - mean[i];
                    f64::from(d_out[i / width]) * 0.5 * (e * e / v + v.ln())
                })
                .sum()
        };
        let (mean64, raw64): (Vec<f64>, Vec<f64>) = (mean.iter().map(|&v| v.into()).collect(), raw.iter().map(|&v| v.into()).collect());
        let grads = nll_rows_backward(&x, &mean, &raw, width, min_variance, &d_out);
        let h = 1e-6;
        for i in 0..x.len() {
            let bumped = |values: &[f64], by: f64| -> Vec<f64> {
                values.iter().enumerate().map(|(k, &v)| if k == i { v + by } else { v }).collect()
            };
            let d_mean = (nll_f64(&bumped(&mean64, h), &raw64) - nll_f64(&bumped(&mean64, -h), &raw64)) / (2.0 * h);
            let d_raw = (nll_f64(&mean64, &bumped(&raw64, h)) - nll_f64(&mean64, &bumped(&raw64, -h))) / (2.0 * h);
            assert!(
                (f64::from(grads.mean[i]) - d_mean).abs() <= 1e-4 * d_mean.abs().max(1e-3),
                "d mean {i}: {} vs {d_mean}",
                grads.mean[i]
            );
            assert!((f64::from(grads.raw[i]) - d_raw).abs() <= 1e-4 * d_raw.abs().max(1e-3), "d raw {i}: {} vs {d_raw}", grads.raw[i]);
        }
        let mut d_variance = vec![1.0f32; raw.len()];
        variance_backward(&raw, &mut d_variance);
        for (i, (&g, &r)) in d_variance.iter().zip(&raw64).enumerate() {
            let sigma = 1.0 / (1.0 + (-r).exp());
            assert!((f64::from(g) - sigma).abs() <= 1e-6 * sigma, "σ at {i}: {g} vs {sigma}");
        }
    }

    /// The NLL of a row equals the f64 formula (sum of the channels' terms plus
    /// width·ln 2π, halved) within f32 rounding of the terms.
    #[test]
    fn nll_rows_equal_the_formula() {
        let (x, mean, raw) = ([0.5f32, -2.0, 1.5, 0.25], [0.0f32, -1.0, 1.0, 0.0], [0.3f32, -2.0, 4.0, -9.0]);
        let mut scratch = raw;
        let mut out = [0.0f32; 2];
        nll_rows(&x, &mean, &mut scratch, 2, 1e-2, &mut out);
        for (row, &got) in out.iter().enumerate() {
            let want: f64 = (2 * row..2 * row + 2)
                .map(|i| {
                    let v = (1.0 + f64::from(raw[i]).exp()).ln() + 1e-2;
                    let e = f64::from(x[i] - mean[i]);
                    0.5 * (e * e / v + v.ln() + LN_2PI)
                })
                .sum();
            assert!((f64::from(got) - want).abs() <= 1e-5 * want.abs().max(1.0), "row {row}: {got} vs {want}");
        }
    }
}
