//! The fused reconstruction error against burn's composition of the same network.

use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Net;
use crate::backend;
use crate::baselines::grad_check::{param_grads, worst_relative};

type Error = fn(&Net, Tensor<2>) -> Tensor<3>;

/// The error of random windows `[b, l, d]` through a net of `h` units seeded by `seed`,
/// and the gradients of Σ w·error with respect to the windows and to every parameter.
fn run(seed: u64, [b, l, d, h]: [usize; 4], f: Error) -> Vec<Vec<f32>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut random = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-2.0..2.0)).collect() };
    let (x, w) = (random(b * l * d), random(b * l * d));
    let device = backend::device().autodiff();
    let net = backend::seeded(&device, seed, || Net::new(l, d, h, &device));
    let x = Tensor::<2>::from_data(TensorData::new(x, [b, l * d]), &device).require_grad();
    let error = f(&net, x.clone());
    let w = Tensor::<3>::from_data(TensorData::new(w, [b, l, d]), &device);
    let grads = (error.clone() * w).sum().backward();
    let x_grad = backend::to_vec(x.grad(&grads).expect("input gradient")).expect("read");
    [backend::to_vec(error).expect("read"), x_grad].into_iter().chain(param_grads(&net, &grads)).collect()
}

/// The error and every gradient (the input's, both LSTMs', the read-out's) equal burn's
/// composition within 1e-5 and 1e-4, at one window of one step, EncDec-AD's own shape,
/// and a batch of three kernel chunks whose sizes are no multiple of anything.
#[test]
fn fused_error_and_gradients_equal_burns_composition() {
    for (k, shape) in [[1, 1, 4, 3], [5, 3, 17, 8], [37, 4, 4, 5]].into_iter().enumerate() {
        let (got, want) = (run(k as u64, shape, Net::error), run(k as u64, shape, Net::reference_error));
        assert_eq!(got.len(), 2 + 8, "error, input gradient, 8 parameters");
        for (i, (got, want)) in got.iter().zip(&want).enumerate() {
            let bound = if i == 0 { 1e-5 } else { 1e-4 };
            let worst = worst_relative(got, want);
            assert!(worst <= bound, "{shape:?}, output {i}: {worst} > {bound}");
            // The decoder's input weights see only zeros, and one step from the zero
            // state gives the encoder's recurrent weights nothing: zero in both.
            let zero_by_design = i == 5 || (shape[1] == 1 && i == 4);
            if !zero_by_design {
                assert!(want.iter().any(|v| *v != 0.0), "{shape:?}, output {i} is all zeros: it proves nothing");
            }
        }
    }
}

/// Scoring (nothing tracked) gives the same bits as a training forward pass.
#[test]
fn untracked_error_has_the_tracked_bits() {
    let (b, l, d, h) = (21, 3, 17, 8);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let x: Vec<f32> = (0..b * l * d).map(|_| rng.random_range(-2.0..2.0)).collect();
    let device = backend::device().autodiff();
    let net = backend::seeded(&device, 9, || Net::new(l, d, h, &device));
    let tracked = Tensor::<2>::from_data(TensorData::new(x.clone(), [b, l * d]), &device).require_grad();
    let tracked = backend::to_vec(net.error(tracked)).expect("read");
    let plain = backend::device();
    let untracked = backend::to_vec(net.valid().error(Tensor::from_data(TensorData::new(x, [b, l * d]), &plain))).expect("read");
    assert_eq!(tracked, untracked);
}
