//! EncDec-AD's reconstruction error as one burn operation with its own backward pass: a
//! backend extension for the CPU backends and its autodiff node, over the host
//! arithmetic of `reconstruction`.
//!
//! EncDec-AD's windows are short (3 steps) and its LSTMs small (8 units), so a training
//! step is mostly the overhead of burn's operations between the two LSTM nodes and of
//! their backward nodes; here the whole network is one node with nine parents.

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

use super::reconstruction::{self, NetWeights, Saved, Shape};
use crate::lstm::extension::host;
use crate::lstm::kernel::Weights;
use crate::lstm::{FusedLstm, bias_or_zeros, threads};

/// Backends that compute EncDec-AD's reconstruction error as one operation.
#[backend_extension(Flex, NdArray: cfg(feature = "ndarray"), Autodiff)]
pub trait EncDecBackend: Backend {
    /// Reconstruction − `x` for windows `x [B, L, D]`: the encoder's weights (`[D, 4H]`,
    /// `[H, 4H]`, `[4H]`), the decoder's (the same shapes) and the dense read-out's
    /// (`[H, D]`, `[D]`) in burn's `Linear` layout; `[B, L, D]` out.
    #[allow(clippy::too_many_arguments)]
    fn encdec_error(
        x: FloatTensor<Self>,
        encoder_input: FloatTensor<Self>,
        encoder_recurrent: FloatTensor<Self>,
        encoder_bias: FloatTensor<Self>,
        decoder_input: FloatTensor<Self>,
        decoder_recurrent: FloatTensor<Self>,
        decoder_bias: FloatTensor<Self>,
        output: FloatTensor<Self>,
        output_bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let call = Call::<Self>::read([
            x,
            encoder_input,
            encoder_recurrent,
            encoder_bias,
            decoder_input,
            decoder_recurrent,
            decoder_bias,
            output,
            output_bias,
        ]);
        let error = reconstruction::error(call.shape, &call.x, &call.weights(), threads::budget());
        call.tensor(error, call.x_shape())
    }
}

impl EncDecBackend for Flex {}

#[cfg(feature = "ndarray")]
#[allow(deprecated)]
impl EncDecBackend for NdArray {}

/// One call's operands on the host: the windows, then the eight weights in the order of
/// [`EncDecBackend::encdec_error`]'s arguments.
#[derive(Debug, Clone)]
struct Call<B: Backend> {
    shape: Shape,
    x: Vec<f32>,
    weights: [Vec<f32>; 8],
    device: B::Device,
}

impl<B: Backend> Call<B> {
    fn read(operands: [FloatTensor<B>; 9]) -> Call<B> {
        let [x, weights @ ..] = operands;
        let [batch, window, channels] = x.shape().dims::<3>();
        let hidden = weights[1].shape().dims::<2>()[0];
        let device = x.device();
        Call { shape: Shape { batch, window, channels, hidden }, x: host::<B>(x), weights: weights.map(host::<B>), device }
    }

    fn weights(&self) -> NetWeights<'_> {
        let w = &self.weights;
        NetWeights {
            encoder: Weights { input: &w[0], recurrent: &w[1], bias: &w[2] },
            decoder: Weights { input: &w[3], recurrent: &w[4], bias: &w[5] },
            output: &w[6],
            output_bias: &w[7],
        }
    }

    fn x_shape(&self) -> Vec<usize> {
        vec![self.shape.batch, self.shape.window, self.shape.channels]
    }

    /// The shapes of the eight weights, in order.
    fn weight_shapes(&self) -> [Vec<usize>; 8] {
        let Shape { channels: c, hidden: h, .. } = self.shape;
        [vec![c, 4 * h], vec![h, 4 * h], vec![4 * h], vec![c, 4 * h], vec![h, 4 * h], vec![4 * h], vec![h, c], vec![c]]
    }

    fn tensor(&self, values: Vec<f32>, shape: Vec<usize>) -> FloatTensor<B> {
        B::float_from_data(TensorData::new(values, shape), &self.device)
    }
}

/// The autodiff node: its state is the call and what its forward pass saved.
#[derive(Debug)]
struct EncDecError;

impl<B: Backend> Backward<B, 9> for EncDecError {
    type State = Arc<(Call<B>, Saved)>;

    fn backward(self, ops: Ops<Self::State, 9>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
        // The graph holds the only reference once it runs this node; a copy otherwise.
        let (call, saved) = Arc::unwrap_or_clone(ops.state);
        let d_error = host::<B>(grads.consume::<B>(&ops.node));
        let [x, weights @ ..] = ops.parents;
        let g = reconstruction::backward(call.shape, &call.x, &call.weights(), saved, &d_error, x.is_some(), threads::training_budget());
        if let (Some(node), Some(d_x)) = (x, g.x) {
            grads.register::<B>(node.id, call.tensor(d_x, call.x_shape()));
        }
        let [e_in, e_rec, e_bias] = g.encoder;
        let [d_in, d_rec, d_bias] = g.decoder;
        let values = [e_in, e_rec, e_bias, d_in, d_rec, d_bias, g.output, g.output_bias];
        for ((parent, values), shape) in weights.into_iter().zip(values).zip(call.weight_shapes()) {
            if let Some(node) = parent {
                grads.register::<B>(node.id, call.tensor(values, shape));
            }
        }
    }
}

impl<B: EncDecBackend, C: CheckpointStrategy> EncDecBackend for Autodiff<B, C> {
    fn encdec_error(
        x: FloatTensor<Self>,
        encoder_input: FloatTensor<Self>,
        encoder_recurrent: FloatTensor<Self>,
        encoder_bias: FloatTensor<Self>,
        decoder_input: FloatTensor<Self>,
        decoder_recurrent: FloatTensor<Self>,
        decoder_bias: FloatTensor<Self>,
        output: FloatTensor<Self>,
        output_bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let operands =
            [x, encoder_input, encoder_recurrent, encoder_bias, decoder_input, decoder_recurrent, decoder_bias, output, output_bias];
        match EncDecError.prepare::<C>(operands.each_ref().map(|t| t.node())).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let call = Call::<B>::read(operands.map(|t| t.into_primitive()));
                let (error, saved) = reconstruction::error_kept(call.shape, &call.x, &call.weights(), threads::training_budget());
                let out = call.tensor(error, call.x_shape());
                prep.finish(Arc::new((call, saved)), out)
            }
            OpsKind::UnTracked(prep) => {
                let [x, e_in, e_rec, e_bias, d_in, d_rec, d_bias, out, out_bias] = operands.map(|t| t.into_primitive());
                prep.finish(B::encdec_error(x, e_in, e_rec, e_bias, d_in, d_rec, d_bias, out, out_bias))
            }
        }
    }
}

/// Reconstruction − `x` of windows `x [B, L, D]` through `encoder`, `decoder` and the
/// read-out `output`, as one operation: see [`EncDecBackend::encdec_error`].
pub(crate) fn reconstruction_error(x: Tensor<3>, encoder: &FusedLstm, decoder: &FusedLstm, output: &Linear) -> Tensor<3> {
    let (e_in, e_rec, e_bias) = encoder.weight_tensors();
    let (d_in, d_rec, d_bias) = decoder.weight_tensors();
    Tensor::from_dispatch(<Dispatch as EncDecBackend>::encdec_error(
        x.into_dispatch(),
        e_in.into_dispatch(),
        e_rec.into_dispatch(),
        e_bias.into_dispatch(),
        d_in.into_dispatch(),
        d_rec.into_dispatch(),
        d_bias.into_dispatch(),
        output.weight.val().into_dispatch(),
        bias_or_zeros(output).into_dispatch(),
    ))
}
