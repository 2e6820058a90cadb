//! Mini-batch Adam with early stopping for the neural baselines (AE, EncDec-AD), on
//! flattened samples.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::BaselineConfig;
use crate::error::DetectorError;

/// Flattened samples of one width, read by index: held (a slice) or made on demand
/// from sequences kept within a memory budget ([`super::WindowSamples`]).
pub(crate) trait Samples {
    /// Number of samples.
    fn len(&self) -> usize;
    /// Values per sample.
    fn width(&self) -> usize;
    /// Appends sample `i` to `values`.
    fn extend_with(&self, i: usize, values: &mut Vec<f32>) -> Result<(), DetectorError>;
}

impl Samples for Vec<Vec<f32>> {
    fn len(&self) -> usize {
        Vec::len(self)
    }
    fn width(&self) -> usize {
        self.first().map_or(0, Vec::len)
    }
    fn extend_with(&self, i: usize, values: &mut Vec<f32>) -> Result<(), DetectorError> {
        values.extend_from_slice(&self[i]);
        Ok(())
    }
}

/// Samples `indices`, one after another.
pub(crate) fn gather(samples: &(impl Samples + ?Sized), indices: &[usize]) -> Result<Vec<f32>, DetectorError> {
    let mut values = Vec::with_capacity(indices.len() * samples.width());
    for &i in indices {
        samples.extend_with(i, &mut values)?;
    }
    Ok(values)
}

/// Samples `indices` as a `[batch, width]` tensor.
pub(crate) fn batch(samples: &(impl Samples + ?Sized), indices: &[usize], device: &Device) -> Result<Tensor<2>, DetectorError> {
    Ok(Tensor::from_data(TensorData::new(gather(samples, indices)?, [indices.len(), samples.width()]), device))
}

fn mean_loss<M: Module, F: Fn(&M, Tensor<2>) -> Tensor<1>>(
    model: &M,
    samples: &dyn Samples,
    batch_size: usize,
    device: &Device,
    loss: &F,
) -> Result<f64, DetectorError> {
    let indices: Vec<usize> = (0..samples.len()).collect();
    let mut sum = 0.0;
    for chunk in indices.chunks(batch_size) {
        sum += loss(model, batch(samples, chunk, device)?).into_scalar::<f32>() as f64 * chunk.len() as f64;
    }
    Ok(sum / samples.len().max(1) as f64)
}

/// Trains `model` (on the autodiff `device`) to minimise the mean `loss` over batches of
/// `train`, keeping the weights of the best epoch on `valid`.
pub(crate) fn train<M, F>(
    mut model: M,
    train: &dyn Samples,
    valid: &dyn Samples,
    config: &BaselineConfig,
    device: &Device,
    loss: F,
) -> Result<M, DetectorError>
where
    M: Module + Clone,
    F: Fn(&M, Tensor<2>) -> Tensor<1>,
{
    let plain = device.clone().without_autodiff();
    let mut optim = AdamConfig::new().init();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut best = (model.clone(), mean_loss(&model.valid(), valid, config.batch_size, &plain, &loss)?);
    let mut since_best = 0;
    let mut order: Vec<usize> = (0..train.len()).collect();
    for _ in 0..config.max_epochs {
        order.shuffle(&mut rng);
        for chunk in order.chunks(config.batch_size) {
            let l = loss(&model, batch(train, chunk, device)?);
            let grads = GradientsParams::from_grads(l.backward(), &model);
            model = optim.step(config.learning_rate, model, grads);
        }
        let v = mean_loss(&model.valid(), valid, config.batch_size, &plain, &loss)?;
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
    Ok(best.0.valid())
}
