//! Execution-level metrics: ROC curves and their area.

use serde::{Deserialize, Serialize};

/// One operating point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RocPoint {
    /// False-positive rate.
    pub fpr: f64,
    /// True-positive rate.
    pub tpr: f64,
}

/// Cumulative (true positives, false positives) at each distinct threshold of the
/// scores, highest first (ties move together).
pub fn threshold_sweep(positives: &[f64], negatives: &[f64]) -> Vec<(f64, f64)> {
    let mut all: Vec<(f64, bool)> = positives.iter().map(|&s| (s, true)).chain(negatives.iter().map(|&s| (s, false))).collect();
    all.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (mut tp, mut fp) = (0.0, 0.0);
    let mut out = Vec::new();
    let mut i = 0;
    while i < all.len() {
        let s = all[i].0;
        while i < all.len() && all[i].0.total_cmp(&s).is_eq() {
            if all[i].1 {
                tp += 1.0
            } else {
                fp += 1.0
            }
            i += 1;
        }
        out.push((tp, fp));
    }
    out
}

/// The ROC curve of an execution-level statistic (higher = more anomalous), from
/// (0, 0) to (1, 1), one point per distinct threshold.
pub fn roc(positives: &[f64], negatives: &[f64]) -> Vec<RocPoint> {
    let (np, nn) = (positives.len().max(1) as f64, negatives.len().max(1) as f64);
    std::iter::once(RocPoint { fpr: 0.0, tpr: 0.0 })
        .chain(threshold_sweep(positives, negatives).into_iter().map(|(tp, fp)| RocPoint { fpr: fp / nn, tpr: tp / np }))
        .collect()
}

/// Area under a ROC curve by the trapezoid rule.
///
/// # Examples
/// ```
/// use feedlab_detector::metrics::{auc, roc};
/// assert_eq!(auc(&roc(&[2.0, 3.0], &[0.0, 1.0])), 1.0);
/// assert_eq!(auc(&roc(&[1.0], &[1.0])), 0.5);
/// ```
pub fn auc(points: &[RocPoint]) -> f64 {
    points.windows(2).map(|w| (w[1].fpr - w[0].fpr) * (w[1].tpr + w[0].tpr) / 2.0).sum()
}

/// The lowest false-positive rate at which the true-positive rate reaches `tpr`.
pub fn fpr_at_tpr(points: &[RocPoint], tpr: f64) -> f64 {
    points.iter().filter(|p| p.tpr >= tpr).map(|p| p.fpr).fold(1.0, f64::min)
}

/// The exact AUC of an execution-level statistic (higher = more anomalous): the
/// Mann–Whitney probability that a positive scores above a negative, ties counting ½.
/// It equals the trapezoid area of [`roc`]. NaN when either side is empty or any value
/// is NaN (a broken method must not look like a number).
///
/// # Examples
/// ```
/// use feedlab_detector::metrics::mann_whitney_auc;
/// assert_eq!(mann_whitney_auc(&[2.0, 3.0], &[0.0, 1.0]), 1.0);
/// // One positive between two negatives, one tie: (1 + 0.5) / 2.
/// assert_eq!(mann_whitney_auc(&[1.0], &[0.0, 1.0]), 0.75);
/// assert!(mann_whitney_auc(&[f64::NAN], &[0.0]).is_nan());
/// ```
pub fn mann_whitney_auc(positives: &[f64], negatives: &[f64]) -> f64 {
    if positives.is_empty() || negatives.is_empty() || positives.iter().chain(negatives).any(|v| v.is_nan()) {
        return f64::NAN;
    }
    let mut all: Vec<(f64, bool)> = positives.iter().map(|&s| (s, true)).chain(negatives.iter().map(|&s| (s, false))).collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut wins, mut negatives_below) = (0.0, 0.0);
    let mut i = 0;
    while i < all.len() {
        let (mut p, mut n) = (0.0, 0.0);
        let s = all[i].0;
        while i < all.len() && all[i].0 == s {
            if all[i].1 {
                p += 1.0
            } else {
                n += 1.0
            }
            i += 1;
        }
        wins += p * negatives_below + 0.5 * p * n;
        negatives_below += n;
    }
    wins / (positives.len() as f64 * negatives.len() as f64)
}
