//! The Gaussian heads' element-wise work as burn operations with their own backward
//! passes: a backend extension for the CPU backends and its autodiff nodes, over the
//! host arithmetic of `gaussian`.
//!
//! burn's softplus is three tensor operations (exp, add, log) with a node each, and the
//! NLL six more; here each is one node, one pass forward and one backward.

use std::sync::Arc;

#[cfg(feature = "ndarray")]
#[allow(deprecated)]
use burn::backend::NdArray;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, TensorMetadata, backend_extension};
use burn::prelude::*;

use super::gaussian;
use crate::lstm::extension::host;

/// Backends that compute the LSTM-VAE's variances and NLL as one operation each.
#[backend_extension(Flex, NdArray: cfg(feature = "ndarray"), Autodiff)]
pub trait GaussianBackend: Backend {
    /// softplus(raw) + min_variance, element-wise.
    fn softplus_variance(raw: FloatTensor<Self>, min_variance: f32) -> FloatTensor<Self> {
        VarianceCall::<Self>::read(raw).variance(min_variance)
    }

    /// −log N(x; mean, diag(softplus(raw) + min_variance)) over the last dimension:
    /// `[…, C]` in (all three alike), `[…]` out.
    fn gaussian_nll_of_raw(x: FloatTensor<Self>, mean: FloatTensor<Self>, raw: FloatTensor<Self>, min_variance: f32) -> FloatTensor<Self> {
        let call = NllCall::<Self>::read(x, mean, raw, min_variance);
        let out = call.nll();
        Self::float_from_data(TensorData::new(out, call.out_shape()), &call.device)
    }
}

impl GaussianBackend for Flex {}

#[cfg(feature = "ndarray")]
#[allow(deprecated)]
impl GaussianBackend for NdArray {}

/// One variance call's operand on the host.
#[derive(Debug)]
struct VarianceCall<B: Backend> {
    shape: Vec<usize>,
    raw: Vec<f32>,
    device: B::Device,
}

impl<B: Backend> VarianceCall<B> {
    fn read(raw: FloatTensor<B>) -> VarianceCall<B> {
        let (shape, device) = (raw.shape().to_vec(), raw.device());
        VarianceCall { shape, raw: host::<B>(raw), device }
    }

    fn variance(&self, min_variance: f32) -> FloatTensor<B> {
        let mut values = self.raw.clone();
        gaussian::variance(&mut values, min_variance);
        B::float_from_data(TensorData::new(values, self.shape.clone()), &self.device)
    }
}

/// One NLL call's operands on the host.
#[derive(Debug)]
struct NllCall<B: Backend> {
    shape: Vec<usize>,
    x: Vec<f32>,
    mean: Vec<f32>,
    raw: Vec<f32>,
    min_variance: f32,
    device: B::Device,
}

impl<B: Backend> NllCall<B> {
    fn read(x: FloatTensor<B>, mean: FloatTensor<B>, raw: FloatTensor<B>, min_variance: f32) -> NllCall<B> {
        let (shape, device) = (x.shape().to_vec(), x.device());
        NllCall { shape, x: host::<B>(x), mean: host::<B>(mean), raw: host::<B>(raw), min_variance, device }
    }

    fn width(&self) -> usize {
        self.shape.last().copied().unwrap_or(1)
    }

    fn out_shape(&self) -> Vec<usize> {
        self.shape[..self.shape.len().saturating_sub(1)].to_vec()
    }

    fn nll(&self) -> Vec<f32> {
        let width = self.width();
        let mut out = vec![0.0; self.x.len() / width.max(1)];
        let mut scratch = self.raw.clone();
        gaussian::nll_rows(&self.x, &self.mean, &mut scratch, width, self.min_variance, &mut out);
        out
    }

    fn tensor(&self, values: Vec<f32>, shape: Vec<usize>) -> FloatTensor<B> {
        B::float_from_data(TensorData::new(values, shape), &self.device)
    }
}

/// The variance's autodiff node: its state is the call.
#[derive(Debug)]
struct SoftplusVariance;

impl<B: Backend> Backward<B, 1> for SoftplusVariance {
    type State = Arc<VarianceCall<B>>;

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
        let call = ops.state;
        let mut d = host::<B>(grads.consume::<B>(&ops.node));
        let [parent] = ops.parents;
        if let Some(node) = parent {
            gaussian::variance_backward(&call.raw, &mut d);
            grads.register::<B>(node.id, B::float_from_data(TensorData::new(d, call.shape.clone()), &call.device));
        }
    }
}

/// The NLL's autodiff node: its state is the call.
#[derive(Debug)]
struct GaussianNll;

impl<B: Backend> Backward<B, 3> for GaussianNll {
    type State = Arc<NllCall<B>>;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
        let call = ops.state;
        let d_out = host::<B>(grads.consume::<B>(&ops.node));
        let g = gaussian::nll_rows_backward(&call.x, &call.mean, &call.raw, call.width(), call.min_variance, &d_out);
        let [x, mean, raw] = ops.parents;
        if let Some(node) = x {
            let d_x = g.mean.iter().map(|v| -v).collect();
            grads.register::<B>(node.id, call.tensor(d_x, call.shape.clone()));
        }
        if let Some(node) = mean {
            grads.register::<B>(node.id, call.tensor(g.mean, call.shape.clone()));
        }
        if let Some(node) = raw {
            grads.register::<B>(node.id, call.tensor(g.raw, call.shape.clone()));
        }
    }
}

impl<B: GaussianBackend, C: CheckpointStrategy> GaussianBackend for Autodiff<B, C> {
    fn softplus_variance(raw: FloatTensor<Self>, min_variance: f32) -> FloatTensor<Self> {
        match SoftplusVariance.prepare::<C>([raw.node()]).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let call = VarianceCall::<B>::read(raw.into_primitive());
                let out = call.variance(min_variance);
                prep.finish(Arc::new(call), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(B::softplus_variance(raw.into_primitive(), min_variance)),
        }
    }

    fn gaussian_nll_of_raw(x: FloatTensor<Self>, mean: FloatTensor<Self>, raw: FloatTensor<Self>, min_variance: f32) -> FloatTensor<Self> {
        match GaussianNll.prepare::<C>([x.node(), mean.node(), raw.node()]).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let call = NllCall::<B>::read(x.into_primitive(), mean.into_primitive(), raw.into_primitive(), min_variance);
                let out = call.tensor(call.nll(), call.out_shape());
                prep.finish(Arc::new(call), out)
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(B::gaussian_nll_of_raw(x.into_primitive(), mean.into_primitive(), raw.into_primitive(), min_variance))
            }
        }
    }
}

/// softplus(raw) + min_variance as one operation: see [`GaussianBackend::softplus_variance`].
pub fn softplus_variance<const D: usize>(raw: Tensor<D>, min_variance: f32) -> Tensor<D> {
    Tensor::from_dispatch(<Dispatch as GaussianBackend>::softplus_variance(raw.into_dispatch(), min_variance))
}

/// The NLL of `x` under N(mean, diag(softplus(raw) + min_variance)) summed over the last
/// dimension, as one operation: `[b, s, d]` in, `[b, s]` out.
pub fn gaussian_nll_of_raw<const D: usize, const R: usize>(x: Tensor<D>, mean: Tensor<D>, raw: Tensor<D>, min_variance: f32) -> Tensor<R> {
    Tensor::from_dispatch(<Dispatch as GaussianBackend>::gaussian_nll_of_raw(
        x.into_dispatch(),
        mean.into_dispatch(),
        raw.into_dispatch(),
        min_variance,
    ))
}

#[cfg(test)]
mod tests {
    use burn::tensor::activation::softplus;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::backend;
    use crate::lstm_vae::model::gaussian_nll;

    /// Largest |a − b| / max(1, |b|).
    fn worst_relative(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).map(|(a, b)| (a - b).abs() / b.abs().max(1.0)).fold(0.0, f32::max)
    }

    /// The burn-tensor composition the fused operations replace.
    fn reference(x: Tensor<3>, mean: Tensor<3>, raw: Tensor<3>, min_variance: f32) -> (Tensor<3>, Tensor<2>) {
        let variance = softplus(raw, 1.0).add_scalar(min_variance);
        (variance.clone(), gaussian_nll::<3, 2>(x, mean, variance))
    }

    type Run = fn(Tensor<3>, Tensor<3>, Tensor<3>, f32) -> (Tensor<3>, Tensor<2>);

    fn fused(x: Tensor<3>, mean: Tensor<3>, raw: Tensor<3>, min_variance: f32) -> (Tensor<3>, Tensor<2>) {
        (softplus_variance(raw.clone(), min_variance), gaussian_nll_of_raw::<3, 2>(x, mean, raw, min_variance))
    }

    /// The variance and the NLL of `[b, s, c]` random values through `f`, and the
    /// gradients of Σ w₁·variance + Σ w₂·NLL with respect to x, the mean and the raw
    /// variance (the latter through both).
    fn run(seed: u64, [b, s, c]: [usize; 3], f: Run) -> [Vec<f32>; 5] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut random = |n: usize, scale: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(-scale..scale)).collect() };
        let n = b * s * c;
        let (x, mean, raw, w_variance, w_nll) = (random(n, 2.0), random(n, 2.0), random(n, 8.0), random(n, 1.0), random(b * s, 1.0));
        let device = backend::device().autodiff();
        let tensor = |v: Vec<f32>| Tensor::<3>::from_data(TensorData::new(v, [b, s, c]), &device).require_grad();
        let (x, mean, raw) = (tensor(x), tensor(mean), tensor(raw));
        let (variance, nll) = f(x.clone(), mean.clone(), raw.clone(), 1e-3);
        let w_variance = Tensor::<3>::from_data(TensorData::new(w_variance, [b, s, c]), &device);
        let w_nll = Tensor::<2>::from_data(TensorData::new(w_nll, [b, s]), &device);
        let grads = ((variance.clone() * w_variance).sum() + (nll.clone() * w_nll).sum()).backward();
        let grad = |t: &Tensor<3>| backend::to_vec(t.grad(&grads).expect("gradient")).expect("read");
        [backend::to_vec(variance).expect("read"), backend::to_vec(nll).expect("read"), grad(&x), grad(&mean), grad(&raw)]
    }

    /// Values and every gradient equal burn's composition within 1e-5 and 1e-4
    /// (relative above 1), at shapes with one row, one channel and the detector's 17.
    #[test]
    fn fused_gaussian_ops_equal_burns_composition() {
        let names = ["variance", "NLL", "d/dx", "d/dmean", "d/draw"];
        for (k, shape) in [[1, 1, 1], [2, 5, 4], [3, 7, 17], [1, 30, 17]].into_iter().enumerate() {
            let (got, want) = (run(k as u64, shape, fused), run(k as u64, shape, reference));
            for ((name, got), want) in names.iter().zip(&got).zip(&want) {
                let bound = if name.starts_with("d/") { 1e-4 } else { 1e-5 };
                let worst = worst_relative(got, want);
                assert!(worst <= bound, "{shape:?}, {name}: {worst} > {bound}");
            }
        }
    }

    /// Without autodiff the operations give the tracked forward pass's bits.
    #[test]
    fn untracked_calls_give_the_tracked_bits() {
        let values =
            |offset: usize| -> Vec<f32> { (0..2 * 3 * 17).map(|i| (((i + offset) * 37 % 101) as f32 / 101.0 - 0.5) * 6.0).collect() };
        let outputs = |device: &Device, tracked: bool| -> Vec<Vec<f32>> {
            let tensor = |offset: usize| {
                let t = Tensor::<3>::from_data(TensorData::new(values(offset), [2, 3, 17]), device);
                if tracked { t.require_grad() } else { t }
            };
            let (variance, nll) = fused(tensor(0), tensor(5), tensor(11), 1e-3);
            vec![backend::to_vec(variance).expect("read"), backend::to_vec(nll).expect("read")]
        };
        assert_eq!(outputs(&backend::device(), false), outputs(&backend::device().autodiff(), true));
    }
}
