//! The fused LSTM as one burn operation: a backend extension for the CPU backends, and
//! its autodiff node, whose backward pass is the kernel's BPTT.
//!
//! In the autodiff graph a whole layer over a whole sequence is one node with five
//! parents (input, initial state, the two weight matrices, the bias) instead of a dozen
//! nodes per step.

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

use super::kernel::{self, Dims, Forward, Weights};
use super::threads;

/// Backends that run a whole LSTM layer over a sequence as one operation.
#[backend_extension(Flex, NdArray: cfg(feature = "ndarray"), Autodiff)]
pub trait LstmBackend: Backend {
    /// `x [B, T, D]` from `state0 [B, 2H]` (hidden | cell) with `w_input [D, 4H]`,
    /// `w_recurrent [H, 4H]` and `bias [4H]` → hidden | cell after every step
    /// `[B, T, 2H]`.
    fn lstm_sequence(
        x: FloatTensor<Self>,
        state0: FloatTensor<Self>,
        w_input: FloatTensor<Self>,
        w_recurrent: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        // Nothing will be differentiated: the gates need not be kept.
        let call = HostCall::<Self>::read(x, state0, w_input, w_recurrent, bias);
        let d = call.dims;
        let states = kernel::states(d, &call.x, &call.state0, call.weights(), threads::budget());
        call.tensor(states, [d.batch, d.steps, 2 * d.hidden])
    }
}

impl LstmBackend for Flex {}

#[cfg(feature = "ndarray")]
#[allow(deprecated)]
impl LstmBackend for NdArray {}

/// A tensor's values on the host (here and for the LSTM-VAE's Gaussian operations). The
/// CPU backends read synchronously and every model tensor is f32, so a failure here is a
/// broken invariant, not bad input.
pub(crate) fn host<B: Backend>(t: FloatTensor<B>) -> Vec<f32> {
    let data = burn::tensor::try_read_sync(B::float_into_data(t))
        .unwrap_or_else(|| panic!("fused op: a CPU backend failed to read synchronously"))
        .unwrap_or_else(|e| panic!("fused op: reading a tensor failed: {e:?}"));
    data.try_into_vec::<f32>().unwrap_or_else(|e| panic!("fused op: the fused operations run on f32 tensors: {e:?}"))
}

/// One call's operands on the host.
#[derive(Debug, Clone)]
struct HostCall<B: Backend> {
    dims: Dims,
    x: Vec<f32>,
    state0: Vec<f32>,
    w_input: Vec<f32>,
    w_recurrent: Vec<f32>,
    bias: Vec<f32>,
    device: B::Device,
}

impl<B: Backend> HostCall<B> {
    fn read(
        x: FloatTensor<B>,
        state0: FloatTensor<B>,
        w_input: FloatTensor<B>,
        w_recurrent: FloatTensor<B>,
        bias: FloatTensor<B>,
    ) -> HostCall<B> {
        let [batch, steps, input] = x.shape().dims::<3>();
        let [_, gates] = w_input.shape().dims::<2>();
        let device = x.device();
        HostCall {
            dims: Dims { batch, steps, input, hidden: gates / 4 },
            x: host::<B>(x),
            state0: host::<B>(state0),
            w_input: host::<B>(w_input),
            w_recurrent: host::<B>(w_recurrent),
            bias: host::<B>(bias),
            device,
        }
    }

    fn weights(&self) -> Weights<'_> {
        Weights { input: &self.w_input, recurrent: &self.w_recurrent, bias: &self.bias }
    }

    fn forward(&self) -> Forward {
        kernel::forward(self.dims, &self.x, &self.state0, self.weights(), threads::training_budget())
    }

    fn tensor<const N: usize>(&self, values: Vec<f32>, shape: [usize; N]) -> FloatTensor<B> {
        B::float_from_data(TensorData::new(values, shape), &self.device)
    }
}

/// The autodiff node: its state is the call and what its forward pass saved.
#[derive(Debug)]
struct LstmSequence;

#[derive(Debug, Clone)]
struct Saved<B: Backend> {
    call: HostCall<B>,
    forward: Forward,
}

impl<B: Backend> Backward<B, 5> for LstmSequence {
    type State = Arc<Saved<B>>;

    fn backward(self, ops: Ops<Self::State, 5>, grads: &mut Gradients, _checkpointer: &mut Checkpointer) {
        // The graph holds the only reference once it runs this node; a copy otherwise.
        let Saved { call, forward } = Arc::unwrap_or_clone(ops.state);
        let d = call.dims;
        let d_states = host::<B>(grads.consume::<B>(&ops.node));
        let [x, state0, w_input, w_recurrent, bias] = ops.parents;
        let g = kernel::backward(d, &call.x, &call.state0, call.weights(), forward, &d_states, x.is_some(), threads::training_budget());
        let (h4, s2) = (4 * d.hidden, 2 * d.hidden);
        let outputs = [
            (x, g.x.unwrap_or_default(), vec![d.batch, d.steps, d.input]),
            (state0, g.state0, vec![d.batch, s2]),
            (w_input, g.input, vec![d.input, h4]),
            (w_recurrent, g.recurrent, vec![d.hidden, h4]),
            (bias, g.bias, vec![h4]),
        ];
        for (parent, values, shape) in outputs {
            if let Some(node) = parent {
                grads.register::<B>(node.id, B::float_from_data(TensorData::new(values, shape), &call.device));
            }
        }
    }
}

impl<B: LstmBackend, C: CheckpointStrategy> LstmBackend for Autodiff<B, C> {
    fn lstm_sequence(
        x: FloatTensor<Self>,
        state0: FloatTensor<Self>,
        w_input: FloatTensor<Self>,
        w_recurrent: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let nodes = [x.node(), state0.node(), w_input.node(), w_recurrent.node(), bias.node()];
        match LstmSequence.prepare::<C>(nodes).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let call = HostCall::<B>::read(
                    x.into_primitive(),
                    state0.into_primitive(),
                    w_input.into_primitive(),
                    w_recurrent.into_primitive(),
                    bias.into_primitive(),
                );
                let forward = call.forward();
                let d = call.dims;
                let out = call.tensor(forward.states.clone(), [d.batch, d.steps, 2 * d.hidden]);
                prep.finish(Arc::new(Saved { call, forward }), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(B::lstm_sequence(
                x.into_primitive(),
                state0.into_primitive(),
                w_input.into_primitive(),
                w_recurrent.into_primitive(),
                bias.into_primitive(),
            )),
        }
    }
}

/// The fused layer on the model's tensors: see [`LstmBackend::lstm_sequence`].
pub fn lstm_sequence(x: Tensor<3>, state0: Tensor<2>, w_input: Tensor<2>, w_recurrent: Tensor<2>, bias: Tensor<1>) -> Tensor<3> {
    Tensor::from_dispatch(<Dispatch as LstmBackend>::lstm_sequence(
        x.into_dispatch(),
        state0.into_dispatch(),
        w_input.into_dispatch(),
        w_recurrent.into_dispatch(),
        bias.into_dispatch(),
    ))
}
