//! The AE's squared reconstruction error as one burn operation with its own backward
//! pass: a backend extension for the CPU backends and its autodiff node, over the host
//! arithmetic of `dense`.
//!
//! The AE's layers are small (51 → 32 → 2 → 32 → 51 on the 17 signals), so burn's
//! operations (a product, a bias, a tanh per layer, each with its backward node) cost
//! more than their arithmetic; here the network and its loss terms are one node.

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
use burn::nn::Linear;
use burn::prelude::*;

use super::dense::{self, Layer};
use crate::lstm::bias_or_zeros;
use crate::lstm::extension::host;

/// Which of the four layers (encode, latent, decode, output) end in a tanh.
const TANH: [bool; 4] = [true, false, true, false];

/// Backends that compute the AE's squared reconstruction error as one operation.
#[backend_extension(Flex, NdArray: cfg(feature = "ndarray"), Autodiff)]
pub trait AutoencoderBackend: Backend {
    /// (AE(x) − x)² element-wise for `x [B, W]`, the four layers' weights and biases in
    /// burn's `Linear` layout (encode and decode end in a tanh); `[B, W]` out.
    #[allow(clippy::too_many_arguments)]
    fn ae_squared_error(
        x: FloatTensor<Self>,
        encode_weight: FloatTensor<Self>,
        encode_bias: FloatTensor<Self>,
        latent_weight: FloatTensor<Self>,
        latent_bias: FloatTensor<Self>,
        decode_weight: FloatTensor<Self>,
        decode_bias: FloatTensor<Self>,
        output_weight: FloatTensor<Self>,
        output_bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let call = Call::<Self>::read([
            x,
            encode_weight,
            encode_bias,
            latent_weight,
            latent_bias,
            decode_weight,
            decode_bias,
            output_weight,
            output_bias,
        ]);
        let outputs = dense::forward(call.rows(), &call.x, &call.layers());
        call.tensor(call.squared_error(&outputs), call.x_shape.clone())
    }
}

impl AutoencoderBackend for Flex {}

#[cfg(feature = "ndarray")]
#[allow(deprecated)]
impl AutoencoderBackend for NdArray {}

/// One call's operands on the host: `x`, then each layer's weight and bias.
#[derive(Debug)]
struct Call<B: Backend> {
    /// `[B, W]`.
    x_shape: Vec<usize>,
    x: Vec<f32>,
    /// `[weight, bias]` of each layer, with the weight's `[in, out]`.
    params: [(Vec<f32>, Vec<f32>, [usize; 2]); 4],
    device: B::Device,
}

impl<B: Backend> Call<B> {
    fn read(operands: [FloatTensor<B>; 9]) -> Call<B> {
        let [x, e_w, e_b, l_w, l_b, d_w, d_b, o_w, o_b] = operands;
        let x_shape = x.shape().to_vec();
        let device = x.device();
        let param = |w: FloatTensor<B>, b: FloatTensor<B>| {
            let dims = w.shape().dims::<2>();
            (host::<B>(w), host::<B>(b), dims)
        };
        let params = [param(e_w, e_b), param(l_w, l_b), param(d_w, d_b), param(o_w, o_b)];
        Call { x_shape, x: host::<B>(x), params, device }
    }

    fn rows(&self) -> usize {
        self.x_shape[0]
    }

    fn layers(&self) -> Vec<Layer<'_>> {
        self.params
            .iter()
            .zip(TANH)
            .map(|((weight, bias, [inputs, outputs]), tanh)| Layer { weight, bias, inputs: *inputs, outputs: *outputs, tanh })
            .collect()
    }

    /// (reconstruction − x)², the reconstruction being the last layer's output.
    fn squared_error(&self, outputs: &[Vec<f32>]) -> Vec<f32> {
        let y = outputs.last().map_or(&[][..], Vec::as_slice);
        y.iter().zip(&self.x).map(|(y, x)| (y - x) * (y - x)).collect()
    }

    fn tensor(&self, values: Vec<f32>, shape: Vec<usize>) -> FloatTensor<B> {
        B::float_from_data(TensorData::new(values, shape), &self.device)
    }
}

/// The autodiff node: its state is the call and every layer's output.
#[derive(Debug)]
struct SquaredError;

impl<B: Backend> Backward<B, 9> for SquaredError {
    type State = Arc<(Call<B>, Vec<Vec<f32>>)>;

    fn backward(self, ops: Ops<Self::State, 9>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
        let (call, outputs) = &*ops.state;
        let d_error = host::<B>(grads.consume::<B>(&ops.node));
        let y = outputs.last().map_or(&[][..], Vec::as_slice);
        // d(y − x)²/dy = 2(y − x); x enters the error with the opposite sign.
        let d_y: Vec<f32> = d_error.iter().zip(y).zip(&call.x).map(|((d, y), x)| d * (2.0 * (y - x))).collect();
        let [x, params @ ..] = ops.parents;
        let (layer_grads, d_x) = dense::backward(call.rows(), &call.x, &call.layers(), outputs, d_y.clone(), x.is_some());
        if let (Some(node), Some(mut d_x)) = (x, d_x) {
            d_x.iter_mut().zip(&d_y).for_each(|(v, d)| *v -= d);
            grads.register::<B>(node.id, call.tensor(d_x, call.x_shape.clone()));
        }
        let values =
            layer_grads.into_iter().zip(&call.params).flat_map(|(g, (_, _, dims))| [(g.weight, dims.to_vec()), (g.bias, vec![dims[1]])]);
        for (parent, (values, shape)) in params.into_iter().zip(values) {
            if let Some(node) = parent {
                grads.register::<B>(node.id, call.tensor(values, shape));
            }
        }
    }
}

impl<B: AutoencoderBackend, C: CheckpointStrategy> AutoencoderBackend for Autodiff<B, C> {
    fn ae_squared_error(
        x: FloatTensor<Self>,
        encode_weight: FloatTensor<Self>,
        encode_bias: FloatTensor<Self>,
        latent_weight: FloatTensor<Self>,
        latent_bias: FloatTensor<Self>,
        decode_weight: FloatTensor<Self>,
        decode_bias: FloatTensor<Self>,
        output_weight: FloatTensor<Self>,
        output_bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let operands = [x, encode_weight, encode_bias, latent_weight, latent_bias, decode_weight, decode_bias, output_weight, output_bias];
        match SquaredError.prepare::<C>(operands.each_ref().map(|t| t.node())).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let call = Call::<B>::read(operands.map(|t| t.into_primitive()));
                let outputs = dense::forward(call.rows(), &call.x, &call.layers());
                let out = call.tensor(call.squared_error(&outputs), call.x_shape.clone());
                prep.finish(Arc::new((call, outputs)), out)
            }
            OpsKind::UnTracked(prep) => {
                let [x, e_w, e_b, l_w, l_b, d_w, d_b, o_w, o_b] = operands.map(|t| t.into_primitive());
                prep.finish(B::ae_squared_error(x, e_w, e_b, l_w, l_b, d_w, d_b, o_w, o_b))
            }
        }
    }
}

/// (AE(x) − x)² of `x [B, W]` through the four layers, as one operation: see
/// [`AutoencoderBackend::ae_squared_error`].
pub(crate) fn squared_error(x: Tensor<2>, layers: [&Linear; 4]) -> Tensor<2> {
    let [e, l, d, o] = layers.map(|layer| (layer.weight.val().into_dispatch(), bias_or_zeros(layer).into_dispatch()));
    Tensor::from_dispatch(<Dispatch as AutoencoderBackend>::ae_squared_error(x.into_dispatch(), e.0, e.1, l.0, l.1, d.0, d.1, o.0, o.1))
}
