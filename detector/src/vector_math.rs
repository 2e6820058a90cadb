//! The logarithm, the exponential and softplus of f32s, and the exponential of f64s
//! ([`exp_f64`], for the SVR threshold), branch-free so that a loop over
//! a slice vectorises (libm's `logf`, `expf` and `log1pf` are a call per value: a fifth
//! of batch scoring before these).
//!
//! Cephes' single-precision methods. [`ln`]: x = m·2ᵉ with m in [√½, √2), ln x =
//! e·ln 2 + t − t²/2 + t³·P(t) for t = m − 1; [`exp`]: x = n·ln 2 + r with |r| ≤ ln 2 / 2,
//! eˣ = 2ⁿ·(1 + r + r²·Q(r)); ln 2 split in two parts so that n·ln 2 subtracts without
//! rounding error. [`softplus`] is max(x, 0) + log1p(e^−|x|), with log1p(t) =
//! ln(u) − ((u − 1) − t)/u for u = 1 + t, which restores what the rounding of u lost.
//! Their errors (relative, or absolute where the value is below 0.5 in magnitude) are
//! stated as constants in the tests and checked on dense grids; only IEEE arithmetic
//! and comparisons are used, so every instruction set gives the same bits.

const SQRT_HALF: f32 = std::f32::consts::FRAC_1_SQRT_2;
const LN_2_HIGH: f32 = 0.693_359_4;
const LN_2_LOW: f32 = -2.121_944_4e-4;
const LN_P: [f32; 9] = [
    7.037_683_6e-2,
    -1.151_461e-1,
    1.167_699_9e-1,
    -1.242_014_1e-1,
    1.424_932_3e-1,
    -1.666_805_8e-1,
    2.000_071_5e-1,
    -2.499_999_4e-1,
    3.333_333e-1,
];
const EXP_Q: [f32; 6] = [1.987_569_1e-4, 1.398_2e-3, 8.333_452e-3, 4.166_579_6e-2, 1.666_666_5e-1, 0.5];

/// ln x for a positive normal x (zero, subnormals, infinities and NaN give no meaningful
/// result).
#[inline(always)]
pub fn ln(x: f32) -> f32 {
    let bits = x.to_bits();
    // x = m·2^e with m in [0.5, 1).
    let e = ((bits >> 23) as i32 - 126) as f32;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f00_0000);
    let below = m < SQRT_HALF;
    let e = if below { e - 1.0 } else { e };
    let t = if below { m + m - 1.0 } else { m - 1.0 };
    let z = t * t;
    let p = LN_P[1..].iter().fold(LN_P[0], |y, &c| y * t + c);
    let y = p * t * z + LN_2_LOW * e - 0.5 * z;
    t + y + LN_2_HIGH * e
}

/// eˣ for x in [−87, 88] (beyond, x is clamped there: about 1.6e-38 and 1.7e38).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    // Rounded to the nearest integer by adding and taking away 1.5·2²³ (|x·log₂e| is far
    // below 2²²): IEEE adds that vectorise, where `round` is a libm call without SSE4.1.
    const ROUND: f32 = 12_582_912.0;
    let n = (x * std::f32::consts::LOG2_E + ROUND) - ROUND;
    let r = x - n * LN_2_HIGH - n * LN_2_LOW;
    let q = EXP_Q[1..].iter().fold(EXP_Q[0], |y, &c| y * r + c);
    let y = q * r * r + r + 1.0;
    // 2ⁿ for n in [−126, 127]: a normal number's exponent bits.
    y * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// 1/k! for k = 13 down to 0: [`exp_f64`]'s Taylor polynomial, whose first omitted term
/// is below 4e-18 on |r| ≤ ln 2 / 2.
const EXP_F64_TAYLOR: [f64; 14] = [
    1.605_904_383_682_161_3e-10,
    2.087_675_698_786_81e-9,
    2.505_210_838_544_172e-8,
    2.755_731_922_398_589e-7,
    2.755_731_922_398_589_3e-6,
    2.480_158_730_158_73e-5,
    1.984_126_984_126_984e-4,
    1.388_888_888_888_889e-3,
    8.333_333_333_333_333e-3,
    4.166_666_666_666_666_4e-2,
    1.666_666_666_666_666_6e-1,
    0.5,
    1.0,
    1.0,
];

/// eˣ in f64 for any x (below −745 it is 0, above 709.8 infinity, as in libm), within
/// 2 ulps of libm's `exp` (tested), branch-free with explicit fused multiply-adds, so a
/// loop over a slice vectorises and every instruction set gives the same bits (libm's
/// bits depend on the C library's version).
///
/// x = n·ln 2 + r with |r| ≤ ln 2 / 2 (fdlibm's split of ln 2: n·ln2_high is exact),
/// eʳ by Taylor's polynomial to r¹³, and 2ⁿ applied as two factors 2^⌊n/2⌋·2^⌈n/2⌉ so
/// that subnormal results come out right.
#[inline(always)]
pub fn exp_f64(x: f64) -> f64 {
    const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5·2⁵²
    const LN_2_HIGH: f64 = 6.931_471_803_691_238e-1;
    const LN_2_LOW: f64 = 1.908_214_929_270_587_7e-10;
    let x = x.clamp(-746.0, 710.0);
    // n = round(x·log₂e), as a float and, from the same sum's low bits, as an integer
    // (an f64-to-integer conversion does not vectorise without AVX-512).
    let t = x * std::f64::consts::LOG2_E + ROUND;
    let n = t - ROUND;
    let n_biased = (t.to_bits().wrapping_sub(ROUND.to_bits()) as i64 + 2048) as u64;
    let r = (-n).mul_add(LN_2_HIGH, x);
    let r = (-n).mul_add(LN_2_LOW, r);
    let p = EXP_F64_TAYLOR[1..].iter().fold(EXP_F64_TAYLOR[0], |y, &c| y.mul_add(r, c));
    // n + 2048 in [971, 3073]; its halves ⌊n/2⌋ + 1024 and ⌈n/2⌉ + 1024, in [485, 1537],
    // are a normal number's exponent field plus one.
    let half = n_biased >> 1;
    let pow2 = |biased: u64| f64::from_bits((biased - 1) << 52);
    p * pow2(half) * pow2(n_biased - half)
}

/// ln(1 + eˣ).
#[inline(always)]
pub fn softplus(x: f32) -> f32 {
    let t = exp(-x.abs());
    let u = 1.0 + t;
    x.max(0.0) + (ln(u) - ((u - 1.0) - t) / u)
}

#[cfg(test)]
mod tests {
    use super::*;

    // The stated bounds; the largest errors measured on these grids were 7.9e-8 (ln),
    // 7.9e-8 (exp) and 1.5e-7 (softplus).
    const LN_MAX_ERROR: f64 = 1.5e-7;
    const EXP_MAX_ERROR: f64 = 1.5e-7;
    const SOFTPLUS_MAX_ERROR: f64 = 2.5e-7;

    /// Relative error, or absolute where the exact value is below 0.5 in magnitude.
    fn error(got: f32, exact: f64) -> f64 {
        let e = (f64::from(got) - exact).abs();
        if exact.abs() < 0.5 { e } else { e / exact.abs() }
    }

    /// The worst error of `f` against `exact` over `xs`, and where.
    fn worst(xs: impl Iterator<Item = f32>, f: impl Fn(f32) -> f32, exact: impl Fn(f64) -> f64) -> (f64, f32) {
        xs.map(|x| (error(f(x), exact(f64::from(x))), x)).fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
    }

    /// Every 97th f32 bit pattern from 1e-30 to 1e30 (about 16 million values) and the
    /// values around 1.
    fn positive() -> impl Iterator<Item = f32> {
        let (lo, hi) = (1e-30f32.to_bits(), 1e30f32.to_bits());
        (lo..hi).step_by(97).map(f32::from_bits).chain((-2000..2000).map(|k| 1.0 + k as f32 * 1e-6))
    }

    /// Every 61st f32 bit pattern of magnitude up to `max`, both signs.
    fn symmetric(max: f32) -> impl Iterator<Item = f32> {
        (0..max.to_bits()).step_by(61).map(f32::from_bits).flat_map(|x| [x, -x])
    }

    #[test]
    fn ln_is_within_its_stated_error() {
        let (e, x) = worst(positive(), ln, f64::ln);
        eprintln!("ln: worst error {e:e} at {x}");
        assert!(e <= LN_MAX_ERROR, "ln: error {e:e} at {x}");
        assert_eq!(ln(1.0), 0.0);
    }

    #[test]
    fn exp_is_within_its_stated_error() {
        let (e, x) = worst(symmetric(87.0), exp, f64::exp);
        eprintln!("exp: worst error {e:e} at {x}");
        assert!(e <= EXP_MAX_ERROR, "exp: error {e:e} at {x}");
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(-200.0) > 0.0 && exp(-200.0) < 2e-38, "clamped below");
    }

    /// [`exp_f64`] against libm: on every 2³⁸th bit pattern of magnitude below 709 (about
    /// 17 million), both signs, and a fine grid around 0, relative within 2 ulps; in the
    /// subnormal range within 2 of its units; beyond the range 0 and infinity.
    #[test]
    fn exp_f64_is_within_two_ulps_of_libm() {
        let grid = |max: f64| (0..max.to_bits()).step_by(1 << 38).map(f64::from_bits).flat_map(|x| [x, -x]);
        let mut worst = (0.0f64, 0.0f64);
        for x in grid(709.0).chain((-20_000..20_000).map(|k| k as f64 * 1e-4)) {
            let (got, want) = (exp_f64(x), x.exp());
            let e = (got - want).abs() / want;
            if e > worst.0 {
                worst = (e, x);
            }
        }
        eprintln!("exp_f64: worst relative error {:e} at {}", worst.0, worst.1);
        assert!(worst.0 <= 2.0 * f64::EPSILON, "exp_f64: {:e} at {}", worst.0, worst.1);
        for k in 0..10_000 {
            let x = -708.0 - k as f64 * 3.7e-3;
            let (got, want) = (exp_f64(x), x.exp());
            assert!((got - want).abs() <= 2.0 * f64::from_bits(1), "subnormal at {x}: {got:e} vs {want:e}");
        }
        assert_eq!(exp_f64(0.0), 1.0);
        assert_eq!((exp_f64(-746.0), exp_f64(-1e300), exp_f64(710.0), exp_f64(1e300)), (0.0, 0.0, f64::INFINITY, f64::INFINITY));
        assert!(exp_f64(f64::NAN).is_nan());
    }

    #[test]
    fn softplus_is_within_its_stated_error() {
        let exact = |x: f64| if x > 0.0 { x + (-x).exp().ln_1p() } else { x.exp().ln_1p() };
        let (e, x) = worst(symmetric(100.0), softplus, exact);
        eprintln!("softplus: worst error {e:e} at {x}");
        assert!(e <= SOFTPLUS_MAX_ERROR, "softplus: error {e:e} at {x}");
        // Far below zero it is eˣ to a few ulps, relative: the variance floor comes later.
        for x in [-20.0f32, -40.0, -80.0] {
            let got = f64::from(softplus(x));
            assert!((got - f64::from(x).exp()).abs() <= 1e-6 * f64::from(x).exp(), "{x}: {got}");
        }
    }
}
