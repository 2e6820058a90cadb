//! Mini-batch Adam with early stopping for the neural baselines (AE, EncDec-AD), on
//! flattened samples.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::BaselineConfig;

/// Rows `indices` of `samples` (each `width` long) as a `[batch, width]` tensor.
pub(crate) fn batch(samples: &[Vec<f32>], indices: &[usize], width: usize, device: &Device) -> Tensor<2> {
    let values: Vec<f32> = indices.iter().flat_map(|&i| samples[i].iter().copied()).collect();
    Tensor::from_data(TensorData::new(values, [indices.len(), width]), device)
}

fn mean_loss<M: Module, F: Fn(&M, Tensor<2>) -> Tensor<1>>(model: &M, samples: &[Vec<f32>], width: usize, batch_size: usize, device: &Device, loss: &F) -> f64 {
    let indices: Vec<usize> = (0..samples.len()).collect();
    let mut sum = 0.0;
    for chunk in indices.chunks(batch_size) {
        sum += loss(model, batch(samples, chunk, width, device)).into_scalar::<f32>() as f64 * chunk.len() as f64;
    }
    sum / samples.len().max(1) as f64
}

/// Trains `model` (on the autodiff `device`) to minimise the mean `loss` over batches of
/// `train`, keeping the weights of the best epoch on `valid`.
pub(crate) fn train<M, F>(mut model: M, train: &[Vec<f32>], valid: &[Vec<f32>], config: &BaselineConfig, device: &Device, loss: F) -> M
where
    M: Module + Clone,
    F: Fn(&M, Tensor<2>) -> Tensor<1>,
{
    let width = train[0].len();
    let plain = device.clone().without_autodiff();
    let mut optim = AdamConfig::new().init();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut best = (model.clone(), mean_loss(&model.valid(), valid, width, config.batch_size, &plain, &loss));
    let mut since_best = 0;
    let mut order: Vec<usize> = (0..train.len()).collect();
    for _ in 0..config.max_epochs {
        order.shuffle(&mut rng);
        for chunk in order.chunks(config.batch_size) {
            let l = loss(&model, batch(train, chunk, width, device));
            let grads = GradientsParams::from_grads(l.backward(), &model);
            model = optim.step(config.learning_rate, model, grads);
        }
        let v = mean_loss(&model.valid(), valid, width, config.batch_size, &plain, &loss);
        if v < best.1 {
            best = (model.clone(), v);
            since_best = 0;
        } else {
            since_best += 1;
            if since_best >= config.patience {
                break;
            }
        }
    }
    best.0.valid()
}
