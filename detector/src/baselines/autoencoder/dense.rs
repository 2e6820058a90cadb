//! A stack of dense layers on host buffers, forward and backward, for the AE's fused
//! operation: each layer is burn's `Linear` (product, then bias) with an optional tanh,
//! the products GEMMs, the tanh the LSTM kernel's vectorised one.
//!
//! Layouts (row-major): inputs `[rows, in]`, weights in burn's `Linear` layout
//! `[in, out]`, biases `[out]`.

use crate::lstm::activation;
use crate::lstm::kernel::{column_sums, gemm};
use crate::multiversion::multiversion;

/// One layer's weights and shape.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layer<'a> {
    /// `[inputs, outputs]`.
    pub weight: &'a [f32],
    /// `[outputs]`.
    pub bias: &'a [f32],
    pub inputs: usize,
    pub outputs: usize,
    /// tanh after the bias.
    pub tanh: bool,
}

/// One layer's gradients.
#[derive(Debug)]
pub(crate) struct LayerGrads {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

#[inline(always)]
fn tanh_all_body(values: &mut [f32]) {
    values.iter_mut().for_each(|v| *v = activation::tanh(*v));
}

multiversion!(tanh_all => tanh_all_body(values: &mut [f32]));

/// Every layer's output for `rows` rows of `x`, in order (the last is the stack's).
pub(crate) fn forward(rows: usize, x: &[f32], layers: &[Layer]) -> Vec<Vec<f32>> {
    let mut outputs: Vec<Vec<f32>> = Vec::with_capacity(layers.len());
    for layer in layers {
        let input = outputs.last().map_or(x, Vec::as_slice);
        let mut out = vec![0.0f32; rows * layer.outputs];
        gemm(rows, layer.outputs, layer.inputs, &mut out, layer.outputs, false, (input, layer.inputs, 1), (layer.weight, layer.outputs, 1));
        for row in out.chunks_exact_mut(layer.outputs) {
            row.iter_mut().zip(layer.bias).for_each(|(v, b)| *v += b);
        }
        if layer.tanh {
            tanh_all(&mut out);
        }
        outputs.push(out);
    }
    outputs
}

/// Each layer's gradients, and `x`'s when `need_x`, for `d_out = dL/d(the stack's
/// output)`; `outputs` are [`forward`]'s.
pub(crate) fn backward(
    rows: usize,
    x: &[f32],
    layers: &[Layer],
    outputs: &[Vec<f32>],
    mut d_out: Vec<f32>,
    need_x: bool,
) -> (Vec<LayerGrads>, Option<Vec<f32>>) {
    let mut grads = Vec::with_capacity(layers.len());
    for (i, layer) in layers.iter().enumerate().rev() {
        if layer.tanh {
            d_out.iter_mut().zip(&outputs[i]).for_each(|(d, y)| *d *= 1.0 - y * y);
        }
        let input = if i == 0 { x } else { &outputs[i - 1] };
        let mut weight = vec![0.0f32; layer.inputs * layer.outputs];
        gemm(layer.inputs, layer.outputs, rows, &mut weight, layer.outputs, false, (input, 1, layer.inputs), (&d_out, layer.outputs, 1));
        grads.push(LayerGrads { weight, bias: column_sums(&d_out, layer.outputs) });
        if i > 0 || need_x {
            let mut d_in = vec![0.0f32; rows * layer.inputs];
            gemm(
                rows,
                layer.inputs,
                layer.outputs,
                &mut d_in,
                layer.inputs,
                false,
                (&d_out, layer.outputs, 1),
                (layer.weight, 1, layer.outputs),
            );
            d_out = d_in;
        }
    }
    grads.reverse();
    (grads, need_x.then_some(d_out))
}
