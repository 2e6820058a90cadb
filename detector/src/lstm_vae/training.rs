//! Training: mini-batch Adam on the denoising variational bound with full
//! backpropagation through the sequence, early stopping on the validation loss, and
//! pre-training followed by fine-tuning.

use std::time::Instant;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::CheckedConfig;
use super::data::{Batches, normal_noise};
use super::model::{LstmVae, loss, progress_prior};
use crate::error::DetectorError;
use crate::lstm::{kernel, threads};

/// Losses of one epoch (per sequence: summed over steps, averaged over sequences).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochReport {
    /// `pretrain` or `train`.
    pub stage: String,
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean training loss of the epoch's mini-batches.
    pub train_loss: f64,
    /// Validation loss after the epoch (clean inputs, latent mean).
    pub valid_loss: f64,
    /// Its Gaussian NLL part.
    pub valid_nll: f64,
    /// Its KL part.
    pub valid_kl: f64,
    /// Wall time of the epoch.
    pub duration_secs: f64,
}

/// How one stage went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    /// `pretrain` or `train`.
    pub stage: String,
    /// Training and validation sequences.
    pub train_sequences: usize,
    /// Validation sequences.
    pub valid_sequences: usize,
    /// Validation loss of the weights the stage started from.
    pub initial_valid_loss: f64,
    /// Every epoch run.
    pub epochs: Vec<EpochReport>,
    /// The epoch whose weights were kept (1-based).
    pub best_epoch: usize,
    /// Its validation loss.
    pub best_valid_loss: f64,
    /// Whether the patience rule ended the stage (rather than `max_epochs`).
    pub stopped_early: bool,
}

/// How a stage's training ended, in brief: what a report needs to show whether the
/// epoch bound, rather than the patience rule, cut training short.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Trained {
    /// Epochs run.
    pub epochs: usize,
    /// The epoch whose weights were kept (0: none improved on the initial weights).
    pub best_epoch: usize,
    /// Whether the patience rule ended it (false: it ran into `max_epochs`).
    pub stopped_early: bool,
}

impl StageReport {
    /// The stage's outcome in brief.
    pub fn outcome(&self) -> Trained {
        Trained { epochs: self.epochs.len(), best_epoch: self.best_epoch, stopped_early: self.stopped_early }
    }
}

/// Validation loss: clean inputs, z at its mean, whole set in batches.
fn validation_loss(
    model: &LstmVae,
    valid: &dyn Batches,
    batch_size: usize,
    prior: &Tensor<3>,
    device: &Device,
) -> Result<(f64, f64, f64), DetectorError> {
    let mut sums = (0.0, 0.0, 0.0);
    let indices: Vec<usize> = (0..valid.len()).collect();
    for chunk in indices.chunks(batch_size) {
        let x = valid.batch(chunk, device)?;
        let out = model.forward(x.clone(), None);
        let (total, nll, kl) = loss(x, &out, prior.clone());
        let n = chunk.len() as f64;
        sums.0 += total.into_scalar::<f32>() as f64 * n;
        sums.1 += nll.into_scalar::<f32>() as f64 * n;
        sums.2 += kl.into_scalar::<f32>() as f64 * n;
    }
    let n = valid.len().max(1) as f64;
    Ok((sums.0 / n, sums.1 / n, sums.2 / n))
}

/// Rows of a mini-batch that one thread backpropagates on its own copy of the model
/// (its own autodiff graph, see [`train_batch`]).
const PART_ROWS: usize = kernel::CHUNK_ROWS;

/// One optimiser step on the clean batch `x` `[batch, steps, channels]` (on an autodiff
/// device): corrupt, sample z, backpropagate the whole sequence, update. Returns the
/// updated model and the batch's loss.
///
/// A batch of more than 16 rows (`PART_ROWS`) is cut into parts of that many, by its size
/// alone; each part runs forward and backward on its own fork of the model, on the
/// threads of the budget (`lstm::threads::budget`), and the parts' gradients are summed
/// in part order. So both cores train, each on data it made itself, and the thread count
/// never changes a bit of the weights. (Splitting the LSTM calls alone across the cores
/// left the rest of the step to one of them, reading what the other had made: slower.)
pub fn train_batch<R: rand::Rng>(
    model: LstmVae,
    optim: &mut ModuleOptimizer,
    x: Tensor<3>,
    prior: &Tensor<3>,
    config: &CheckedConfig,
    rng: &mut R,
) -> (LstmVae, f64) {
    let device = x.device();
    let dims = x.dims();
    let corrupted = x.clone() + normal_noise(rng, dims, config.model.noise_sigma, &device);
    let latent_noise = normal_noise(rng, [dims[0], dims[1], config.model.latent], 1.0, &device);
    let (grads, value) = gradients(&model, x, corrupted, latent_noise, prior, PART_ROWS, threads::budget());
    (optim.step(config.training.learning_rate, model, grads), value)
}

/// The loss of `model` on the clean batch `x` given its corrupted copy and latent noise,
/// and its gradients: in one graph when the batch has at most `part_rows` rows, else per
/// part on `threads` threads, summed in part order.
fn gradients(
    model: &LstmVae,
    x: Tensor<3>,
    corrupted: Tensor<3>,
    latent_noise: Tensor<3>,
    prior: &Tensor<3>,
    part_rows: usize,
    threads: usize,
) -> (GradientsParams, f64) {
    let batch = x.dims()[0];
    if batch <= part_rows {
        let out = model.forward(corrupted, Some(latent_noise));
        let (total, _, _) = loss(x, &out, prior.clone());
        let value = total.clone().into_scalar::<f32>() as f64;
        return (GradientsParams::from_grads(total.backward(), model), value);
    }
    let device = x.device();
    let ranges = kernel::chunks_of(batch, part_rows);
    let mut results: Vec<Option<(GradientsParams, f64)>> = ranges.iter().map(|_| None).collect();
    let parts: Vec<_> = ranges.into_iter().zip(results.iter_mut()).collect();
    kernel::run_parallel(parts, threads, |(rows, slot)| {
        let part = model.clone().fork(&device);
        let share = rows.len() as f64 / batch as f64;
        let out = part.forward(corrupted.clone().slice(rows.clone()), Some(latent_noise.clone().slice(rows.clone())));
        // The part's mean loss weighted by its share: the parts sum to the batch mean.
        let (total, _, _) = loss(x.clone().slice(rows), &out, prior.clone());
        let total = total.mul_scalar(share);
        let value = total.clone().into_scalar::<f32>() as f64;
        *slot = Some((GradientsParams::from_grads(total.backward(), &part), value));
    });
    let mut results = results.into_iter().flatten();
    let (mut sum, mut value) = results.next().expect("a batch of more than one part");
    for (mut grads, v) in results {
        model.visit(&mut AddGrads { sum: &mut sum, other: &mut grads });
        value += v;
    }
    (sum, value)
}

/// Adds `other`'s gradient of each visited parameter to `sum`'s.
struct AddGrads<'a> {
    sum: &'a mut GradientsParams,
    other: &'a mut GradientsParams,
}

impl ModuleVisitor for AddGrads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let id = param.id;
        match (self.sum.remove::<D>(id), self.other.remove::<D>(id)) {
            (Some(a), Some(b)) => self.sum.register(id, a + b),
            (a, b) => {
                if let Some(g) = a.or(b) {
                    self.sum.register(id, g);
                }
            }
        }
    }
}

/// Trains `model` (on an autodiff device) on `train`, stopping by the patience rule on
/// `valid`, and returns the weights of the best validation epoch. `on_epoch` sees each
/// epoch as it ends (for progress bars).
pub fn train_stage(
    mut model: LstmVae,
    train: &dyn Batches,
    valid: &dyn Batches,
    config: &CheckedConfig,
    stage: &str,
    device: &Device,
    on_epoch: &mut dyn FnMut(&EpochReport),
) -> Result<(LstmVae, StageReport), DetectorError> {
    let t = &config.training;
    let plain = device.clone().without_autodiff();
    let prior = progress_prior(&config.model, device);
    let prior_plain = progress_prior(&config.model, &plain);
    let mut optim = AdamConfig::new().init();
    // A stage-specific stream, so pre-training and fine-tuning draw different noise.
    let stage_salt = stage.bytes().fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64));
    let mut rng = ChaCha8Rng::seed_from_u64(t.seed ^ stage_salt);

    let (best_loss, _, _) = validation_loss(&model.valid(), valid, t.batch_size, &prior_plain, &plain)?;
    let mut best = (model.clone(), 0, best_loss);
    let mut report = StageReport {
        stage: stage.to_string(),
        train_sequences: train.len(),
        valid_sequences: valid.len(),
        initial_valid_loss: best_loss,
        epochs: Vec::new(),
        best_epoch: 0,
        best_valid_loss: best_loss,
        stopped_early: false,
    };
    let mut since_best = 0;
    let mut order: Vec<usize> = (0..train.len()).collect();
    for epoch in 1..=t.max_epochs {
        let started = Instant::now();
        order.shuffle(&mut rng);
        let mut loss_sum = 0.0;
        for chunk in order.chunks(t.batch_size) {
            let x = train.batch(chunk, device)?;
            let (m, batch_loss) = train_batch(model, &mut optim, x, &prior, config, &mut rng);
            model = m;
            loss_sum += batch_loss * chunk.len() as f64;
        }
        let (valid_loss, valid_nll, valid_kl) = validation_loss(&model.valid(), valid, t.batch_size, &prior_plain, &plain)?;
        let epoch_report = EpochReport {
            stage: stage.to_string(),
            epoch,
            train_loss: loss_sum / train.len().max(1) as f64,
            valid_loss,
            valid_nll,
            valid_kl,
            duration_secs: started.elapsed().as_secs_f64(),
        };
        on_epoch(&epoch_report);
        report.epochs.push(epoch_report);
        if valid_loss < best.2 {
            best = (model.clone(), epoch, valid_loss);
            since_best = 0;
        } else {
            since_best += 1;
            if since_best >= t.patience {
                report.stopped_early = true;
                break;
            }
        }
    }
    report.best_epoch = best.1;
    report.best_valid_loss = best.2;
    Ok((best.0, report))
}

/// Splits `n` items into training and validation indices (validation share `fraction`,
/// at least one of each when `n >= 2`), shuffled by `seed`.
pub fn split(n: usize, fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let n_valid = ((n as f64 * fraction).round() as usize).clamp(usize::from(n >= 2), n.saturating_sub(1));
    let valid = order.split_off(n - n_valid);
    (order, valid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend;
    use crate::lstm_vae::LstmVaeConfig;
    use crate::lstm_vae::data::Sequences;

    /// Every parameter's gradient, in the model's order.
    struct Collect<'a> {
        grads: &'a GradientsParams,
        out: Vec<Vec<f32>>,
    }

    impl ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let g = self.grads.get::<D>(param.id).expect("a gradient per parameter");
            self.out.push(backend::to_vec(g).expect("gradient values"));
        }
    }

    /// A batch of 40 rows (parts of 16, 16 and 8): the same loss and gradients, bit for
    /// bit, on 1 and 2 threads; and within float rounding of one graph over the batch.
    #[test]
    fn a_batch_split_into_parts_gives_the_whole_batchs_gradients_on_any_thread_count() {
        let (batch, steps, channels) = (40, 7, 4);
        let mut config = LstmVaeConfig::default();
        config.model.steps = steps;
        config.model.hidden = 9;
        let config = config.check().expect("valid config");
        let device = backend::device().autodiff();
        let model = backend::seeded(&device, 2, || LstmVae::new(&config.model, channels, &device));
        let value = |i: usize| ((i * 7919 + 3) % 1013) as f32 / 1013.0 * 2.0 - 1.0;
        let data = (0..batch).map(|b| (0..steps * channels).map(|i| value(i + 97 * b)).collect()).collect();
        let sequences = Sequences { steps, width: channels, data };
        let x = sequences.batch(&(0..batch).collect::<Vec<_>>(), &device);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let corrupted = x.clone() + normal_noise(&mut rng, [batch, steps, channels], 0.1, &device);
        let latent_noise = normal_noise(&mut rng, [batch, steps, config.model.latent], 1.0, &device);
        let prior = progress_prior(&config.model, &device);
        let run = |part_rows: usize, threads: usize| {
            let (grads, loss) = gradients(&model, x.clone(), corrupted.clone(), latent_noise.clone(), &prior, part_rows, threads);
            let mut collect = Collect { grads: &grads, out: Vec::new() };
            model.visit(&mut collect);
            (collect.out, loss)
        };
        let one = run(PART_ROWS, 1);
        assert_eq!(one, run(PART_ROWS, 2), "1 and 2 threads");
        let (whole, whole_loss) = run(batch, 1);
        assert!((one.1 - whole_loss).abs() <= 1e-5 * whole_loss.abs(), "loss {} vs {whole_loss}", one.1);
        for (p, (parts, whole)) in one.0.iter().zip(&whole).enumerate() {
            let scale = whole.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            for (a, b) in parts.iter().zip(whole) {
                assert!((a - b).abs() <= 1e-4 * scale, "parameter {p}: {a} vs {b}");
            }
        }
    }
}
