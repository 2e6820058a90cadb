//! The fused LSTM against the tensor-op reference: outputs, every gradient, a finite
//! difference check, and thread-count independence.

use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::activation::TANH_MAX_ERROR;
use super::extension::lstm_sequence;
use super::kernel::{self, Dims, Weights};
use super::reference;
use crate::backend;

fn random(rng: &mut ChaCha8Rng, n: usize, scale: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

/// One random problem: input, state, weights, and the loss weights on the outputs.
struct Case {
    d: Dims,
    x: Vec<f32>,
    state0: Vec<f32>,
    w_input: Vec<f32>,
    w_recurrent: Vec<f32>,
    bias: Vec<f32>,
    loss_weights: Vec<f32>,
}

impl Case {
    fn new(seed: u64, batch: usize, steps: usize, input: usize, hidden: usize) -> Case {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d = Dims { batch, steps, input, hidden };
        let g4 = 4 * hidden;
        Case {
            d,
            x: random(&mut rng, batch * steps * input, 1.5),
            state0: random(&mut rng, batch * 2 * hidden, 0.8),
            w_input: random(&mut rng, input * g4, 0.7),
            w_recurrent: random(&mut rng, hidden * g4, 0.5),
            bias: random(&mut rng, g4, 0.5),
            loss_weights: random(&mut rng, batch * steps * 2 * hidden, 1.0),
        }
    }

    fn forward(&self, threads: usize) -> kernel::Forward {
        kernel::forward(self.d, &self.x, &self.state0, self.weights(), threads)
    }

    fn backward(&self, saved: &kernel::Forward, need_x: bool, threads: usize) -> kernel::Grads {
        kernel::backward(self.d, &self.x, &self.state0, self.weights(), saved.clone(), &self.loss_weights, need_x, threads)
    }

    fn weights(&self) -> Weights<'_> {
        Weights { input: &self.w_input, recurrent: &self.w_recurrent, bias: &self.bias }
    }
}

/// Output and the gradients of Σ w·output of (x, state0, w_input, w_recurrent, bias),
/// through `f`.
type Lstm = fn(Tensor<3>, Tensor<2>, Tensor<2>, Tensor<2>, Tensor<1>) -> Tensor<3>;

fn run(case: &Case, f: Lstm) -> (Vec<f32>, [Vec<f32>; 5]) {
    let device = backend::device().autodiff();
    let d = case.d;
    let g4 = 4 * d.hidden;
    let x = Tensor::<3>::from_data(TensorData::new(case.x.clone(), [d.batch, d.steps, d.input]), &device).require_grad();
    let state0 = Tensor::<2>::from_data(TensorData::new(case.state0.clone(), [d.batch, 2 * d.hidden]), &device).require_grad();
    let w_input = Tensor::<2>::from_data(TensorData::new(case.w_input.clone(), [d.input, g4]), &device).require_grad();
    let w_recurrent = Tensor::<2>::from_data(TensorData::new(case.w_recurrent.clone(), [d.hidden, g4]), &device).require_grad();
    let bias = Tensor::<1>::from_data(TensorData::new(case.bias.clone(), [g4]), &device).require_grad();
    let loss_weights = Tensor::<3>::from_data(TensorData::new(case.loss_weights.clone(), [d.batch, d.steps, 2 * d.hidden]), &device);
    let out = f(x.clone(), state0.clone(), w_input.clone(), w_recurrent.clone(), bias.clone());
    let grads = (out.clone() * loss_weights).sum().backward();
    let read = |t: Option<Vec<f32>>| t.expect("gradient");
    let g = [
        read(x.grad(&grads).map(|t| backend::to_vec(t).expect("read"))),
        read(state0.grad(&grads).map(|t| backend::to_vec(t).expect("read"))),
        read(w_input.grad(&grads).map(|t| backend::to_vec(t).expect("read"))),
        read(w_recurrent.grad(&grads).map(|t| backend::to_vec(t).expect("read"))),
        read(bias.grad(&grads).map(|t| backend::to_vec(t).expect("read"))),
    ];
    (backend::to_vec(out).expect("read"), g)
}

/// Largest |a - b| / max(1, |b|): relative for large values, absolute near zero.
fn worst_relative(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(a, b)| (a - b).abs() / b.abs().max(1.0)).fold(0.0, f32::max)
}

const SHAPES: [(usize, usize, usize, usize); 7] =
    [(1, 1, 4, 3), (1, 9, 17, 5), (3, 1, 17, 19), (2, 7, 4, 16), (5, 12, 17, 7), (17, 6, 4, 11), (20, 5, 17, 33)];

#[test]
fn forward_matches_the_reference_within_the_tanh_error() {
    for (k, &(b, t, d, h)) in SHAPES.iter().enumerate() {
        let case = Case::new(k as u64, b, t, d, h);
        let (fused, _) = run(&case, lstm_sequence);
        let (exact, _) = run(&case, reference);
        // Each step's error is a few approximation errors, carried on through the cell.
        let bound = 8.0 * TANH_MAX_ERROR * t as f32 + 1e-6;
        let worst = worst_relative(&fused, &exact);
        assert!(worst <= bound, "B {b} T {t} D {d} H {h}: {worst} > {bound}");
    }
}

#[test]
fn every_gradient_matches_the_reference() {
    let names = ["x", "state0", "w_input", "w_recurrent", "bias"];
    for (k, &(b, t, d, h)) in SHAPES.iter().enumerate() {
        let case = Case::new(100 + k as u64, b, t, d, h);
        let (_, fused) = run(&case, lstm_sequence);
        let (_, exact) = run(&case, reference);
        for ((name, f), e) in names.iter().zip(&fused).zip(&exact) {
            let worst = worst_relative(f, e);
            assert!(worst <= 1e-4, "B {b} T {t} D {d} H {h}, d/d{name}: {worst}");
        }
    }
}

#[test]
fn gradients_agree_with_finite_differences() {
    let case = Case::new(7, 2, 4, 3, 2);
    let loss = |c: &Case| -> f64 {
        let f = c.forward(1);
        f.states.iter().zip(&c.loss_weights).map(|(s, w)| (*s as f64) * (*w as f64)).sum()
    };
    let saved = case.forward(1);
    let g = case.backward(&saved, true, 1);
    let eps = 1e-2f32;
    type Field = fn(&mut Case) -> &mut Vec<f32>;
    let fields: [(&str, Field, &Vec<f32>); 5] = [
        ("x", |c| &mut c.x, g.x.as_ref().expect("asked for")),
        ("state0", |c| &mut c.state0, &g.state0),
        ("w_input", |c| &mut c.w_input, &g.input),
        ("w_recurrent", |c| &mut c.w_recurrent, &g.recurrent),
        ("bias", |c| &mut c.bias, &g.bias),
    ];
    for (name, field, analytic) in fields {
        for (i, &a) in analytic.iter().enumerate() {
            let mut plus = Case::new(7, 2, 4, 3, 2);
            field(&mut plus)[i] += eps;
            let mut minus = Case::new(7, 2, 4, 3, 2);
            field(&mut minus)[i] -= eps;
            let numeric = (loss(&plus) - loss(&minus)) / (2.0 * eps as f64);
            let err = (numeric - a as f64).abs() / numeric.abs().max(1.0);
            assert!(err < 2e-3, "d/d{name}[{i}]: numeric {numeric}, analytic {a}");
        }
    }
}

#[test]
fn results_are_bit_identical_whatever_the_thread_count() {
    // 40 rows make three chunks, so two threads share them unevenly.
    let case = Case::new(11, 40, 9, 17, 13);
    let one = case.forward(1);
    let two = case.forward(2);
    let three = case.forward(3);
    assert_eq!(one, two);
    assert_eq!(one, three);
    let g1 = case.backward(&one, true, 1);
    let g2 = case.backward(&one, true, 2);
    assert_eq!(g1, g2);
    assert!(g1.recurrent.iter().any(|v| *v != 0.0), "a gradient that is all zeros proves nothing");
}

#[test]
fn the_input_gradient_is_only_computed_when_asked_for() {
    let case = Case::new(3, 2, 3, 4, 3);
    let saved = case.forward(1);
    let with = case.backward(&saved, true, 1);
    let without = case.backward(&saved, false, 1);
    assert!(without.x.is_none());
    assert_eq!((with.input, with.recurrent, with.bias, with.state0), (without.input, without.recurrent, without.bias, without.state0));
}
