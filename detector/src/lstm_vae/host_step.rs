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
use crate::multiversion::multiversion;
use crate::vector_math;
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

/// -log N(x; mean, softplus(raw) + min_variance) of every row of `width` channels
/// (`x`, `mean` and `raw` hold the same rows), into `out`, one per row; `raw` is
/// overwritten. Each channel's term is computed in f32, as burn's forward pass does,
/// with a softplus and a logarithm that vectorise; the terms, a few units each and of
/// both signs, are summed in f64.
#[inline(always)]
fn nll_rows_body(x: &[f32], mean: &[f32], raw: &mut [f32], width: usize, min_variance: f32, out: &mut [f32]) {
    for r in raw.iter_mut() {
        *r = vector_math::softplus(*r) + min_variance;
    }
    for ((v, x), m) in raw.iter_mut().zip(x).zip(mean) {
        let e = x - m;
        *v = e * e / *v + vector_math::ln(*v);
    }
    for (terms, out) in raw.chunks_exact(width).zip(out) {
        *out = (0.5 * (terms.iter().map(|&t| f64::from(t)).sum::<f64>() + width as f64 * LN_2PI)) as f32;
    }
}

multiversion!(nll_rows => nll_rows_body(x: &[f32], mean: &[f32], raw: &mut [f32], width: usize, min_variance: f32, out: &mut [f32]));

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
    /// zero state, on the calling thread.
    fn sequences(&self, x: &[f32], batch: usize, steps: usize) -> Vec<f32> {
        let d = Dims { batch, steps, input: x.len() / (batch * steps).max(1), hidden: self.hidden };
        kernel::states(d, x, &vec![0.0; batch * 2 * self.hidden], self.weights(), 1)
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
        let mut raw = self.x_variance.forward(hd);
        let mut score = [0.0f32];
        nll_rows(x, &mean, &mut raw, x.len(), self.min_variance, &mut score);
        HostStep { score: f64::from(score[0]), z }
    }

    /// Scores (`[batch·steps]`) and latent means (`[batch·steps, latent]`) of `batch`
    /// sequences `x [batch, steps, channels]`, each from zero state.
    ///
    /// The batch is cut into chunks of [`kernel::CHUNK_ROWS`] sequences, by its size
    /// alone, and each chunk runs the whole model (both LSTMs, the heads, the NLL) on one
    /// thread of the budget: no step waits for another thread, the serial heads and NLL
    /// are shared out too, and the thread count never changes a bit of the result.
    pub(crate) fn score_batch(&self, x: &[f32], batch: usize, steps: usize) -> (Vec<f32>, Vec<f32>) {
        let width = x.len() / (batch * steps).max(1);
        let latent = self.z_mean.bias.len();
        let ranges = kernel::chunks(batch);
        let mut scores = vec![0.0f32; batch * steps];
        let mut z = vec![0.0f32; batch * steps * latent];
        let parts: Vec<_> = ranges
            .iter()
            .cloned()
            .zip(kernel::split_rows(&mut scores, &ranges, steps))
            .zip(kernel::split_rows(&mut z, &ranges, steps * latent))
            .collect();
        kernel::run_parallel(parts, crate::lstm::threads::budget(), |((r, scores), z)| {
            let rows = r.start * steps * width..r.end * steps * width;
            self.score_chunk(&x[rows], r.len(), steps, scores, z);
        });
        (scores, z)
    }

    /// [`Self::score_batch`] of one chunk on the calling thread, into `scores` and `z`.
    fn score_chunk(&self, x: &[f32], batch: usize, steps: usize, scores: &mut [f32], z: &mut [f32]) {
        let rows = batch * steps;
        let width = x.len() / rows.max(1);
        let (he, hd) = (self.encoder.hidden, self.decoder.hidden);
        let encoded = self.encoder.sequences(x, batch, steps);
        z.copy_from_slice(&self.z_mean.forward_rows(&encoded, 2 * he, he, rows));
        let decoded = self.decoder.sequences(z, batch, steps);
        let mean = self.x_mean.forward_rows(&decoded, 2 * hd, hd, rows);
        let mut raw = self.x_variance.forward_rows(&decoded, 2 * hd, hd, rows);
        nll_rows(x, &mean, &mut raw, width, self.min_variance, scores);
    }
}

