//! The random draws anomaly types share.

use crate::scenario::Range;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A uniform draw from `r` (its low end when it is empty).
pub fn draw_in(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    if r.hi > r.lo { rng.random_range(r.lo..=r.hi) } else { r.lo }
}

/// A normal draw of standard deviation `sd`.
pub fn normal(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    let n: f64 = StandardNormal.sample(rng);
    n * sd
}

/// +1 or -1, evenly.
pub fn sign(rng: &mut ChaCha8Rng) -> f64 {
    if rng.random::<bool>() { 1.0 } else { -1.0 }
}

/// `v` scaled to unit length.
pub fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12);
    [v[0] / n, v[1] / n, v[2] / n]
}
