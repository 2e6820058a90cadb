//! Seeded subsampling of training points, for the fits whose cost is quadratic in them
//! (the SVR threshold, the one-class SVM, HMM-GP's kernel regression).

use ndarray::Array2;
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;

/// At most `max` of the indices `0..n`, drawn evenly at random with `seed`, in
/// increasing order; all of them when `n <= max`.
///
/// # Examples
/// ```
/// use feedlab_detector::sampling::subsample;
/// assert_eq!(subsample(3, 10, 0), vec![0, 1, 2]);
/// let some = subsample(100, 10, 7);
/// assert_eq!(some.len(), 10);
/// assert!(some.windows(2).all(|w| w[0] < w[1]));
/// assert_eq!(some, subsample(100, 10, 7));
/// ```
pub fn subsample(n: usize, max: usize, seed: u64) -> Vec<usize> {
    if n <= max {
        return (0..n).collect();
    }
    let mut idx = sample(&mut ChaCha8Rng::seed_from_u64(seed), n, max).into_vec();
    idx.sort_unstable();
    idx
}

/// The rows `chosen` of `rows` as an `f64` matrix (`width` columns).
pub fn records(rows: &[Vec<f32>], chosen: &[usize], width: usize) -> Array2<f64> {
    let mut out = Array2::<f64>::zeros((chosen.len(), width));
    for (r, &i) in chosen.iter().enumerate() {
        for (c, v) in rows[i].iter().take(width).enumerate() {
            out[(r, c)] = *v as f64;
        }
    }
    out
}
