//! The LSTM's nonlinearities as one rational function, branch-free so that the gate
//! loops vectorise.
//!
//! `tanh(x) ≈ x·P(x²)/Q(x²)` on |x| ≤ 9 (P of degree 6, Q of degree 3 in x², fitted by
//! iterated weighted least squares on the relative error; f64 fit error 1.4e-8), and
//! ±1 beyond, where f32's tanh is 1 within half an ulp. Evaluated in f32 the absolute
//! error is at most [`TANH_MAX_ERROR`] over all finite inputs (tested on a dense grid);
//! the result never leaves [-1, 1]. The sigmoid is `(1 + tanh(x/2))/2`, so its error is
//! half of that.
//!
//! Only IEEE divisions, min/max and explicit fused multiply-adds (`mul_add`, correctly
//! rounded in hardware or software alike) are used, so every instruction set gives the
//! same bits. The polynomials in fused multiply-adds took batch scoring at T 200 from
//! 6.7–6.9 to 6.2–6.3 ms per batch on one thread (`examples/lstm_scoring`, alternating);
//! the kernel's `multiversion` builds have FMA, a CPU without it calls libm's `fmaf`.

/// The largest absolute error of [`tanh`] against the exact tanh.
pub const TANH_MAX_ERROR: f32 = 4.0e-7;

const CLAMP: f32 = 9.0;
const P: [f32; 7] = [1.0, 0.131_032_93, 0.003_125_398_5, 1.137_527_2e-5, -2.109_755_5e-8, 5.682_66e-11, -9.484_029e-14];
const Q: [f32; 4] = [1.0, 0.464_366_25, 0.024_580_845, 0.000_257_718_6];

/// tanh within [`TANH_MAX_ERROR`].
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let x = x.clamp(-CLAMP, CLAMP);
    let u = x * x;
    let p = P[6].mul_add(u, P[5]).mul_add(u, P[4]).mul_add(u, P[3]).mul_add(u, P[2]).mul_add(u, P[1]).mul_add(u, P[0]);
    let q = Q[3].mul_add(u, Q[2]).mul_add(u, Q[1]).mul_add(u, Q[0]);
    (x * p / q).clamp(-1.0, 1.0)
}

/// The logistic sigmoid through [`tanh`].
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    0.5 + 0.5 * tanh(0.5 * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> impl Iterator<Item = f32> {
        let dense = (-2_000_000..=2_000_000).map(|k| k as f32 * 6.0e-6);
        let wide = (-200_000..=200_000).map(|k| k as f32 * 1.0e-4);
        let tiny = (0..2000).flat_map(|k| {
            let x = 10f32.powf(-30.0 + k as f32 * 0.015);
            [x, -x]
        });
        dense.chain(wide).chain(tiny).chain([0.0, -0.0, f32::MAX, f32::MIN, 1e30, -1e30, f32::INFINITY, f32::NEG_INFINITY])
    }

    #[test]
    fn tanh_is_within_its_stated_error_everywhere() {
        let mut worst = (0.0f64, 0.0f32);
        for x in grid() {
            let err = (tanh(x) as f64 - (x as f64).tanh()).abs();
            if err > worst.0 {
                worst = (err, x);
            }
            assert!((-1.0..=1.0).contains(&tanh(x)), "tanh({x}) = {} leaves [-1, 1]", tanh(x));
        }
        assert!(worst.0 <= TANH_MAX_ERROR as f64, "error {} at x = {}", worst.0, worst.1);
    }

    #[test]
    fn tanh_is_odd_and_keeps_small_values_relative() {
        for x in grid().filter(|x| x.is_finite()) {
            assert_eq!(tanh(-x), -tanh(x), "x = {x}");
        }
        for x in [1e-20f32, 1e-8, 1e-4] {
            assert!(((tanh(x) - x) / x).abs() < 1e-6, "x = {x}: {}", tanh(x));
        }
    }

    #[test]
    fn sigmoid_matches_the_logistic_function() {
        for x in grid().filter(|x| x.abs() < 100.0) {
            let exact = 1.0 / (1.0 + (-(x as f64)).exp());
            assert!((sigmoid(x) as f64 - exact).abs() <= 0.5 * TANH_MAX_ERROR as f64 + 6e-8, "x = {x}");
        }
    }
}
