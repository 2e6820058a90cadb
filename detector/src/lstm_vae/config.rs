//! The LSTM-VAE's hyperparameters: one struct with the study's defaults, checked once
//! and saved beside the checkpoint it produced.

use crate::error::DetectorError;
use serde::{Deserialize, Serialize};

/// Architecture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    /// Steps of the sequences the model trains on (T): the first T steps of each
    /// window on the data's own clock (20 Hz for feeding data: 7 s). Scoring reads
    /// whole windows, however long.
    pub steps: usize,
    /// LSTM units of the encoder and of the decoder.
    pub hidden: usize,
    /// Latent dimensions per step.
    pub latent: usize,
    /// Standard deviation of the Gaussian corruption of the inputs while training (in
    /// scaled units).
    pub noise_sigma: f64,
    /// Mean of the progress prior at the first step, one value per latent dimension.
    pub prior_start: Vec<f64>,
    /// Mean of the progress prior at the last step.
    pub prior_end: Vec<f64>,
    /// Floor added to every softplus variance, so that scores stay finite.
    pub min_variance: f64,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            steps: 140,
            hidden: 32,
            latent: 3,
            noise_sigma: 0.05,
            // As the original: only the last latent dimension follows progress.
            prior_start: vec![0.0, 0.0, -1.0],
            prior_end: vec![0.0, 0.0, 1.0],
            min_variance: 1e-3,
        }
    }
}

/// Optimisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainingConfig {
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Sequences per mini-batch.
    pub batch_size: usize,
    /// Upper bound on epochs (per stage: pre-training, then fine-tuning).
    pub max_epochs: usize,
    /// Stop when the validation loss has not improved for this many epochs.
    pub patience: usize,
    /// Share of the normal training executions the network may use (those not held
    /// out for the threshold) that is kept for early stopping.
    pub validation_fraction: f64,
    /// Seed of the split, the shuffling, the corruption and the latent samples.
    pub seed: u64,
    /// Memory the pre-training sequences may hold, MiB; past it they are kept in a
    /// temporary file and read back batch by batch. Changes no result, only where the
    /// sequences live, so pre-training on many executions does not grow the process.
    pub pretrain_memory_mib: usize,
    /// Whether each fit pre-trains for itself or all fits share one pre-training.
    pub pretraining: Pretraining,
}

/// Who pre-trains: each fit, or one pre-training that every fit starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pretraining {
    /// Each fit fits its preprocessing on its own training windows and pre-trains with
    /// it (a study's folds and cross-fitting groups each pre-train again).
    #[default]
    EachFit,
    /// The pre-training windows alone fit the preprocessing and pre-train the weights,
    /// once per process and pre-training set; every fit (each fold, each cross-fitting
    /// group, the final model) fine-tunes a copy. For a pre-training set far larger
    /// than the training set, of people the study never tests.
    Shared,
}

impl Default for TrainingConfig {
    fn default() -> Self {
        TrainingConfig {
            learning_rate: 1e-3,
            batch_size: 32,
            max_epochs: 200,
            patience: 4,
            validation_fraction: 0.2,
            seed: 0,
            pretrain_memory_mib: 16,
            pretraining: Pretraining::EachFit,
        }
    }
}

/// State-based threshold and alarm rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThresholdConfig {
    /// SVR regularisation C.
    pub svr_c: f64,
    /// SVR epsilon-insensitive loss width.
    pub svr_epsilon: f64,
    /// RBF kernel gamma: k(a, b) = exp(-gamma |a - b|^2).
    pub svr_gamma: f64,
    /// At most this many (z, score) steps are used to fit the SVR (a dense kernel
    /// matrix is quadratic in it); more are subsampled evenly with the seed.
    pub svr_max_points: usize,
    /// Over-threshold steps (not necessarily consecutive) that raise the alarm.
    pub min_alarm_steps: usize,
    /// The default constant c is chosen so that at most this share of the normal
    /// calibration executions raise an alarm.
    pub target_false_alarm_rate: f64,
    /// Share of the normal training executions the network never sees: half of them fit
    /// the SVR, the other half choose c, so neither is chosen on data it was fitted on.
    pub holdout_fraction: f64,
    /// Groups of training people `feedlab train` cross-fits c over (one more fit each),
    /// so that the checkpoint's c holds on a new person; 0 keeps the within-people c. A
    /// study cross-fits by its own `[evaluation.calibration]` instead.
    pub cross_fit_groups: usize,
}

impl Default for ThresholdConfig {
    fn default() -> Self {
        ThresholdConfig {
            svr_c: 1.0,
            svr_epsilon: 0.2,
            svr_gamma: 2.5,
            svr_max_points: 2000,
            min_alarm_steps: 2,
            target_false_alarm_rate: 0.05,
            holdout_fraction: 0.3,
            cross_fit_groups: 2,
        }
    }
}

/// All hyperparameters of an LSTM-VAE detector.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LstmVaeConfig {
    /// Architecture.
    pub model: ModelConfig,
    /// Optimisation.
    pub training: TrainingConfig,
    /// Threshold and alarm rule.
    pub threshold: ThresholdConfig,
}

/// A configuration whose values were checked; everything downstream trusts it.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedConfig(LstmVaeConfig);

impl std::ops::Deref for CheckedConfig {
    type Target = LstmVaeConfig;
    fn deref(&self) -> &LstmVaeConfig {
        &self.0
    }
}

impl LstmVaeConfig {
    /// Checks every value once.
    ///
    /// # Examples
    /// ```
    /// use feedlab_detector::lstm_vae::LstmVaeConfig;
    /// assert!(LstmVaeConfig::default().check().is_ok());
    /// let mut bad = LstmVaeConfig::default();
    /// bad.model.prior_end = vec![1.0];
    /// assert!(bad.check().is_err());
    /// ```
    pub fn check(self) -> Result<CheckedConfig, DetectorError> {
        let m = &self.model;
        let t = &self.training;
        let h = &self.threshold;
        let positive = |name, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(DetectorError::param(name, format!("must be positive, got {v}"))) }
        };
        let at_least = |name, v: usize, min: usize| {
            if v >= min { Ok(()) } else { Err(DetectorError::param(name, format!("must be at least {min}, got {v}"))) }
        };
        at_least("model.steps", m.steps, 2)?;
        at_least("model.hidden", m.hidden, 1)?;
        at_least("model.latent", m.latent, 1)?;
        if !(m.noise_sigma.is_finite() && m.noise_sigma >= 0.0) {
            return Err(DetectorError::param("model.noise_sigma", format!("must be >= 0, got {}", m.noise_sigma)));
        }
        for (name, p) in [("model.prior_start", &m.prior_start), ("model.prior_end", &m.prior_end)] {
            if p.len() != m.latent {
                return Err(DetectorError::param(name, format!("needs {} values (one per latent dimension), got {}", m.latent, p.len())));
            }
            if p.iter().any(|v| !v.is_finite()) {
                return Err(DetectorError::param(name, "must be finite"));
            }
        }
        positive("model.min_variance", m.min_variance)?;
        positive("training.learning_rate", t.learning_rate)?;
        at_least("training.batch_size", t.batch_size, 1)?;
        at_least("training.max_epochs", t.max_epochs, 1)?;
        at_least("training.patience", t.patience, 1)?;
        if !(t.validation_fraction > 0.0 && t.validation_fraction < 1.0) {
            return Err(DetectorError::param("training.validation_fraction", format!("must be in (0, 1), got {}", t.validation_fraction)));
        }
        positive("threshold.svr_c", h.svr_c)?;
        positive("threshold.svr_gamma", h.svr_gamma)?;
        if !(h.svr_epsilon.is_finite() && h.svr_epsilon >= 0.0) {
            return Err(DetectorError::param("threshold.svr_epsilon", format!("must be >= 0, got {}", h.svr_epsilon)));
        }
        at_least("threshold.svr_max_points", h.svr_max_points, 10)?;
        at_least("threshold.min_alarm_steps", h.min_alarm_steps, 1)?;
        if h.cross_fit_groups == 1 {
            return Err(DetectorError::param("threshold.cross_fit_groups", "must be 0 (within people) or at least 2, got 1"));
        }
        if !(h.target_false_alarm_rate >= 0.0 && h.target_false_alarm_rate < 1.0) {
            return Err(DetectorError::param(
                "threshold.target_false_alarm_rate",
                format!("must be in [0, 1), got {}", h.target_false_alarm_rate),
            ));
        }
        if !(h.holdout_fraction > 0.0 && h.holdout_fraction < 1.0) {
            return Err(DetectorError::param("threshold.holdout_fraction", format!("must be in (0, 1), got {}", h.holdout_fraction)));
        }
        Ok(CheckedConfig(self))
    }
}
