//! The LSTM-VAE's inference on the host, with no tensor allocation or operation
//! dispatch: the streaming detector's step (both LSTM cells through the fused kernel at
//! batch 1, the heads and the NLL as plain loops) and batch scoring (both LSTMs over
//! whole sequences by the fused kernel, each head one product over every step, the NLL
//! per step). Training stays on burn tensors; the host paths read the same weights and
//! agree with each other within float rounding (tested in `tests/detector.rs`).

use burn::nn::Linear;

use super::model::LN_2PI;
use crate::backend::to_vec;
use crate::error::DetectorError;
use crate::lstm::{FusedLstm, HostWeights, bias_or_zeros};
use crate::lstm::kernel::{self, Dims, Weights};

/// A `Linear` on the host: `y = x·W + b`, `W [in, out]`.
#[derive(Debug, Clone)]
struct HostLinear {
    weight: Vec<f32>,
    bias: Vec<f32>,
}

impl HostLinear {
    fn read(linear: &Linear) -> Result<HostLinear, DetectorError> {
        Ok(HostLinear { weight: to_vec(linear.weight.val())?, bias: to_vec(bias_or_zeros(linear))? })
    }

    fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut y = self.bias.clone();
        for (xi, row) in x.iter().zip(self.weight.chunks_exact(y.len())) {
            y.iter_mut().zip(row).for_each(|(y, w)| *y += xi * w);
        }
        y
    }

    /// `rows` inputs of `width` values, `stride` apart in `x`: their outputs, row-major,
    /// in one product.
    fn forward_rows(&self, x: &[f32], stride: usize, width: usize, rows: usize) -> Vec<f32> {
        let out = self.bias.len();
        let mut y: Vec<f32> = self.bias.repeat(rows);
        kernel::gemm(rows, out, width, &mut y, out, true, (x, stride, 1), (&self.weight, out, 1));
        y
    }
}

/// -log N(x; mean, softplus(raw) + min_variance), summed in f64: the terms are a few
/// units each and of both signs.
fn nll(x: &[f32], mean: &[f32], raw: &[f32], min_variance: f32) -> f64 {
    let mut nll = 0.0f64;
    for ((x, m), r) in x.iter().zip(mean).zip(raw) {
        let v = (softplus(*r) + min_variance) as f64;
        let e = (x - m) as f64;
        nll += 0.5 * (e * e / v + v.ln() + LN_2PI);
    }
    nll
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
        *state = kernel::states(d, x, state, self.weights(), 1);
    }

    /// Hidden | cell after every step of `batch` sequences `x [batch, steps, input]` from
    /// zero state, on the thread budget.
    fn sequences(&self, x: &[f32], batch: usize, steps: usize) -> Vec<f32> {
        let d = Dims { batch, steps, input: x.len() / (batch * steps).max(1), hidden: self.hidden };
        kernel::states(d, x, &vec![0.0; batch * 2 * self.hidden], self.weights(), crate::lstm::threads::budget())
    }

    fn weights(&self) -> Weights<'_> {
        let HostWeights { input, recurrent, bias } = &self.weights;
        Weights { input, recurrent, bias }
    }
}

/// The LSTM-VAE on the host: its streaming step and batch scoring.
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
        let nll = nll(x, &mean, &raw, self.min_variance);
        HostStep { score: nll, z }
    }

    /// Scores (`[batch·steps]`) and latent means (`[batch·steps, latent]`) of `batch`
    /// sequences `x [batch, steps, channels]`, each from zero state.
    pub(crate) fn score_batch(&self, x: &[f32], batch: usize, steps: usize) -> (Vec<f32>, Vec<f32>) {
        let rows = batch * steps;
        let width = x.len() / rows.max(1);
        let (he, hd) = (self.encoder.hidden, self.decoder.hidden);
        let encoded = self.encoder.sequences(x, batch, steps);
        let z = self.z_mean.forward_rows(&encoded, 2 * he, he, rows);
        let decoded = self.decoder.sequences(&z, batch, steps);
        let mean = self.x_mean.forward_rows(&decoded, 2 * hd, hd, rows);
        let raw = self.x_variance.forward_rows(&decoded, 2 * hd, hd, rows);
        let scores = (0..rows)
            .map(|r| {
                let at = r * width..(r + 1) * width;
                nll(&x[at.clone()], &mean[at.clone()], &raw[at], self.min_variance) as f32
            })
            .collect();
        (scores, z)
    }
}

/// ln(1 + eˣ), the identity above 20 as burn's softplus.
fn softplus(x: f32) -> f32 {
    if x > 20.0 { x } else { x.exp().ln_1p() }
}
