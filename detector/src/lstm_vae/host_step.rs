//! The LSTM-VAE's inference on the host, with no tensor allocation or operation
//! dispatch. One step mechanism serves the streaming detector (one row) and batch
//! scoring (each chunk's rows): per step, both LSTM cells through the fused kernel's
//! step, the latent mean and the two output heads as one small product each, and the
//! NLL (`gaussian`, training's NLL too); so a stream gets its batch scores' bits. Training
//! stays on burn tensors; the host path reads the same weights and agrees with burn's
//! forward pass within float rounding (tested below and in `tests/detector.rs`).

use burn::nn::Linear;

use super::gaussian::nll_rows_body;
use crate::backend::to_vec;
use crate::error::DetectorError;
use crate::lstm::kernel;
use crate::lstm::small_gemm::{self, Operand, Panels, Start};
use crate::lstm::{FusedLstm, HostWeights, bias_or_zeros};
use crate::multiversion::multiversion;

/// `Linear` layers side by side on the host (`y = x·W + b`, `W [in, out]`), their
/// columns padded with zeros to whole vectors so that the per-step product
/// (`small_gemm`) has no element-at-a-time tail: the latent mean's 3 columns become 16,
/// the output mean's and variance's 17 + 17 become 48.
#[derive(Debug, Clone)]
struct HostHeads {
    /// `[inputs, width]`.
    weight: Panels,
    /// `[width]`.
    bias: Vec<f32>,
    /// The columns, padding included: a multiple of 16.
    width: usize,
}

impl HostHeads {
    fn read(layers: &[&Linear]) -> Result<HostHeads, DetectorError> {
        let mut parts = Vec::with_capacity(layers.len());
        for linear in layers {
            let [inputs, outputs] = linear.weight.dims();
            parts.push((to_vec(linear.weight.val())?, to_vec(bias_or_zeros(linear))?, inputs, outputs));
        }
        let inputs = parts.first().map_or(0, |p| p.2);
        let width = parts.iter().map(|p| p.3).sum::<usize>().div_ceil(LANES) * LANES;
        let mut weight = Vec::with_capacity(inputs * width);
        for i in 0..inputs {
            parts.iter().for_each(|(w, _, _, out)| weight.extend_from_slice(&w[i * out..(i + 1) * out]));
            weight.resize((i + 1) * width, 0.0);
        }
        let mut bias: Vec<f32> = parts.iter().flat_map(|p| p.1.iter().copied()).collect();
        bias.resize(width, 0.0);
        Ok(HostHeads { weight: Panels::pack(&weight, inputs, width), bias, width })
    }

    /// The heads of `rows` inputs `a` (`a_rs` apart) into `out` (`[rows, width]`).
    #[inline(always)]
    fn apply(&self, rows: usize, a: &[f32], a_rs: usize, out: &mut [f32]) {
        let parts = [Operand { a, a_rs, w: &self.weight }];
        small_gemm::product(rows, self.width, out, self.width, Start::Row(&self.bias), &parts);
    }
}

/// Lanes of the vectors the heads are padded to.
const LANES: usize = 16;

/// One LSTM layer's weights on the host.
#[derive(Debug, Clone)]
struct HostLstm {
    weights: kernel::Packed,
    hidden: usize,
}

impl HostLstm {
    fn read(lstm: &FusedLstm) -> Result<HostLstm, DetectorError> {
        let HostWeights { input, recurrent, bias } = lstm.host_weights()?;
        let weights = kernel::Packed::pack(kernel::Weights { input: &input, recurrent: &recurrent, bias: &bias });
        Ok(HostLstm { weights, hidden: lstm.hidden() })
    }

    /// One step of every row from `state` (`[rows, 2H]`, hidden | cell), which it
    /// replaces (through `next`, of the same size), the inputs `x_rs` apart in `x`.
    #[inline(always)]
    fn step(&self, x: &[f32], x_rs: usize, state: &mut Vec<f32>, next: &mut Vec<f32>, gates: &mut [f32]) {
        kernel::step_rows(x, x_rs, state, &self.weights, gates, next);
        std::mem::swap(state, next);
    }
}

/// The LSTM-VAE on the host: its streaming step and batch scoring.
#[derive(Debug, Clone)]
pub(crate) struct HostModel {
    encoder: HostLstm,
    /// The latent mean.
    z_mean: HostHeads,
    decoder: HostLstm,
    /// The output mean, then the raw variance.
    x_heads: HostHeads,
    channels: usize,
    latent: usize,
    min_variance: f32,
}

/// The state of `rows` streams (both layers' hidden | cell) and the buffers a step
/// works in, allocated once.
#[derive(Debug, Clone)]
pub(crate) struct HostState {
    rows: usize,
    encoder: Vec<f32>,
    decoder: Vec<f32>,
    next_encoder: Vec<f32>,
    next_decoder: Vec<f32>,
    gates: Vec<f32>,
    /// `[rows, z_mean.width]`: the latent means, the decoder's input.
    z: Vec<f32>,
    /// `[rows, x_heads.width]`.
    heads: Vec<f32>,
    /// `[rows, channels]` each: the step's observations, output means and raw variances.
    x: Vec<f32>,
    mean: Vec<f32>,
    raw: Vec<f32>,
    score: Vec<f32>,
}

/// What one step gives.
#[derive(Debug, Clone)]
pub(crate) struct HostStep {
    /// -log N(x; mu_x, Sigma_x) with z at its mean.
    pub score: f64,
    /// The latent mean.
    pub z: Vec<f32>,
}

/// `steps` steps of `state`'s rows from `x` (`[rows, steps, channels]`): scores into
/// `scores` (`[rows, steps]`) and latent means into `z` (`[rows, steps, latent]`). Per
/// step, for all rows at once: the encoder, the latent mean, the decoder, both output
/// heads and the NLL, so nothing but the state outlives a step and it all stays in
/// cache.
#[inline(always)]
fn run_steps_body(model: &HostModel, x: &[f32], steps: usize, state: &mut HostState, scores: &mut [f32], z: &mut [f32]) {
    let (rows, d, latent) = (state.rows, model.channels, model.latent);
    let (he, hd) = (model.encoder.hidden, model.decoder.hidden);
    let (z_width, x_width) = (model.z_mean.width, model.x_heads.width);
    for t in 0..steps {
        let s = &mut *state;
        model.encoder.step(&x[t * d..], steps * d, &mut s.encoder, &mut s.next_encoder, &mut s.gates);
        model.z_mean.apply(rows, &s.encoder, 2 * he, &mut s.z);
        model.decoder.step(&s.z, z_width, &mut s.decoder, &mut s.next_decoder, &mut s.gates);
        model.x_heads.apply(rows, &s.decoder, 2 * hd, &mut s.heads);
        for b in 0..rows {
            let (r, heads) = (b * steps + t, &s.heads[b * x_width..]);
            s.x[b * d..(b + 1) * d].copy_from_slice(&x[r * d..(r + 1) * d]);
            s.mean[b * d..(b + 1) * d].copy_from_slice(&heads[..d]);
            s.raw[b * d..(b + 1) * d].copy_from_slice(&heads[d..2 * d]);
            z[r * latent..(r + 1) * latent].copy_from_slice(&s.z[b * z_width..b * z_width + latent]);
        }
        nll_rows_body(&s.x, &s.mean, &mut s.raw, d, model.min_variance, &mut s.score);
        for (b, score) in s.score.iter().enumerate() {
            scores[b * steps + t] = *score;
        }
    }
}

multiversion!(run_steps => run_steps_body(model: &HostModel, x: &[f32], steps: usize, state: &mut HostState, scores: &mut [f32], z: &mut [f32]));

impl HostModel {
    pub(crate) fn read(
        encoder: &FusedLstm,
        z_mean: &Linear,
        decoder: &FusedLstm,
        x_mean: &Linear,
        x_variance: &Linear,
        min_variance: f64,
    ) -> Result<HostModel, DetectorError> {
        let [_, channels] = x_mean.weight.dims();
        let [_, latent] = z_mean.weight.dims();
        Ok(HostModel {
            encoder: HostLstm::read(encoder)?,
            z_mean: HostHeads::read(&[z_mean])?,
            decoder: HostLstm::read(decoder)?,
            x_heads: HostHeads::read(&[x_mean, x_variance])?,
            channels,
            latent,
            min_variance: min_variance as f32,
        })
    }

    /// The zero state of `rows` streams.
    fn state(&self, rows: usize) -> HostState {
        let (he, hd, d) = (self.encoder.hidden, self.decoder.hidden, self.channels);
        HostState {
            rows,
            encoder: vec![0.0; rows * 2 * he],
            decoder: vec![0.0; rows * 2 * hd],
            next_encoder: vec![0.0; rows * 2 * he],
            next_decoder: vec![0.0; rows * 2 * hd],
            gates: vec![0.0; rows * 4 * he.max(hd)],
            z: vec![0.0; rows * self.z_mean.width],
            heads: vec![0.0; rows * self.x_heads.width],
            x: vec![0.0; rows * d],
            mean: vec![0.0; rows * d],
            raw: vec![0.0; rows * d],
            score: vec![0.0; rows],
        }
    }

    /// The zero state of one stream.
    pub(crate) fn initial_state(&self) -> HostState {
        self.state(1)
    }

    /// One preprocessed observation `x`, carrying `state` (of one stream): the batch
    /// path's arithmetic at one row, so a stream gets its batch scores' bits.
    pub(crate) fn step(&self, x: &[f32], state: &mut HostState) -> HostStep {
        let mut score = [0.0f32];
        let mut z = vec![0.0f32; self.latent];
        run_steps(self, x, 1, state, &mut score, &mut z);
        HostStep { score: f64::from(score[0]), z }
    }

    /// Scores (`[batch·steps]`) and latent means (`[batch·steps, latent]`) of `batch`
    /// sequences `x [batch, steps, channels]`, each from zero state.
    ///
    /// The batch is cut into one chunk per thread of the budget (16 to 32 sequences
    /// each), and each chunk runs the whole model on its thread: no step waits for
    /// another thread. A sequence's arithmetic does not depend on the chunk it is in (every
    /// product element is one chain of multiply-adds, every other pass is per row), so
    /// the thread count never changes a bit of the result (tested). Each step reads all
    /// the weights once per chunk: at one thread, chunks of 32 scored 3–4% faster than
    /// chunks of 16, and more rows would push a step's gates out of L1.
    pub(crate) fn score_batch(&self, x: &[f32], batch: usize, steps: usize) -> (Vec<f32>, Vec<f32>) {
        let width = self.channels;
        let threads = crate::lstm::threads::budget();
        let rows = batch.div_ceil(threads).next_multiple_of(4).clamp(kernel::CHUNK_ROWS, 2 * kernel::CHUNK_ROWS);
        let ranges = kernel::chunks_of(batch, rows);
        let mut scores = vec![0.0f32; batch * steps];
        let mut z = vec![0.0f32; batch * steps * self.latent];
        let parts: Vec<_> = ranges
            .iter()
            .cloned()
            .zip(kernel::split_rows(&mut scores, &ranges, steps))
            .zip(kernel::split_rows(&mut z, &ranges, steps * self.latent))
            .collect();
        kernel::run_parallel(parts, threads, |((r, scores), z)| {
            let rows = r.start * steps * width..r.end * steps * width;
            run_steps(self, &x[rows], steps, &mut self.state(r.len()), scores, z);
        });
        (scores, z)
    }
}
