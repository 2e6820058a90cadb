//! The per-step products of the fused LSTM: a few batch rows times a weight matrix that
//! stays where it is.
//!
//! A general GEMM packs its right operand on every call; per LSTM step that operand is
//! the same `[H, 4H]` weight matrix, so packing it 200 times per sequence cost more than
//! the arithmetic it arranged. Here the weights are packed once per layer call (once per
//! model when scoring) into [`Panels`] of 64 columns whose rows are contiguous, a block
//! of 4 rows × 64 columns is held in 16 vector accumulators, and each row's operand
//! element is broadcast against a row of the panel. Row-major weights read in place
//! were a strided stream the prefetcher missed: at H 64 (81 kB of weights, more than L1)
//! the product ran at 105 GFLOP/s against 139 for weights that fit.
//!
//! Every output element is one chain of fused multiply-adds over `k` in ascending order,
//! operand after operand, starting from its [`Start`]: the same arithmetic whatever
//! block, tail or instruction set computes it, so the result has the same bits on any
//! x86-64 CPU: AVX-512 blocks where the CPU has them, AVX2 + FMA blocks of 8-lane
//! registers where it has those, and elsewhere one element at a time with `mul_add`,
//! which is correctly rounded in hardware or software alike.

use std::ops::Range;

/// Lanes of one vector accumulator (an AVX-512 register of `f32`).
const LANES: usize = 16;

/// Columns of one panel: the widest block of accumulators.
const PANEL: usize = 4 * LANES;

/// A `[k, n]` weight matrix in panels of [`PANEL`] columns (the last one narrower), each
/// panel's `k` rows contiguous: the order the product reads them in.
#[derive(Debug, Clone, PartialEq)]
pub struct Panels {
    data: Vec<f32>,
    k: usize,
    n: usize,
}

impl Panels {
    /// Packs `w`, `[k, n]` row-major.
    pub fn pack(w: &[f32], k: usize, n: usize) -> Panels {
        assert_eq!(w.len(), k * n, "small_gemm: weights of another shape");
        let mut data = Vec::with_capacity(k * n);
        for c0 in (0..n).step_by(PANEL) {
            let c1 = (c0 + PANEL).min(n);
            (0..k).for_each(|kk| data.extend_from_slice(&w[kk * n + c0..kk * n + c1]));
        }
        Panels { data, k, n }
    }

    /// The panel holding column `col0`, as `(rows of the panel, its width)`; `col0` is
    /// a panel's first column or lies in the last panel.
    #[inline(always)]
    fn panel(&self, col0: usize) -> (&[f32], usize) {
        let start = col0 / PANEL * PANEL;
        (&self.data[start * self.k..], (self.n - start).min(PANEL))
    }
}

/// One left operand and its weights: rows `a[r * a_rs .. r * a_rs + w.k]`.
#[derive(Clone, Copy)]
pub struct Operand<'a> {
    pub a: &'a [f32],
    pub a_rs: usize,
    pub w: &'a Panels,
}

/// What a product's chains start from.
#[derive(Clone, Copy)]
pub enum Start<'a> {
    /// The same `n` values for every row (a bias).
    Row(&'a [f32]),
    /// Zero.
    Zero,
}

impl Start<'_> {
    #[inline(always)]
    fn value(&self, col: usize) -> f32 {
        match self {
            Start::Row(row) => row[col],
            Start::Zero => 0.0,
        }
    }
}

/// `dst[r][0..n] = start + Σ_parts a[r] · w` for `rows` rows, row `r` of `dst` at
/// `r * dst_rs`; every part's weights have `n` columns.
#[inline(always)]
pub fn product(rows: usize, n: usize, dst: &mut [f32], dst_rs: usize, start: Start, parts: &[Operand]) {
    if let Start::Row(row) = start {
        assert!(row.len() >= n, "small_gemm: start row too short");
    }
    for p in parts {
        let k = p.w.k;
        assert!(k == 0 || rows == 0 || (rows - 1) * p.a_rs + k <= p.a.len(), "small_gemm: operand out of bounds");
        assert_eq!(p.w.n, n, "small_gemm: weights of another width");
    }
    if rows == 0 || n == 0 {
        return;
    }
    assert!((rows - 1) * dst_rs + n <= dst.len(), "small_gemm: destination out of bounds");
    // Column blocks outside, rows inside: a panel (k × 64 values) is read from memory
    // once and from L1 for the other rows.
    let mut c = 0;
    while c + PANEL <= n {
        column_block::<4>(rows, c, dst, dst_rs, start, parts);
        c += PANEL;
    }
    match (n - c) / LANES {
        3 => column_block::<3>(rows, c, dst, dst_rs, start, parts),
        2 => column_block::<2>(rows, c, dst, dst_rs, start, parts),
        1 => column_block::<1>(rows, c, dst, dst_rs, start, parts),
        _ => {}
    }
    c += (n - c) / LANES * LANES;
    columns(0..rows, c..n, dst, dst_rs, start, parts);
}

/// `V` vectors of columns from `col0`, every row: blocks of 4 rows, then the rest.
#[inline(always)]
fn column_block<const V: usize>(rows: usize, col0: usize, dst: &mut [f32], dst_rs: usize, start: Start, parts: &[Operand]) {
    let mut r = 0;
    while r + 4 <= rows {
        vector_block::<4, V>(r, col0, dst, dst_rs, start, parts);
        r += 4;
    }
    match rows - r {
        3 => vector_block::<3, V>(r, col0, dst, dst_rs, start, parts),
        2 => vector_block::<2, V>(r, col0, dst, dst_rs, start, parts),
        1 => vector_block::<1, V>(r, col0, dst, dst_rs, start, parts),
        _ => {}
    }
}

/// The columns `cols` of `rows`, one element at a time.
#[inline(always)]
fn columns(rows: Range<usize>, cols: Range<usize>, dst: &mut [f32], dst_rs: usize, start: Start, parts: &[Operand]) {
    for col in cols {
        for r in rows.clone() {
            let mut acc = start.value(col);
            for p in parts {
                let (panel, width) = p.w.panel(col);
                let at = col % PANEL;
                let a = &p.a[r * p.a_rs..r * p.a_rs + p.w.k];
                for (kk, &a) in a.iter().enumerate() {
                    acc = a.mul_add(panel[kk * width + at], acc);
                }
            }
            dst[r * dst_rs + col] = acc;
        }
    }
}

/// `R` rows × `V` vectors of columns from `col0`: in AVX-512 registers where the CPU has
/// them, in AVX2 registers where it has AVX2 and FMA (the compiler does not keep
/// portable accumulators in registers reliably), one element at a time otherwise.
#[inline(always)]
fn vector_block<const R: usize, const V: usize>(row0: usize, col0: usize, dst: &mut [f32], dst_rs: usize, start: Start, parts: &[Operand]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { avx512::block::<R, V>(row0, col0, dst, dst_rs, start, parts) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has AVX2 and FMA.
            return unsafe { avx2::block::<R, V>(row0, col0, dst, dst_rs, start, parts) };
        }
    }
    columns(row0..row0 + R, col0..col0 + V * LANES, dst, dst_rs, start, parts)
}

/// Rows `row0..row0 + R` of an operand's left-hand side, `k` values each, for the vector
/// blocks. A plain loop rather than `array::from_fn`, which was not inlined into them:
/// its array of slices went through memory, a store-forwarding stall per call (6% of
/// batch scoring, perf).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn operand_rows<'a, const R: usize>(p: &Operand<'a>, row0: usize) -> [&'a [f32]; R] {
    let mut a: [&[f32]; R] = [&[]; R];
    for (r, a) in a.iter_mut().enumerate() {
        let at = (row0 + r) * p.a_rs;
        *a = &p.a[at..at + p.w.k];
    }
    a
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{LANES, Operand, Start, operand_rows};
    use std::arch::x86_64::{_mm512_fmadd_ps, _mm512_loadu_ps, _mm512_set1_ps, _mm512_setzero_ps, _mm512_storeu_ps};

    /// See [`super::vector_block`]: 16 accumulators of 16 lanes at most (R 4, V 4), the
    /// weights loaded once per `k` for all R rows.
    #[target_feature(enable = "avx512f")]
    #[allow(clippy::needless_range_loop)] // `kk` indexes every row's operand and the weights
    pub(super) fn block<const R: usize, const V: usize>(
        row0: usize,
        col0: usize,
        dst: &mut [f32],
        dst_rs: usize,
        start: Start,
        parts: &[Operand],
    ) {
        let mut first = [_mm512_setzero_ps(); V];
        if let Start::Row(row) = start {
            for (v, first) in first.iter_mut().enumerate() {
                // SAFETY: the slice holds 16 values.
                *first = unsafe { _mm512_loadu_ps(row[col0 + v * LANES..col0 + (v + 1) * LANES].as_ptr()) };
            }
        }
        let mut acc = [first; R];
        for p in parts {
            let (k, a) = (p.w.k, operand_rows::<R>(p, row0));
            // `col0` is the panel's first column: its rows start at `kk * width`.
            let (panel, width) = p.w.panel(col0);
            for kk in 0..k {
                let w = &panel[kk * width..kk * width + V * LANES];
                let mut wv = [_mm512_setzero_ps(); V];
                for (v, wv) in wv.iter_mut().enumerate() {
                    // SAFETY: `w` holds V·16 values.
                    *wv = unsafe { _mm512_loadu_ps(w[v * LANES..].as_ptr()) };
                }
                let w = wv;
                for r in 0..R {
                    let s = _mm512_set1_ps(a[r][kk]);
                    for v in 0..V {
                        acc[r][v] = _mm512_fmadd_ps(s, w[v], acc[r][v]);
                    }
                }
            }
        }
        for (r, acc) in acc.iter().enumerate() {
            let at = (row0 + r) * dst_rs + col0;
            let row = &mut dst[at..at + V * LANES];
            for (v, acc) in acc.iter().enumerate() {
                // SAFETY: `row` holds V·16 values.
                unsafe { _mm512_storeu_ps(row[v * LANES..].as_mut_ptr(), *acc) };
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{LANES, Operand, Start, operand_rows};
    use std::arch::x86_64::{__m256, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_set1_ps, _mm256_setzero_ps, _mm256_storeu_ps};

    /// Lanes of one AVX2 register of `f32`: two per [`LANES`].
    const HALF: usize = LANES / 2;

    /// See [`super::vector_block`]: the `2V` registers of columns of each row in strips
    /// of `S` registers, `R × S` accumulators each, 8 at most: with a strip's weights and
    /// a broadcast they fit the 16 registers (12 accumulators spilled to the stack,
    /// perf), and 8 chains keep an FMA pipe of 5 cycles' latency busy. One row (the
    /// streaming step) takes strips of 8 registers, 2 rows of 4, 3 and 4 rows of 2. The
    /// chains are the AVX-512 block's, in the same order.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn block<const R: usize, const V: usize>(
        row0: usize,
        col0: usize,
        dst: &mut [f32],
        dst_rs: usize,
        start: Start,
        parts: &[Operand],
    ) {
        let registers = 2 * V;
        let mut reg = 0;
        while R == 1 && reg + 8 <= registers {
            strip::<R, 8>(row0, col0, reg, dst, dst_rs, start, parts);
            reg += 8;
        }
        while R <= 2 && reg + 4 <= registers {
            strip::<R, 4>(row0, col0, reg, dst, dst_rs, start, parts);
            reg += 4;
        }
        while reg + 2 <= registers {
            strip::<R, 2>(row0, col0, reg, dst, dst_rs, start, parts);
            reg += 2;
        }
    }

    /// `S` registers of columns from register `reg` (column `col0 + 8·reg`) of `R` rows;
    /// `col0` is a panel's first column.
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::needless_range_loop)] // `kk` indexes every row's operand and the weights
    fn strip<const R: usize, const S: usize>(
        row0: usize,
        col0: usize,
        reg: usize,
        dst: &mut [f32],
        dst_rs: usize,
        start: Start,
        parts: &[Operand],
    ) {
        let (off, width_s) = (reg * HALF, S * HALF);
        let col = col0 + off;
        let mut first = [_mm256_setzero_ps(); S];
        if let Start::Row(row) = start {
            let row = &row[col..col + width_s];
            for (s, first) in first.iter_mut().enumerate() {
                // SAFETY: `row` holds S·8 values.
                *first = unsafe { _mm256_loadu_ps(row[s * HALF..].as_ptr()) };
            }
        }
        let mut acc: [[__m256; S]; R] = [first; R];
        for p in parts {
            let (k, a) = (p.w.k, operand_rows::<R>(p, row0));
            let (panel, width) = p.w.panel(col0);
            for kk in 0..k {
                let w = &panel[kk * width + off..kk * width + off + width_s];
                let mut wv = [_mm256_setzero_ps(); S];
                for (s, wv) in wv.iter_mut().enumerate() {
                    // SAFETY: `w` holds S·8 values.
                    *wv = unsafe { _mm256_loadu_ps(w[s * HALF..].as_ptr()) };
                }
                for r in 0..R {
                    let b = _mm256_set1_ps(a[r][kk]);
                    for s in 0..S {
                        acc[r][s] = _mm256_fmadd_ps(b, wv[s], acc[r][s]);
                    }
                }
            }
        }
        for (r, acc) in acc.iter().enumerate() {
            let at = (row0 + r) * dst_rs + col;
            let row = &mut dst[at..at + width_s];
            for (s, acc) in acc.iter().enumerate() {
                // SAFETY: `row` holds S·8 values.
                unsafe { _mm256_storeu_ps(row[s * HALF..].as_mut_ptr(), *acc) };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every shape of block and tail, from a bias row and from zero, against a plain
    /// triple loop with the same chain of multiply-adds: equal bits, and the padding
    /// between `dst`'s rows untouched.
    #[test]
    fn blocks_and_tails_compute_the_plain_chain() {
        let value = |i: usize| ((i * 7919 + 13) % 997) as f32 / 997.0 - 0.5;
        for (rows, n, k1, k2) in [
            (1, 1, 1, 0),
            (3, 20, 17, 5),
            (4, 64, 4, 64),
            (16, 256, 17, 64),
            (7, 83, 9, 33),
            (5, 128, 0, 32),
            (2, 48, 10, 3),
            (1, 256, 17, 64),
            (6, 112, 5, 7),
        ] {
            let (a1, a2): (Vec<f32>, Vec<f32>) =
                ((0..rows * (k1 + 3)).map(value).collect(), (0..rows * k2).map(|i| value(i + 5)).collect());
            let (w1, w2): (Vec<f32>, Vec<f32>) =
                ((0..k1 * n).map(|i| value(i + 11)).collect(), (0..k2 * n).map(|i| value(i + 17)).collect());
            let bias: Vec<f32> = (0..n).map(|i| value(i + 29)).collect();
            let (p1, p2) = (Panels::pack(&w1, k1, n), Panels::pack(&w2, k2, n));
            let parts = [Operand { a: &a1, a_rs: k1 + 3, w: &p1 }, Operand { a: &a2, a_rs: k2, w: &p2 }];
            let dst_rs = n + 2;
            let init: Vec<f32> = (0..rows * dst_rs).map(|i| value(i + 23)).collect();
            for (start, first) in [(Start::Row(&bias), bias.clone()), (Start::Zero, vec![0.0; n])] {
                let mut got = init.clone();
                product(rows, n, &mut got, dst_rs, start, &parts);
                let mut want = init.clone();
                for r in 0..rows {
                    for c in 0..n {
                        let mut acc = first[c];
                        for kk in 0..k1 {
                            acc = a1[r * (k1 + 3) + kk].mul_add(w1[kk * n + c], acc);
                        }
                        for kk in 0..k2 {
                            acc = a2[r * k2 + kk].mul_add(w2[kk * n + c], acc);
                        }
                        want[r * dst_rs + c] = acc;
                    }
                }
                assert_eq!(got, want, "rows {rows}, n {n}, k {k1}+{k2}");
            }
        }
    }

    /// Each vector block this CPU can run, called directly rather than as `product`
    /// picks it, gives the element-at-a-time bits.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn every_instruction_set_gives_the_same_bits() {
        let value = |i: usize| ((i * 6007 + 3) % 1009) as f32 / 1009.0 - 0.5;
        let (rows, n, k) = (4, 64, 37);
        let a: Vec<f32> = (0..rows * k).map(value).collect();
        let w = Panels::pack(&(0..k * n).map(|i| value(i + 7)).collect::<Vec<_>>(), k, n);
        let bias: Vec<f32> = (0..n).map(|i| value(i + 19)).collect();
        let parts = [Operand { a: &a, a_rs: k, w: &w }];
        let mut want = vec![0.0; rows * n];
        columns(0..rows, 0..n, &mut want, n, Start::Row(&bias), &parts);
        let mut ran = 0;
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            let mut got = vec![0.0; rows * n];
            // SAFETY: the CPU has AVX2 and FMA.
            unsafe { avx2::block::<4, 4>(0, 0, &mut got, n, Start::Row(&bias), &parts) };
            assert_eq!(got, want, "AVX2, 4 rows");
            let mut got = vec![0.0; rows * n];
            for r in 0..rows {
                // SAFETY: as above.
                unsafe { avx2::block::<1, 4>(r, 0, &mut got, n, Start::Row(&bias), &parts) };
            }
            assert_eq!(got, want, "AVX2, one row at a time");
            ran += 1;
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            let mut got = vec![0.0; rows * n];
            // SAFETY: the CPU has AVX-512F.
            unsafe { avx512::block::<4, 4>(0, 0, &mut got, n, Start::Row(&bias), &parts) };
            assert_eq!(got, want, "AVX-512");
            ran += 1;
        }
        eprintln!("{ran} vector blocks checked");
    }
}
