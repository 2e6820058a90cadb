//! The LSTM layer every recurrent detector uses (the LSTM-VAE's encoder and decoder,
//! EncDec-AD's): one burn operation per layer and sequence, with its own backward pass
//! (`extension`), computed by a fused host kernel (`kernel`) on as many threads as the
//! budget allows (`threads`).
//!
//! `FusedLstm::reference` is the same layer written with burn's tensor operations, one
//! step at a time; the tests hold the fused operation to it.

pub mod activation;
// The optional `ndarray` backend is deprecated upstream; the extension still serves it.
#[allow(deprecated)]
pub mod extension;
pub mod kernel;
pub(crate) mod small_gemm;
pub mod threads;

#[cfg(test)]
mod tests;

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::sigmoid;

/// An LSTM layer whose four gates come from one input and one recurrent matrix
/// (input, forget, output, candidate), stored as burn `Linear`s.
#[derive(Module, Debug)]
pub struct FusedLstm {
    /// Input to the 4 gates, with bias.
    input: Linear,
    /// Hidden state to the 4 gates, without bias.
    recurrent: Linear,
    /// Units.
    hidden: usize,
}

/// A layer's weights on the host, in burn's `Linear` layout.
#[derive(Debug, Clone)]
pub struct HostWeights {
    /// `[D, 4H]`.
    pub input: Vec<f32>,
    /// `[H, 4H]`.
    pub recurrent: Vec<f32>,
    /// `[4H]`.
    pub bias: Vec<f32>,
}

/// Hidden | cell of one LSTM for each stream, `[batch, 2 hidden]`.
#[derive(Debug, Clone)]
pub struct LstmCarry {
    state: Tensor<2>,
}

impl LstmCarry {
    /// The zero state for `batch` streams of `units`.
    pub fn zeros(batch: usize, units: usize, device: &Device) -> LstmCarry {
        LstmCarry { state: Tensor::zeros([batch, 2 * units], device) }
    }

    /// The hidden state `[batch, hidden]`.
    pub fn hidden(&self) -> Tensor<2> {
        let units = self.state.dims()[1] / 2;
        self.state.clone().narrow(1, 0, units)
    }
}

impl FusedLstm {
    /// A freshly initialised layer.
    pub fn new(d_input: usize, hidden: usize, device: &Device) -> FusedLstm {
        FusedLstm {
            input: LinearConfig::new(d_input, 4 * hidden).init(device),
            recurrent: LinearConfig::new(hidden, 4 * hidden).with_bias(false).init(device),
            hidden,
        }
    }

    /// Units.
    pub fn hidden(&self) -> usize {
        self.hidden
    }

    fn bias(&self) -> Tensor<1> {
        bias_or_zeros(&self.input)
    }

    /// Hidden | cell after every step `[batch, steps, 2 hidden]` of `x [batch, steps,
    /// d_input]` from `state0 [batch, 2 hidden]`: one fused operation.
    pub fn states(&self, x: Tensor<3>, state0: Tensor<2>) -> Tensor<3> {
        let (input, recurrent, bias) = self.weight_tensors();
        extension::lstm_sequence(x, state0, input, recurrent, bias)
    }

    /// The hidden states `[batch, steps, hidden]` of a whole sequence from zero state.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let [batch, _, _] = x.dims();
        let state0 = Tensor::zeros([batch, 2 * self.hidden], &x.device());
        self.states(x, state0).narrow(2, 0, self.hidden)
    }

    /// One step of `x [batch, d_input]` from `carry`.
    pub fn step(&self, x: Tensor<2>, carry: LstmCarry) -> LstmCarry {
        let [batch, _] = x.dims();
        let states = self.states(x.unsqueeze_dim(1), carry.state);
        LstmCarry { state: states.reshape([batch, 2 * self.hidden]) }
    }

    /// The input weights, the recurrent weights and the bias, as the fused operations
    /// take them (`[D, 4H]`, `[H, 4H]`, `[4H]`).
    pub(crate) fn weight_tensors(&self) -> (Tensor<2>, Tensor<2>, Tensor<1>) {
        (self.input.weight.val(), self.recurrent.weight.val(), self.bias())
    }

    /// [`FusedLstm::states`] by [`reference`](fn@reference), for tests.
    pub fn reference(&self, x: Tensor<3>, state0: Tensor<2>) -> Tensor<3> {
        reference(x, state0, self.input.weight.val(), self.recurrent.weight.val(), self.bias())
    }

    /// The weights on the host, for the streaming kernel.
    pub fn host_weights(&self) -> Result<HostWeights, crate::DetectorError> {
        use crate::backend::to_vec;
        Ok(HostWeights {
            input: to_vec(self.input.weight.val())?,
            recurrent: to_vec(self.recurrent.weight.val())?,
            bias: to_vec(self.bias())?,
        })
    }
}

/// `linear`'s bias, or zeros of its output width when it has none.
pub(crate) fn bias_or_zeros(linear: &Linear) -> Tensor<1> {
    match &linear.bias {
        Some(bias) => bias.val(),
        None => Tensor::zeros([linear.weight.dims()[1]], &linear.weight.device()),
    }
}

/// [`extension::lstm_sequence`] written with burn's tensor operations, one step at a
/// time, with the exact sigmoid and tanh: the reference the fused operation is tested
/// against (today's tensor-op cell).
pub fn reference(x: Tensor<3>, state0: Tensor<2>, w_input: Tensor<2>, w_recurrent: Tensor<2>, bias: Tensor<1>) -> Tensor<3> {
    let h = w_recurrent.dims()[0];
    let mut hidden = state0.clone().narrow(1, 0, h);
    let mut cell = state0.narrow(1, h, h);
    let bias = bias.unsqueeze_dim::<2>(0);
    let mut outputs = Vec::new();
    for x_t in x.iter_dim(1) {
        let gates = x_t.squeeze_dim::<2>(1).matmul(w_input.clone()) + bias.clone() + hidden.matmul(w_recurrent.clone());
        let sig = sigmoid(gates.clone().narrow(1, 0, 3 * h));
        let input = sig.clone().narrow(1, 0, h);
        let forget = sig.clone().narrow(1, h, h);
        let output = sig.narrow(1, 2 * h, h);
        let candidate = gates.narrow(1, 3 * h, h).tanh();
        cell = forget * cell + input * candidate;
        hidden = output * cell.clone().tanh();
        outputs.push(Tensor::cat(vec![hidden.clone(), cell.clone()], 1));
    }
    Tensor::stack(outputs, 1)
}
