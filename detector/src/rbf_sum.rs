//! The state-based threshold's SVR evaluated for the streaming detector's every step:
//! `Σ_i α_i · exp(-|sv_i - z|² / ε) - ρ` over support vectors kept column by column,
//! so the squared distances of all of them are one vectorised pass per latent dimension,
//! and the kernel values another.
//!
//! linfa's `predict` walks an ndarray view per support vector, filters the weights on
//! every call and calls libm's `exp` per support vector: two thirds of the streaming
//! detector's step. Here the distances add the same squares in the same order, the
//! exponential is the crate's own `exp_f64` (within 2 ulps of libm's) and the sum runs in
//! 8 lanes added in a fixed order, so the value is linfa's within float rounding
//! (tested in `threshold`) and the same bits on every CPU.

use linfa_svm::Svm;
use serde_json::Value;

use crate::error::DetectorError;
use crate::multiversion::multiversion;
use crate::vector_math::exp_f64;

/// What linfa counts as a support vector's weight (`Svm::weighted_sum`'s filter).
fn is_support(alpha: f64) -> bool {
    alpha.abs() > 100.0 * f64::EPSILON
}

/// A fitted Gaussian-kernel SVR, laid out for evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct RbfSum {
    /// Latent dimensions.
    dims: usize,
    /// `[dims][n]`: dimension `k` of every support vector.
    columns: Vec<Vec<f64>>,
    /// The support vectors' weights.
    weights: Vec<f64>,
    /// The kernel's ε.
    eps: f64,
    rho: f64,
}

impl RbfSum {
    /// The support vectors, weights and kernel of `svm`. linfa keeps the support vectors
    /// and the kernel private; its serialised form (the checkpoint's) names them.
    pub fn of(svm: &Svm<f64, f64>, dims: usize) -> Result<RbfSum, DetectorError> {
        let bad = |what: &str| DetectorError::Svr(format!("the fitted SVR's {what} is not what linfa 0.8.1 writes"));
        let value = serde_json::to_value(svm).map_err(|e| DetectorError::Svr(e.to_string()))?;
        let eps = value.pointer("/kernel_method/Gaussian").and_then(Value::as_f64).ok_or_else(|| bad("kernel (Gaussian)"))?;
        let vectors = value.pointer("/sep_hyperplane/WeightedCombination").ok_or_else(|| bad("support vectors"))?;
        let shape: Vec<u64> =
            vectors.get("dim").and_then(Value::as_array).map(|d| d.iter().filter_map(Value::as_u64).collect()).unwrap_or_default();
        let data: Vec<f64> =
            vectors.get("data").and_then(Value::as_array).map(|d| d.iter().filter_map(Value::as_f64).collect()).unwrap_or_default();
        let weights: Vec<f64> = svm.alpha.iter().copied().filter(|&a| is_support(a)).collect();
        let n = weights.len();
        if shape != [n as u64, dims as u64] || data.len() != n * dims {
            return Err(bad("support vector table"));
        }
        let columns = (0..dims).map(|k| data.iter().skip(k).step_by(dims.max(1)).copied().collect()).collect();
        Ok(RbfSum { dims, columns, weights, eps, rho: svm.rho })
    }

    /// The SVR's value at `z` (`dims` values).
    pub fn predict(&self, z: &[f64]) -> f64 {
        let mut value = 0.0;
        predict(self, z, &mut value);
        value
    }
}

multiversion!(predict => predict_body(sum: &RbfSum, z: &[f64], value: &mut f64));

/// Lanes of the sum over support vectors.
const LANES: usize = 8;

#[inline(always)]
fn predict_body(sum: &RbfSum, z: &[f64], value: &mut f64) {
    let n = sum.weights.len();
    let mut distance = vec![0.0f64; n];
    for (column, &z_k) in sum.columns.iter().zip(z).take(sum.dims) {
        for (d, &v) in distance.iter_mut().zip(column) {
            let diff = v - z_k;
            *d += diff * diff;
        }
    }
    let eps = sum.eps;
    let mut lanes = [0.0f64; LANES];
    let (d_chunks, a_chunks) = (distance.chunks(LANES), sum.weights.chunks(LANES));
    for (d, a) in d_chunks.zip(a_chunks) {
        for ((lane, &d), &a) in lanes.iter_mut().zip(d).zip(a) {
            *lane += exp_f64(-d / eps) * a;
        }
    }
    let [l0, l1, l2, l3, l4, l5, l6, l7] = lanes;
    *value = (((l0 + l1) + (l2 + l3)) + ((l4 + l5) + (l6 + l7))) - sum.rho;
}
