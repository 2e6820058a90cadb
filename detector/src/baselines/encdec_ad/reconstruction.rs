//! EncDec-AD's reconstruction on host buffers, forward and backward: the encoder runs
//! over the window, the decoder unrolls from the encoder's last state over zero inputs,
//! and a dense layer reads each decoder step out; the decoder's steps come newest first,
//! so the reconstruction is read back reversed.
//!
//! Both LSTMs are the fused kernel's calls, the dense layer and its gradients are GEMMs;
//! what burn would run as a dozen small operations around the two LSTM nodes (narrow,
//! reshape, the dense layer, flip, subtract) is one pass here.
//!
//! Layouts (row-major): windows `x [B, L, D]`, the error `[B, L, D]`; the dense layer in
//! burn's `Linear` layout, `output [H, D]`, `output_bias [D]`.

use crate::lstm::kernel::{self, Dims, Forward, Weights};

/// Sizes of one call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Shape {
    /// Windows, B.
    pub batch: usize,
    /// Steps per window, L.
    pub window: usize,
    /// Channels, D.
    pub channels: usize,
    /// LSTM units, H.
    pub hidden: usize,
}

impl Shape {
    /// Both LSTMs' sizes: the decoder's inputs are zeros of the channels' width.
    fn lstm(&self) -> Dims {
        Dims { batch: self.batch, steps: self.window, input: self.channels, hidden: self.hidden }
    }

    fn rows(&self) -> usize {
        self.batch * self.window
    }
}

/// The network's weights on the host.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NetWeights<'a> {
    pub encoder: Weights<'a>,
    pub decoder: Weights<'a>,
    /// `[H, D]`.
    pub output: &'a [f32],
    /// `[D]`.
    pub output_bias: &'a [f32],
}

/// What backward needs of a training forward pass.
#[derive(Debug, Clone)]
pub(crate) struct Saved {
    encoder: Forward,
    decoder: Forward,
    /// The encoder's last hidden | cell, the decoder's initial state (`[B, 2H]`).
    summary: Vec<f32>,
}

/// Gradients of one call; an LSTM's as `[input, recurrent, bias]`.
#[derive(Debug)]
pub(crate) struct Grads {
    /// `[B, L, D]`, when asked for.
    pub x: Option<Vec<f32>>,
    pub encoder: [Vec<f32>; 3],
    pub decoder: [Vec<f32>; 3],
    pub output: Vec<f32>,
    pub output_bias: Vec<f32>,
}

/// Reconstruction − `x` (`[B, L, D]`), without keeping anything for backward.
pub(crate) fn error(s: Shape, x: &[f32], w: &NetWeights, threads: usize) -> Vec<f32> {
    let d = s.lstm();
    let encoded = kernel::states(d, x, &vec![0.0; s.batch * 2 * s.hidden], w.encoder, threads);
    let summary = last_states(s, &encoded);
    let decoded = kernel::states(d, &vec![0.0; x.len()], &summary, w.decoder, threads);
    read_out(s, w, &decoded, x)
}

/// [`error`], keeping what [`backward`] needs.
pub(crate) fn error_kept(s: Shape, x: &[f32], w: &NetWeights, threads: usize) -> (Vec<f32>, Saved) {
    let d = s.lstm();
    let encoder = kernel::forward(d, x, &vec![0.0; s.batch * 2 * s.hidden], w.encoder, threads);
    let summary = last_states(s, &encoder.states);
    let decoder = kernel::forward(d, &vec![0.0; x.len()], &summary, w.decoder, threads);
    let error = read_out(s, w, &decoder.states, x);
    (error, Saved { encoder, decoder, summary })
}

/// Each window's hidden | cell after its last step.
fn last_states(s: Shape, states: &[f32]) -> Vec<f32> {
    let s2 = 2 * s.hidden;
    states.chunks_exact(s.window * s2).flat_map(|w| w[(s.window - 1) * s2..].iter().copied()).collect()
}

/// The dense layer over the decoder's hidden states, read back newest step first, minus
/// `x`: burn's `Linear` (product, then bias), `flip` and subtraction, in that order.
fn read_out(s: Shape, w: &NetWeights, decoded: &[f32], x: &[f32]) -> Vec<f32> {
    let (l, c, h) = (s.window, s.channels, s.hidden);
    let mut out = vec![0.0f32; s.rows() * c];
    kernel::gemm(s.rows(), c, h, &mut out, c, false, (decoded, 2 * h, 1), (w.output, c, 1));
    let mut error = vec![0.0f32; out.len()];
    for (b, (window, x)) in error.chunks_exact_mut(l * c).zip(x.chunks_exact(l * c)).enumerate() {
        for (t, (e, x)) in window.chunks_exact_mut(c).zip(x.chunks_exact(c)).enumerate() {
            let y = &out[(b * l + l - 1 - t) * c..][..c];
            for (((e, &y), &bias), &x) in e.iter_mut().zip(y).zip(w.output_bias).zip(x) {
                *e = (y + bias) - x;
            }
        }
    }
    error
}

/// The gradients of a loss with `d_error = dL/d(error)` (`[B, L, D]`); `x`'s only when
/// `need_x`. `saved` is used up, as by [`kernel::backward`].
pub(crate) fn backward(s: Shape, x: &[f32], w: &NetWeights, saved: Saved, d_error: &[f32], need_x: bool, threads: usize) -> Grads {
    let (l, c, h, rows) = (s.window, s.channels, s.hidden, s.rows());
    assert_eq!(d_error.len(), rows * c, "encdec: error gradient size");
    // The error's step t reads the dense layer at step L-1-t.
    let mut d_out = vec![0.0f32; rows * c];
    for (window, d_err) in d_out.chunks_exact_mut(l * c).zip(d_error.chunks_exact(l * c)) {
        for (t, row) in window.chunks_exact_mut(c).enumerate() {
            row.copy_from_slice(&d_err[(l - 1 - t) * c..][..c]);
        }
    }
    let decoded = &saved.decoder.states;
    let mut output = vec![0.0f32; h * c];
    kernel::gemm(h, c, rows, &mut output, c, false, (decoded, 1, 2 * h), (&d_out, c, 1));
    let output_bias = kernel::column_sums(&d_out, c);
    // dL/d(decoder's hidden states): d_out · outputᵀ; the cells' halves stay zero.
    let mut d_decoded = vec![0.0f32; rows * 2 * h];
    kernel::gemm(rows, h, c, &mut d_decoded, 2 * h, false, (&d_out, c, 1), (w.output, 1, c));
    let d = s.lstm();
    let Saved { encoder, decoder, summary } = saved;
    let decoder = kernel::backward(d, &vec![0.0; x.len()], &summary, w.decoder, decoder, &d_decoded, false, threads);
    // The summary is the encoder's last state: its gradient enters there alone.
    let s2 = 2 * h;
    let mut d_encoded = vec![0.0f32; rows * s2];
    for (window, d_summary) in d_encoded.chunks_exact_mut(l * s2).zip(decoder.state0.chunks_exact(s2)) {
        window[(l - 1) * s2..].copy_from_slice(d_summary);
    }
    let encoder = kernel::backward(d, x, &vec![0.0; s.batch * s2], w.encoder, encoder, &d_encoded, need_x, threads);
    let x_grad = encoder.x.map(|mut d_x| {
        d_x.iter_mut().zip(d_error).for_each(|(v, e)| *v -= e);
        d_x
    });
    Grads {
        x: x_grad,
        encoder: [encoder.input, encoder.recurrent, encoder.bias],
        decoder: [decoder.input, decoder.recurrent, decoder.bias],
        output,
        output_bias,
    }
}
