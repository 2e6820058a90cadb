//! The streaming detector's model step on the host: both LSTM cells through the fused
//! kernel (batch 1, one step), the heads and the NLL as plain loops, with no tensor
//! allocation or operation dispatch per step. Batch scoring stays on burn tensors; the
//! two agree within float rounding (tested in `tests/detector.rs`).

use burn::nn::Linear;

use crate::backend::to_vec;
use crate::error::DetectorError;
use crate::lstm::{FusedLstm, HostWeights};
use crate::lstm::kernel::{self, Dims, Weights};

const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// A `Linear` on the host: `y = x·W + b`, `W [in, out]`.
#[derive(Debug, Clone)]
struct HostLinear {
    weight: Vec<f32>,
    bias: Vec<f32>,
}

impl HostLinear {
    fn read(linear: &Linear) -> Result<HostLinear, DetectorError> {
        let weight = to_vec(linear.weight.val())?;
        let outputs = linear.weight.dims()[1];
        let bias = match &linear.bias {
            Some(b) => to_vec(b.val())?,
            None => vec![0.0; outputs],
        };
        Ok(HostLinear { weight, bias })
    }

    fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut y = self.bias.clone();
        for (xi, row) in x.iter().zip(self.weight.chunks_exact(y.len())) {
            y.iter_mut().zip(row).for_each(|(y, w)| *y += xi * w);
        }
        y
    }
}

/// One LSTM layer's weights on the host.
#[derive(Debug, Clone)]
struct HostLstm {
    weights: HostWeights,
    hidden: usize,
}

impl HostLstm {
    fn read(lstm: &FusedLstm) -> Result<HostLstm, DetectorError> {
        Ok(HostLstm { weights: lstm.host_weights()?, hidden: lstm.hidden() })
    }

    /// One step from `state` (hidden | cell), which it replaces.
    fn step(&self, x: &[f32], state: &mut Vec<f32>) {
        let d = Dims { batch: 1, steps: 1, input: x.len(), hidden: self.hidden };
        let HostWeights { input, recurrent, bias } = &self.weights;
        *state = kernel::states(d, x, state, Weights { input, recurrent, bias }, 1);
    }
}

/// The LSTM-VAE's step path on the host.
#[derive(Debug, Clone)]
pub(crate) struct HostModel {
    encoder: HostLstm,
    z_mean: HostLinear,
    decoder: HostLstm,
    x_mean: HostLinear,
    x_variance: HostLinear,
    min_variance: f32,
}

/// Both layers' hidden | cell.
#[derive(Debug, Clone)]
pub(crate) struct HostState {
    encoder: Vec<f32>,
    decoder: Vec<f32>,
}

/// What one step gives.
#[derive(Debug, Clone)]
pub(crate) struct HostStep {
    /// -log N(x; mu_x, Sigma_x) with z at its mean.
    pub score: f64,
    /// The latent mean.
    pub z: Vec<f32>,
}

impl HostModel {
    pub(crate) fn read(
        encoder: &FusedLstm,
        z_mean: &Linear,
        decoder: &FusedLstm,
        x_mean: &Linear,
        x_variance: &Linear,
        min_variance: f64,
    ) -> Result<HostModel, DetectorError> {
        Ok(HostModel {
            encoder: HostLstm::read(encoder)?,
            z_mean: HostLinear::read(z_mean)?,
            decoder: HostLstm::read(decoder)?,
            x_mean: HostLinear::read(x_mean)?,
            x_variance: HostLinear::read(x_variance)?,
            min_variance: min_variance as f32,
        })
    }

    /// The zero state.
    pub(crate) fn initial_state(&self) -> HostState {
        HostState {
            encoder: vec![0.0; 2 * self.encoder.hidden],
            decoder: vec![0.0; 2 * self.decoder.hidden],
        }
    }

    /// One preprocessed observation `x`, carrying `state`.
    pub(crate) fn step(&self, x: &[f32], state: &mut HostState) -> HostStep {
        self.encoder.step(x, &mut state.encoder);
        let z = self.z_mean.forward(&state.encoder[..self.encoder.hidden]);
        self.decoder.step(&z, &mut state.decoder);
        let hd = &state.decoder[..self.decoder.hidden];
        let mean = self.x_mean.forward(hd);
        let raw = self.x_variance.forward(hd);
        // Summed in f64: the terms are a few units each and of both signs.
        let mut nll = 0.0f64;
        for ((x, m), r) in x.iter().zip(&mean).zip(&raw) {
            let v = (softplus(*r) + self.min_variance) as f64;
            let e = (x - m) as f64;
            nll += 0.5 * (e * e / v + v.ln() + LN_2PI);
        }
        HostStep { score: nll, z }
    }
}

/// ln(1 + eˣ), the identity above 20 as burn's softplus.
fn softplus(x: f32) -> f32 {
    if x > 20.0 { x } else { x.exp().ln_1p() }
}
