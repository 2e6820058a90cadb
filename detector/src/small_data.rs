//! What a point-wise fit does with little data, as a model per file with a few hundred
//! training rows has: overlapping fitting chunks, a mini-batch small enough for several
//! updates per epoch, and an early-stopping patience long enough in updates, so that
//! training neither sees a handful of sequences nor stops after a handful of steps.
//!
//! With plenty of data the plan is the study's settings as given: the rules below only
//! act when the non-overlapping fitting chunks number fewer than [`MIN_FIT_CHUNKS`], an
//! epoch holds fewer than [`MIN_BATCHES_PER_EPOCH`] mini-batches, or the LSTM-VAE has
//! fewer than [`SMALL_TRAIN_SEQUENCES`] training sequences. The sequence length
//! (`pointwise.steps`) never changes: every method and file of a study reads the same.

use serde::{Deserialize, Serialize};

use crate::lstm_vae::TrainingConfig;

/// Fitting chunks a model should see at least: below this, chunks overlap.
pub const MIN_FIT_CHUNKS: usize = 32;

/// Mini-batches an epoch should hold at least.
pub const MIN_BATCHES_PER_EPOCH: usize = 4;

/// Training sequences below which a fit's patience is stretched to
/// [`MIN_PATIENCE_UPDATES`]: its validation set is then a few dozen sequences, whose
/// loss is too noisy to judge by a few epochs.
pub const SMALL_TRAIN_SEQUENCES: usize = 256;

/// Mini-batch updates without improvement before early stopping, at least, for a fit of
/// fewer than [`SMALL_TRAIN_SEQUENCES`] training sequences. The
/// validation loss of a small set improves slowly and noisily: on the multi-run example
/// (9 updates per epoch) patience of 10 or 20 epochs stopped at F1 0.22 and 0.36, while
/// 40 or more found weights 370–500 epochs in (F1 0.57).
pub const MIN_PATIENCE_UPDATES: usize = 500;

/// What one fit used: the study's settings or their small-data adaptation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FitPlan {
    /// Samples between the starts of fitting chunks.
    pub stride: usize,
    /// Fitting chunks that stride gave.
    pub fit_chunks: usize,
    /// The LSTM-VAE's sequences per mini-batch.
    pub batch_size: usize,
    /// The LSTM-VAE's early-stopping patience, epochs.
    pub patience: usize,
    /// The LSTM-VAE's upper bound on epochs.
    pub max_epochs: usize,
    /// Whether any of them differs from the study's settings.
    pub adapted: bool,
}

/// The fitting stride for chunks of `steps` samples when the non-overlapping ones number
/// `plain_chunks`: the study's `train_stride` when set (not 0); otherwise the chunk
/// length, or, with fewer than [`MIN_FIT_CHUNKS`] chunks, the stride that gives about that
/// many (and at least a sixteenth of a chunk, so neighbours differ by more than a row).
///
/// # Examples
/// ```
/// use feedlab_detector::small_data::stride;
/// assert_eq!(stride(64, 0, 100), 64); // plenty: non-overlapping
/// assert_eq!(stride(64, 0, 4), 8); // 4 chunks: about 32 with stride 8
/// assert_eq!(stride(64, 0, 0), 4); // never below 64 / 16
/// assert_eq!(stride(64, 16, 4), 16); // the study's own stride wins
/// ```
pub fn stride(steps: usize, train_stride: usize, plain_chunks: usize) -> usize {
    if train_stride != 0 {
        return train_stride;
    }
    if plain_chunks >= MIN_FIT_CHUNKS {
        return steps;
    }
    (steps * plain_chunks / MIN_FIT_CHUNKS).clamp((steps / 16).max(1), steps)
}

/// The plan for `fit_chunks` chunks at `stride` (against the study's `train_stride`
/// setting, 0 for the chunk length `steps`) with the LSTM-VAE's `training` settings.
///
/// The LSTM-VAE keeps `validation_fraction` of the chunks for early stopping; with
/// overlapping chunks those share rows with training chunks, so stopping is judged on
/// partly seen data (never on the chunks held out for c, nor on test rows).
///
/// # Examples
/// ```
/// use feedlab_detector::lstm_vae::TrainingConfig;
/// use feedlab_detector::small_data::plan;
/// let training = TrainingConfig::default(); // batch 32, patience 4, 200 epochs
/// let big = plan(1000, 64, 64, 0, &training);
/// assert!(!big.adapted);
/// assert_eq!((big.batch_size, big.patience), (32, 4));
/// let small = plan(40, 8, 64, 0, &training);
/// assert!(small.adapted);
/// // 32 training chunks after validation: batch 8 gives 4 updates per epoch, and 500
/// // updates of patience take 125 epochs.
/// assert_eq!((small.batch_size, small.patience), (8, 125));
/// ```
pub fn plan(fit_chunks: usize, stride: usize, steps: usize, train_stride: usize, training: &TrainingConfig) -> FitPlan {
    let (train, _) = crate::lstm_vae::training::split(fit_chunks, training.validation_fraction, training.seed);
    let train = train.len().max(1);
    let batch_size = training.batch_size.min(train.div_ceil(MIN_BATCHES_PER_EPOCH)).max(1);
    let updates_per_epoch = train.div_ceil(batch_size);
    let patience = if train < SMALL_TRAIN_SEQUENCES {
        training.patience.max(MIN_PATIENCE_UPDATES.div_ceil(updates_per_epoch))
    } else {
        training.patience
    };
    let max_epochs = training.max_epochs.max(2 * patience);
    let study_stride = if train_stride == 0 { steps } else { train_stride };
    let adapted =
        stride != study_stride || batch_size != training.batch_size || patience != training.patience || max_epochs != training.max_epochs;
    FitPlan { stride, fit_chunks, batch_size, patience, max_epochs, adapted }
}

/// The study's settings as given (`adapt_small_data = false`): the study's stride, and a
/// batch no larger than the chunks.
pub fn as_given(fit_chunks: usize, steps: usize, train_stride: usize, training: &TrainingConfig) -> FitPlan {
    let stride = if train_stride == 0 { steps } else { train_stride };
    let batch_size = training.batch_size.min(fit_chunks).max(1);
    FitPlan {
        stride,
        fit_chunks,
        batch_size,
        patience: training.patience,
        max_epochs: training.max_epochs,
        adapted: batch_size != training.batch_size,
    }
}

impl FitPlan {
    /// `training` with this plan's batch, patience and epochs.
    pub fn apply(&self, training: &TrainingConfig) -> TrainingConfig {
        TrainingConfig { batch_size: self.batch_size, patience: self.patience, max_epochs: self.max_epochs, ..training.clone() }
    }
}
