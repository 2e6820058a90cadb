//! The state-based threshold's SVR evaluated for the streaming detector's every step:
//! `Σ_i α_i · exp(-|sv_i - z|² / ε) - ρ` over support vectors kept column by column,
//! so the squared distances of all of them are one vectorised pass per latent dimension.
//!
//! linfa's `predict` walks an ndarray view per support vector and filters the weights
//! on every call. The values here are the same bits as linfa's: each distance adds the
//! same squares in the same order, the same `exp`, the same sum over support vectors in
//! their order (tested in `threshold`).

use linfa_svm::Svm;
use serde_json::Value;

use crate::error::DetectorError;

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
        let shape: Vec<u64> = vectors.get("dim").and_then(Value::as_array).map(|d| d.iter().filter_map(Value::as_u64).collect()).unwrap_or_default();
        let data: Vec<f64> = vectors.get("data").and_then(Value::as_array).map(|d| d.iter().filter_map(Value::as_f64).collect()).unwrap_or_default();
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
        let n = self.weights.len();
        let mut distance = vec![0.0f64; n];
        for (column, &z_k) in self.columns.iter().zip(z).take(self.dims) {
            for (d, &v) in distance.iter_mut().zip(column) {
                let diff = v - z_k;
                *d += diff * diff;
            }
        }
        let eps = self.eps;
        distance.iter().zip(&self.weights).map(|(&d, &a)| (-d / eps).exp() * a).sum::<f64>() - self.rho
    }
}
