//! The fused LSTM on host `f32` buffers: a whole layer over a whole sequence, forward and
//! backward, for any backend that can hand over its data.
//!
//! Forward: per step (`gate_products`), the input and recurrent products of the chunk's
//! rows in one pass over weights packed once per call (`small_gemm::Panels`), then one
//! pass (`cell_forward`) computes the four gates, the cell and the output, written
//! straight into the output. Training keeps every step's gates for backward; [`states`]
//! keeps one step's, in cache. The LSTM-VAE's host scoring and streaming step through
//! `step_rows` themselves, with weights packed once per model.
//! Backward: BPTT by hand, one pass per step for the gate gradients and one small product
//! for the recurrent dh; the weight gradients are merged GEMMs (`gemm`) after the loop.
//!
//! Layouts (row-major): input `x [B, T, D]`; initial state `[B, 2H]` (hidden | cell);
//! output `[B, T, 2H]` (hidden | cell per step); weights as burn's `Linear` stores them,
//! `input [D, 4H]`, `recurrent [H, 4H]`, `bias [4H]`, gate order input, forget, output,
//! candidate.
//!
//! The batch is cut into chunks of [`CHUNK_ROWS`] rows; each chunk runs the whole
//! sequence on one thread (no per-step synchronisation) and chunk gradients are summed in
//! chunk order, so the thread count never changes a bit of the result.

use std::ops::Range;

use super::activation::{sigmoid, tanh};
use super::small_gemm::{self, Operand, Panels, Start};
use crate::multiversion::multiversion;

/// Rows of the batch one thread carries through the whole sequence.
pub const CHUNK_ROWS: usize = 16;

/// Sizes of one LSTM call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dims {
    /// B.
    pub batch: usize,
    /// T.
    pub steps: usize,
    /// D.
    pub input: usize,
    /// H.
    pub hidden: usize,
}

impl Dims {
    fn gates(&self) -> usize {
        4 * self.hidden
    }

    fn state(&self) -> usize {
        2 * self.hidden
    }
}

/// Weights in burn's `Linear` layout (`[in, out]`, row-major).
#[derive(Debug, Clone, Copy)]
pub struct Weights<'a> {
    /// `[D, 4H]`.
    pub input: &'a [f32],
    /// `[H, 4H]`.
    pub recurrent: &'a [f32],
    /// `[4H]`.
    pub bias: &'a [f32],
}

/// What a forward pass returns and backward needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Forward {
    /// `[B, T, 2H]`: hidden | cell after each step.
    pub states: Vec<f32>,
    /// The activated gates (input, forget, output, candidate), one buffer per chunk of
    /// [`CHUNK_ROWS`] batch rows, step-major (`[T, rows, 4H]`), so that each step's rows
    /// are contiguous.
    pub gates: Vec<Vec<f32>>,
}

/// Gradients of one call.
#[derive(Debug, Clone, PartialEq)]
pub struct Grads {
    /// `[B, T, D]`, when asked for.
    pub x: Option<Vec<f32>>,
    /// `[B, 2H]`.
    pub state0: Vec<f32>,
    /// `[D, 4H]`.
    pub input: Vec<f32>,
    /// `[H, 4H]`.
    pub recurrent: Vec<f32>,
    /// `[4H]`.
    pub bias: Vec<f32>,
}

/// The batch rows of each chunk, in order.
pub(crate) fn chunks(batch: usize) -> Vec<Range<usize>> {
    chunks_of(batch, CHUNK_ROWS)
}

/// `0..batch` in pieces of `rows` (the last one shorter), in order.
pub(crate) fn chunks_of(batch: usize, rows: usize) -> Vec<Range<usize>> {
    (0..batch.div_ceil(rows)).map(|k| k * rows..((k + 1) * rows).min(batch)).collect()
}

/// `buf` cut into one mutable piece per chunk, `row_len` values per batch row.
pub(crate) fn split_rows<'a>(mut buf: &'a mut [f32], ranges: &[Range<usize>], row_len: usize) -> Vec<&'a mut [f32]> {
    let mut out = Vec::with_capacity(ranges.len());
    for r in ranges {
        let (head, tail) = buf.split_at_mut(r.len() * row_len);
        out.push(head);
        buf = tail;
    }
    out
}

/// Runs `work` on every part, on up to `threads` threads.
pub(crate) fn run_parallel<P: Send>(parts: Vec<P>, threads: usize, work: impl Fn(P) + Sync) {
    let threads = threads.clamp(1, parts.len().max(1));
    if threads == 1 {
        parts.into_iter().for_each(&work);
        return;
    }
    let mut lanes: Vec<Vec<P>> = (0..threads).map(|_| Vec::new()).collect();
    for (i, part) in parts.into_iter().enumerate() {
        lanes[i % threads].push(part);
    }
    // rayon's threads persist between calls (a thread spawned per call measured slower
    // than one thread: each new thread starts cold, with its own GEMM packing buffers).
    // The calling thread takes the first lane itself (`in_place_scope`): `rayon::scope`
    // from outside the pool hands the whole closure to a pool thread and sleeps, so
    // training's 2-thread steps paid two wake-ups per call, the caller's cache went cold
    // for the states it reads next, and the spawned lane was often run by the same pool
    // thread after its own (perf: 2 threads took 1.8x the time of 1 at T 140).
    let work = &work;
    rayon::in_place_scope(|scope| {
        let mut lanes = lanes.into_iter();
        let mine = lanes.next();
        for lane in lanes {
            scope.spawn(move |_| lane.into_iter().for_each(work));
        }
        mine.into_iter().flatten().for_each(work);
    });
}

/// `dst[m×n] (+)= lhs[m×k] · rhs[k×n]`, each operand given by its row and column strides
/// (`dst`'s columns are contiguous). Bounds are checked here so the call below is sound.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    accumulate: bool,
    lhs: (&[f32], usize, usize),
    rhs: (&[f32], usize, usize),
) {
    if m == 0 || n == 0 {
        return;
    }
    let last = |rs: usize, cs: usize, rows: usize, cols: usize| (rows - 1) * rs + (cols - 1) * cs;
    assert!(last(dst_rs, 1, m, n) < dst.len(), "gemm: destination out of bounds");
    if k == 0 {
        if !accumulate {
            (0..m).for_each(|i| dst[i * dst_rs..i * dst_rs + n].fill(0.0));
        }
        return;
    }
    let ((a, a_rs, a_cs), (b, b_rs, b_cs)) = (lhs, rhs);
    assert!(last(a_rs, a_cs, m, k) < a.len(), "gemm: left operand out of bounds");
    assert!(last(b_rs, b_cs, k, n) < b.len(), "gemm: right operand out of bounds");
    // SAFETY: every element addressed through the strides lies inside its slice (checked
    // above), `dst` is borrowed mutably and does not alias the operands.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            dst_rs as isize,
            accumulate,
            a.as_ptr(),
            a_cs as isize,
            a_rs as isize,
            b.as_ptr(),
            b_cs as isize,
            b_rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// The sum of `matrix`'s rows (`width` values each), added up in row order: a bias
/// gradient.
pub(crate) fn column_sums(matrix: &[f32], width: usize) -> Vec<f32> {
    let mut sums = vec![0.0f32; width];
    for row in matrix.chunks_exact(width) {
        sums.iter_mut().zip(row).for_each(|(acc, v)| *acc += v);
    }
    sums
}

/// One row's step: activates `gates` in place and writes hidden | cell to `out`.
/// Every slice is cut to exactly `h` first, so the loops have no bounds checks and
/// vectorise.
#[inline(always)]
fn cell_forward(gates: &mut [f32], c_prev: &[f32], out: &mut [f32]) {
    let h = c_prev.len();
    let (sig, cand) = gates[..4 * h].split_at_mut(3 * h);
    sig.iter_mut().for_each(|v| *v = sigmoid(*v));
    cand.iter_mut().for_each(|v| *v = tanh(*v));
    let (input, forget, output) = (&sig[..h], &sig[h..2 * h], &sig[2 * h..3 * h]);
    let (hidden, cell) = out[..2 * h].split_at_mut(h);
    let (cand, c_prev) = (&cand[..h], &c_prev[..h]);
    for j in 0..h {
        let c = forget[j] * c_prev[j] + input[j] * cand[j];
        cell[j] = c;
        hidden[j] = output[j] * tanh(c);
    }
}

/// One row's gate gradients at one step, written over its activated gates (each
/// position is read before it is written). `dh` and `dc` carry the gradients from step
/// t+1 in and leave with `dc` for step t-1 (`dh` is rewritten by the caller's product).
#[inline(always)]
fn cell_backward(gates: &mut [f32], cell: &[f32], c_prev: &[f32], d_out: &[f32], dh: &[f32], dc: &mut [f32]) {
    let h = cell.len();
    let (d_input, rest) = gates[..4 * h].split_at_mut(h);
    let (d_forget, rest) = rest.split_at_mut(h);
    let (d_output, d_cand) = rest.split_at_mut(h);
    let (d_forget, d_output, d_cand) = (&mut d_forget[..h], &mut d_output[..h], &mut d_cand[..h]);
    let (d_hidden, d_cell) = (&d_out[..h], &d_out[h..2 * h]);
    let (c_prev, dh, dc) = (&c_prev[..h], &dh[..h], &mut dc[..h]);
    for j in 0..h {
        let (i, f, o, g) = (d_input[j], d_forget[j], d_output[j], d_cand[j]);
        let dh_j = dh[j] + d_hidden[j];
        let tc = tanh(cell[j]);
        let dc_j = dc[j] + d_cell[j] + dh_j * o * (1.0 - tc * tc);
        d_input[j] = dc_j * g * i * (1.0 - i);
        d_forget[j] = dc_j * c_prev[j] * f * (1.0 - f);
        d_output[j] = dh_j * tc * o * (1.0 - o);
        d_cand[j] = dc_j * i * (1.0 - g * g);
        dc[j] = dc_j * f;
    }
}

/// A layer's weights packed for the per-step products: once per layer call in training,
/// once per model for scoring.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Packed {
    input: Panels,
    recurrent: Panels,
    bias: Vec<f32>,
}

impl Packed {
    pub(crate) fn pack(w: Weights) -> Packed {
        let (g4, h) = (w.bias.len(), w.bias.len() / 4);
        let d = w.input.len() / g4.max(1);
        Packed { input: Panels::pack(w.input, d, g4), recurrent: Panels::pack(w.recurrent, h, g4), bias: w.bias.to_vec() }
    }
}

/// The gates of one step of `rows` rows, into `gates` (`[rows, 4H]`): they start at the
/// bias and take the input product of `x`'s rows (`x_rs` apart, `D` values each) and
/// the recurrent product of the hidden halves of the previous states (`prev_rs` apart)
/// in one pass over the weights. Every forward pass steps through this and
/// [`cell_forward`], training's, scoring's and the streaming detector's, so they share
/// their bits.
#[inline(always)]
fn gate_products(x: &[f32], x_rs: usize, prev: &[f32], prev_rs: usize, rows: usize, w: &Packed, gates: &mut [f32]) {
    let g4 = w.bias.len();
    let parts = [Operand { a: x, a_rs: x_rs, w: &w.input }, Operand { a: prev, a_rs: prev_rs, w: &w.recurrent }];
    small_gemm::product(rows, g4, &mut gates[..rows * g4], g4, Start::Row(&w.bias), &parts);
}

/// One step of `rows` rows from `prev` to `next` (both `[rows, 2H]`, hidden | cell):
/// [`gate_products`], then one pass per row activates the gates and writes the new
/// state.
#[inline(always)]
pub(crate) fn step_rows(x: &[f32], x_rs: usize, prev: &[f32], w: &Packed, gates: &mut [f32], next: &mut [f32]) {
    let (g4, h) = (w.bias.len(), w.bias.len() / 4);
    let rows = prev.len() / (2 * h).max(1);
    gate_products(x, x_rs, prev, 2 * h, rows, w, gates);
    for ((g, prev), next) in gates[..rows * g4].chunks_exact_mut(g4).zip(prev.chunks_exact(2 * h)).zip(next.chunks_exact_mut(2 * h)) {
        cell_forward(g, &prev[h..], next);
    }
}

/// One chunk's whole sequence, each step's states written straight into `states`
/// (`[rows, T, 2H]`) and the next step's products reading them there. Scoring keeps
/// one step's gates in `scratch` (`[rows, 4H]`); training writes each step's straight
/// into `kept` (`[T, rows, 4H]`), for backward.
#[inline(always)]
fn forward_chunk_body(
    d: Dims,
    x: &[f32],
    state0: &[f32],
    w: &Packed,
    states: &mut [f32],
    scratch: &mut [f32],
    mut kept: Option<&mut Vec<f32>>,
) {
    let (t_len, s2, h, g4) = (d.steps, d.state(), d.hidden, d.gates());
    let rows = state0.len() / s2;
    let step_gates = rows * g4;
    for t in 0..t_len {
        let gates = match kept.as_deref_mut() {
            // Grown a step at a time: its zeros are written in cache, just before the
            // product overwrites them, instead of a pass over the whole buffer first.
            Some(kept) => {
                kept.resize((t + 1) * step_gates, 0.0);
                &mut kept[t * step_gates..]
            }
            None => &mut scratch[..step_gates],
        };
        // The state before: the initial one, or this chunk's at step t-1, rows T·2H apart.
        let (prev, prev_rs) = if t == 0 { (state0, s2) } else { (&states[(t - 1) * s2..], t_len * s2) };
        gate_products(&x[t * d.input..], t_len * d.input, prev, prev_rs, rows, w, gates);
        for (b, g) in gates[..step_gates].chunks_exact_mut(g4).enumerate() {
            let at = (b * t_len + t) * s2;
            let (before, after) = states.split_at_mut(at);
            let c_prev = if t == 0 { &state0[b * s2 + h..(b + 1) * s2] } else { &before[at - s2 + h..at] };
            cell_forward(g, c_prev, &mut after[..s2]);
        }
    }
}

multiversion!(forward_chunk => forward_chunk_body(d: Dims, x: &[f32], state0: &[f32], w: &Packed, states: &mut [f32], scratch: &mut [f32], kept: Option<&mut Vec<f32>>));

/// One chunk's weight gradients, summed over chunks afterwards.
struct WeightGrads {
    /// `[D + H, 4H]`: the input weights' rows, then the recurrent weights'.
    stacked: Vec<f32>,
    bias: Vec<f32>,
}

impl WeightGrads {
    fn zeros(d: Dims) -> WeightGrads {
        WeightGrads { stacked: vec![0.0; (d.input + d.hidden) * d.gates()], bias: vec![0.0; d.gates()] }
    }
}

/// One chunk's borrowed inputs for backward.
#[derive(Clone, Copy)]
struct ChunkIn<'a> {
    x: &'a [f32],
    state0: &'a [f32],
    states: &'a [f32],
    d_states: &'a [f32],
}

/// Backpropagation through time over one chunk: turns `gates` (the activated gates of
/// every step, `[T, rows, 4H]`) into their pre-activation gradients in place, and fills
/// `d_state0`.
#[inline(always)]
fn bptt(d: Dims, recurrent_t: &Panels, c: ChunkIn, d_state0: &mut [f32], gates: &mut [f32]) {
    let (t_len, h, g4, s2) = (d.steps, d.hidden, d.gates(), d.state());
    let rows = c.state0.len() / s2;
    let mut dh = vec![0.0f32; rows * h];
    let mut dc = vec![0.0f32; rows * h];
    for t in (0..t_len).rev() {
        let d_gates_t = &mut gates[t * rows * g4..(t + 1) * rows * g4];
        for (b, d_g) in d_gates_t.chunks_exact_mut(g4).enumerate() {
            let r = b * t_len + t;
            let c_prev = if t == 0 { &c.state0[b * s2 + h..(b + 1) * s2] } else { &c.states[(r - 1) * s2 + h..r * s2] };
            let (cell, d_out) = (&c.states[r * s2 + h..(r + 1) * s2], &c.d_states[r * s2..(r + 1) * s2]);
            cell_backward(d_g, cell, c_prev, d_out, &dh[b * h..(b + 1) * h], &mut dc[b * h..(b + 1) * h]);
        }
        // dL/dh of the step before (of the initial state at t = 0): dG_t · W_hhᵀ.
        small_gemm::product(rows, h, &mut dh, h, Start::Zero, &[Operand { a: d_gates_t, a_rs: g4, w: recurrent_t }]);
    }
    for b in 0..rows {
        d_state0[b * s2..b * s2 + h].copy_from_slice(&dh[b * h..(b + 1) * h]);
        d_state0[b * s2 + h..(b + 1) * s2].copy_from_slice(&dc[b * h..(b + 1) * h]);
    }
}

/// The weight gradients of one chunk as merged products over all its steps, and the
/// input gradient when asked for.
#[inline(always)]
fn products(d: Dims, w: Weights, c: ChunkIn, d_gates: &[f32], inputs: &mut Vec<f32>, d_x: Option<&mut [f32]>, out: &mut WeightGrads) {
    let (t_len, h, g4, s2) = (d.steps, d.hidden, d.gates(), d.state());
    let (rows, k) = (c.state0.len() / s2, d.input + d.hidden);
    // Each step's gate gradients pair with that step's input and the hidden state before
    // it (the initial state's at t = 0): gathered step-major like the gates, one
    // `[rows·T, D + H]` matrix, so both weight gradients are one GEMM. Appended row by
    // row, so that no pass zeroes it first.
    inputs.clear();
    for i in 0..rows * t_len {
        let (t, b) = (i / rows, i % rows);
        let h_prev = if t == 0 { &c.state0[b * s2..] } else { &c.states[(b * t_len + t - 1) * s2..] };
        inputs.extend_from_slice(&c.x[(b * t_len + t) * d.input..(b * t_len + t + 1) * d.input]);
        inputs.extend_from_slice(&h_prev[..h]);
    }
    let WeightGrads { stacked, bias } = out;
    gemm(k, g4, rows * t_len, stacked, g4, false, (inputs, 1, k), (d_gates, g4, 1));
    *bias = column_sums(d_gates, g4);
    if let Some(d_x) = d_x {
        // dG · W_ihᵀ, step-major into the gathered rows (no longer needed), then back to
        // the batch-major input's layout.
        gemm(rows * t_len, d.input, g4, inputs, k, false, (d_gates, g4, 1), (w.input, 1, g4));
        for (i, src) in inputs.chunks_exact(k).enumerate() {
            let (t, b) = (i / rows, i % rows);
            d_x[(b * t_len + t) * d.input..(b * t_len + t + 1) * d.input].copy_from_slice(&src[..d.input]);
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn backward_chunk_body(
    d: Dims,
    w: Weights,
    recurrent_t: &Panels,
    c: ChunkIn,
    d_x: Option<&mut [f32]>,
    d_state0: &mut [f32],
    gates: &mut [f32],
    inputs: &mut Vec<f32>,
    out: &mut WeightGrads,
) {
    bptt(d, recurrent_t, c, d_state0, gates);
    products(d, w, c, gates, inputs, d_x, out);
}

multiversion!(backward_chunk => backward_chunk_body(d: Dims, w: Weights, recurrent_t: &Panels, c: ChunkIn, d_x: Option<&mut [f32]>, d_state0: &mut [f32], gates: &mut [f32], inputs: &mut Vec<f32>, out: &mut WeightGrads));

fn check_sizes(d: Dims, x: &[f32], state0: &[f32], w: Weights) {
    let (g4, s2) = (d.gates(), d.state());
    assert_eq!(x.len(), d.batch * d.steps * d.input, "lstm: input size");
    assert_eq!(state0.len(), d.batch * s2, "lstm: initial state size");
    assert_eq!(w.input.len(), d.input * g4, "lstm: input weight size");
    assert_eq!(w.recurrent.len(), d.hidden * g4, "lstm: recurrent weight size");
    assert_eq!(w.bias.len(), g4, "lstm: bias size");
}

/// Runs the layer over the sequence from `state0` on up to `threads` threads, keeping
/// the gates for [`backward`].
pub fn forward(d: Dims, x: &[f32], state0: &[f32], w: Weights, threads: usize) -> Forward {
    let mut gates: Vec<Vec<f32>> = chunks(d.batch).iter().map(|r| Vec::with_capacity(r.len() * d.steps * d.gates())).collect();
    let states = run_forward(d, x, state0, w, threads, Some(&mut gates));
    Forward { states, gates }
}

/// Hidden | cell after every step (`[B, T, 2H]`) without keeping the gates: scoring,
/// where nothing is differentiated.
pub fn states(d: Dims, x: &[f32], state0: &[f32], w: Weights, threads: usize) -> Vec<f32> {
    run_forward(d, x, state0, w, threads, None)
}

/// Both forward passes: `kept` receives each chunk's gates when given.
fn run_forward(d: Dims, x: &[f32], state0: &[f32], w: Weights, threads: usize, kept: Option<&mut Vec<Vec<f32>>>) -> Vec<f32> {
    check_sizes(d, x, state0, w);
    let s2 = d.state();
    // Allocated here, on the calling thread (see `backward`).
    let mut states = vec![0.0f32; d.batch * d.steps * s2];
    let mut scratch = vec![0.0f32; d.batch * d.gates()];
    let ranges = chunks(d.batch);
    let w = &Packed::pack(w);
    let kept: Vec<Option<&mut Vec<f32>>> = match kept {
        Some(kept) => kept.iter_mut().map(Some).collect(),
        None => ranges.iter().map(|_| None).collect(),
    };
    let parts: Vec<_> = ranges
        .iter()
        .zip(split_rows(&mut states, &ranges, d.steps * s2))
        .zip(split_rows(&mut scratch, &ranges, d.gates()))
        .zip(kept)
        .map(|(((r, s), g), k)| (r.clone(), s, g, k))
        .collect();
    run_parallel(parts, threads, |(r, s, g, k)| {
        let x = &x[r.start * d.steps * d.input..r.end * d.steps * d.input];
        forward_chunk(d, x, &state0[r.start * s2..r.end * s2], w, s, g, k);
    });
    states
}

/// The gradients of a loss with `d_states = dL/d(forward's states)` (`[B, T, 2H]`);
/// the input's only when `need_x`. `saved` is used up: its gates become their
/// gradients in place.
#[allow(clippy::too_many_arguments)]
pub fn backward(d: Dims, x: &[f32], state0: &[f32], w: Weights, saved: Forward, d_states: &[f32], need_x: bool, threads: usize) -> Grads {
    check_sizes(d, x, state0, w);
    let (t_len, g4, s2) = (d.steps, d.gates(), d.state());
    assert_eq!(d_states.len(), d.batch * t_len * s2, "lstm: output gradient size");
    let ranges = chunks(d.batch);
    assert!(
        saved.gates.len() == ranges.len() && saved.gates.iter().zip(&ranges).all(|(g, r)| g.len() == r.len() * t_len * g4),
        "lstm: saved gates of another call"
    );
    // W_hhᵀ `[4H, H]`, so the per-step dh product reads its weights row by row.
    let mut recurrent_t = vec![0.0f32; d.hidden * g4];
    for (j, row) in w.recurrent.chunks_exact(g4).enumerate() {
        row.iter().enumerate().for_each(|(g, &v)| recurrent_t[g * d.hidden + j] = v);
    }
    let recurrent_t = Panels::pack(&recurrent_t, g4, d.hidden);
    let mut d_x = need_x.then(|| vec![0.0f32; x.len()]);
    let mut d_state0 = vec![0.0f32; state0.len()];
    // Every buffer is allocated here, on the calling thread: page faults of fresh memory
    // in worker threads serialise on the process's memory map and cost the second thread.
    let Forward { states, mut gates } = saved;
    let mut inputs: Vec<Vec<f32>> = ranges.iter().map(|r| Vec::with_capacity(r.len() * t_len * (d.input + d.hidden))).collect();
    let mut partials: Vec<WeightGrads> = ranges.iter().map(|_| WeightGrads::zeros(d)).collect();
    let d_x_parts: Vec<Option<&mut [f32]>> = match d_x.as_mut() {
        Some(buf) => split_rows(buf, &ranges, t_len * d.input).into_iter().map(Some).collect(),
        None => ranges.iter().map(|_| None).collect(),
    };
    let parts: Vec<_> = ranges
        .iter()
        .zip(d_x_parts)
        .zip(split_rows(&mut d_state0, &ranges, s2))
        .zip(gates.iter_mut())
        .zip(inputs.iter_mut())
        .zip(partials.iter_mut())
        .map(|(((((r, dx), ds), dg), hp), out)| (r.clone(), dx, ds, dg, hp, out))
        .collect();
    run_parallel(parts, threads, |(r, dx, ds, dg, hp, out)| {
        let rows = |per_row: usize| r.start * per_row..r.end * per_row;
        let c = ChunkIn {
            x: &x[rows(t_len * d.input)],
            state0: &state0[rows(s2)],
            states: &states[rows(t_len * s2)],
            d_states: &d_states[rows(t_len * s2)],
        };
        backward_chunk(d, w, &recurrent_t, c, dx, ds, dg, hp, out);
    });
    // Chunk order, whichever thread made them.
    let mut partials = partials.into_iter();
    let mut sum = partials.next().unwrap_or_else(|| WeightGrads::zeros(d));
    for part in partials {
        for (a, p) in [(&mut sum.stacked, &part.stacked), (&mut sum.bias, &part.bias)] {
            a.iter_mut().zip(p).for_each(|(a, p)| *a += p);
        }
    }
    let recurrent = sum.stacked.split_off(d.input * g4);
    Grads { x: d_x, state0: d_state0, input: sum.stacked, recurrent, bias: sum.bias }
}
