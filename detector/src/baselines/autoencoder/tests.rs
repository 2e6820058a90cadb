//! The fused squared error against burn's composition of the same network.

use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Net;
use crate::backend;
use crate::baselines::grad_check::{param_grads, worst_relative};

type SquaredError = fn(&Net, Tensor<2>) -> Tensor<2>;

/// The squared error of random rows `[b, width]` through a net of `hidden` and `latent`
/// units seeded by `seed`, and the gradients of Σ w·error with respect to the rows and
/// to every parameter.
fn run(seed: u64, [b, width, hidden, latent]: [usize; 4], f: SquaredError) -> Vec<Vec<f32>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut random = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-2.0..2.0)).collect() };
    let (x, w) = (random(b * width), random(b * width));
    let device = backend::device().autodiff();
    let net = backend::seeded(&device, seed, || Net::new(width, hidden, latent, &device));
    let x = Tensor::<2>::from_data(TensorData::new(x, [b, width]), &device).require_grad();
    let error = f(&net, x.clone());
    let w = Tensor::<2>::from_data(TensorData::new(w, [b, width]), &device);
    let grads = (error.clone() * w).sum().backward();
    let x_grad = backend::to_vec(x.grad(&grads).expect("input gradient")).expect("read");
    [backend::to_vec(error).expect("read"), x_grad].into_iter().chain(param_grads(&net, &grads)).collect()
}

/// The error and every gradient (the input's, each layer's weight and bias) equal burn's
/// composition within 1e-5 and 1e-4 (the tanh is the kernel's, within 4e-7 of the exact
/// one), at one row, the AE's shape on the 17 signals, and odd sizes.
#[test]
fn fused_error_and_gradients_equal_burns_composition() {
    for (k, shape) in [[1, 3, 2, 1], [40, 51, 32, 2], [7, 12, 5, 3]].into_iter().enumerate() {
        let (got, want) = (run(k as u64, shape, Net::squared_error), run(k as u64, shape, Net::reference_squared_error));
        assert_eq!(got.len(), 2 + 8, "error, input gradient, 4 weights and 4 biases");
        for (i, (got, want)) in got.iter().zip(&want).enumerate() {
            let bound = if i == 0 { 1e-5 } else { 1e-4 };
            let worst = worst_relative(got, want);
            assert!(worst <= bound, "{shape:?}, output {i}: {worst} > {bound}");
            assert!(want.iter().any(|v| *v != 0.0), "{shape:?}, output {i} is all zeros: it proves nothing");
        }
    }
}

/// Scoring (nothing tracked) gives the same bits as a training forward pass.
#[test]
fn untracked_error_has_the_tracked_bits() {
    let (b, width) = (23, 51);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let x: Vec<f32> = (0..b * width).map(|_| rng.random_range(-2.0..2.0)).collect();
    let device = backend::device().autodiff();
    let net = backend::seeded(&device, 4, || Net::new(width, 32, 2, &device));
    let tracked = Tensor::<2>::from_data(TensorData::new(x.clone(), [b, width]), &device).require_grad();
    let tracked = backend::to_vec(net.squared_error(tracked)).expect("read");
    let plain = backend::device();
    let untracked = backend::to_vec(net.valid().squared_error(Tensor::from_data(TensorData::new(x, [b, width]), &plain))).expect("read");
    assert_eq!(tracked, untracked);
}
