//! The baselines of the paper's Table I, behind one trait: RANDOM, OSVM, HMM-GP, AE and
//! EncDec-AD, and the simple bars any of them must beat: the nominal band, Hotelling's
//! T² and PCA T² + Q. They share the LSTM-VAE's preprocessing (fitted on the normal training
//! executions) and report per-step margins.

pub mod autoencoder;
pub mod encdec_ad;
#[cfg(test)]
mod grad_check;
pub mod hmm_gp;
pub mod hotelling;
pub mod nn;
pub mod nominal_band;
pub mod osvm;
pub mod random;

use serde::{Deserialize, Serialize};

use crate::window_source::WindowSource;
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;

/// A fitted baseline.
pub trait Baseline: Send + Sync {
    /// Per-step margins of each window (a feeding window, or a chunk of a series).
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError>;
}

/// The baselines' hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaselineConfig {
    /// Steps the feeding window is resampled to.
    pub steps: usize,
    /// Sliding-window length (OSVM, AE, EncDec-AD).
    pub window: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// Over-threshold steps that raise the alarm (RANDOM flags at the end of the window).
    pub min_alarm_steps: usize,
    /// RANDOM: one uniform draw per step instead of one per window (point-wise studies).
    pub random_per_step: bool,
    /// OSVM: nu (the sweep moves the decision offset instead of refitting per nu).
    pub osvm_nu: f64,
    /// OSVM: RBF gamma; 0 means 1 / (window * channels).
    pub osvm_gamma: f64,
    /// OSVM: at most this many training windows (the kernel matrix is quadratic).
    pub osvm_max_points: usize,
    /// HMM-GP: hidden states (left-to-right).
    pub hmm_states: usize,
    /// HMM-GP: Baum-Welch iterations.
    pub hmm_iterations: usize,
    /// HMM-GP: normal steps kept for the state-to-likelihood regression.
    pub hmm_regression_points: usize,
    /// HMM-GP: RBF bandwidth of that regression, in state-distribution space.
    pub hmm_bandwidth: f64,
    /// AE: hidden units of the encoder and decoder.
    pub ae_hidden: usize,
    /// AE: latent units.
    pub ae_latent: usize,
    /// EncDec-AD: LSTM units.
    pub encdec_hidden: usize,
    /// Neural baselines: Adam learning rate.
    pub learning_rate: f64,
    /// Neural baselines: windows per mini-batch.
    pub batch_size: usize,
    /// Neural baselines: upper bound on epochs.
    pub max_epochs: usize,
    /// Neural baselines: early-stopping patience.
    pub patience: usize,
    /// Share of normal training executions held out for validation.
    pub validation_fraction: f64,
}

impl Default for BaselineConfig {
    fn default() -> Self {
        BaselineConfig {
            steps: 140,
            window: 3,
            seed: 0,
            min_alarm_steps: 2,
            random_per_step: false,
            osvm_nu: 0.05,
            osvm_gamma: 0.0,
            osvm_max_points: 2000,
            hmm_states: 10,
            hmm_iterations: 20,
            hmm_regression_points: 2000,
            hmm_bandwidth: 0.3,
            ae_hidden: 32,
            ae_latent: 2,
            encdec_hidden: 8,
            learning_rate: 1e-3,
            batch_size: 256,
            max_epochs: 100,
            patience: 4,
            validation_fraction: 0.3,
        }
    }
}

impl BaselineConfig {
    /// Checks every value once, at the boundary (the experiment file, [`crate::method::fit`]).
    ///
    /// # Examples
    /// ```
    /// use feedlab_detector::baselines::BaselineConfig;
    /// assert!(BaselineConfig::default().check().is_ok());
    /// let err = BaselineConfig { batch_size: 0, ..BaselineConfig::default() }.check().unwrap_err();
    /// assert!(err.to_string().contains("baselines.batch_size"));
    /// ```
    pub fn check(&self) -> Result<(), DetectorError> {
        let at_least = |name, v: usize, min: usize| {
            if v >= min { Ok(()) } else { Err(DetectorError::param(name, format!("must be at least {min}, got {v}"))) }
        };
        let positive = |name, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(DetectorError::param(name, format!("must be positive, got {v}"))) }
        };
        let fraction = |name, v: f64, closed_above: bool| {
            if v > 0.0 && (v < 1.0 || (closed_above && v == 1.0)) {
                Ok(())
            } else {
                Err(DetectorError::param(name, format!("must be in (0, 1{}, got {v}", if closed_above { "]" } else { ")" })))
            }
        };
        at_least("baselines.steps", self.steps, 2)?;
        at_least("baselines.window", self.window, 1)?;
        if self.window > self.steps {
            return Err(DetectorError::param("baselines.window", format!("must not exceed baselines.steps ({}), got {}", self.steps, self.window)));
        }
        at_least("baselines.min_alarm_steps", self.min_alarm_steps, 1)?;
        fraction("baselines.osvm_nu", self.osvm_nu, true)?;
        if !(self.osvm_gamma.is_finite() && self.osvm_gamma >= 0.0) {
            return Err(DetectorError::param("baselines.osvm_gamma", format!("must be >= 0 (0: 1 / (window * channels)), got {}", self.osvm_gamma)));
        }
        at_least("baselines.osvm_max_points", self.osvm_max_points, 10)?;
        at_least("baselines.hmm_states", self.hmm_states, 1)?;
        at_least("baselines.hmm_iterations", self.hmm_iterations, 1)?;
        at_least("baselines.hmm_regression_points", self.hmm_regression_points, 10)?;
        positive("baselines.hmm_bandwidth", self.hmm_bandwidth)?;
        at_least("baselines.ae_hidden", self.ae_hidden, 1)?;
        at_least("baselines.ae_latent", self.ae_latent, 1)?;
        at_least("baselines.encdec_hidden", self.encdec_hidden, 1)?;
        positive("baselines.learning_rate", self.learning_rate)?;
        at_least("baselines.batch_size", self.batch_size, 1)?;
        at_least("baselines.max_epochs", self.max_epochs, 1)?;
        at_least("baselines.patience", self.patience, 1)?;
        fraction("baselines.validation_fraction", self.validation_fraction, false)
    }
}

/// Preprocessed normal sequences of the training data (and of the pre-training data),
/// with the preprocessing fitted on the normal training executions.
pub(crate) struct Prepared {
    pub preprocessor: Preprocessor,
    pub train: Vec<Vec<Vec<f32>>>,
    pub pretrain: Vec<Vec<Vec<f32>>>,
}

/// `train` and `pretrain` are the normal windows (anomalous ones already left out); the
/// pre-training windows are preprocessed as they stream, so only their `steps` rows are
/// held.
pub(crate) fn prepare(train: &[RawWindow], pretrain: &dyn WindowSource, channels: &ChannelSet, steps: usize) -> Result<Prepared, DetectorError> {
    if train.len() < 2 {
        return Err(DetectorError::NotEnoughData(format!("a baseline needs at least 2 normal sequences, got {}", train.len())));
    }
    let preprocessor = Preprocessor::fit(channels, train, steps)?;
    let train = train.iter().map(|w| preprocessor.window(w)).collect::<Result<Vec<_>, _>>()?;
    let mut held = Vec::new();
    pretrain.each(&mut |w| {
        held.push(preprocessor.window(&w)?);
        Ok(())
    })?;
    Ok(Prepared { preprocessor, train, pretrain: held })
}

/// Step times and preprocessed rows of one window.
pub(crate) type Scaled = (Vec<f64>, Vec<Vec<f32>>);

/// Windows as they are scored, with their step times: whole, on the model's clock
/// ([`Preprocessor::scoring_rows`]), however many steps that is.
pub(crate) fn sequences(preprocessor: &Preprocessor, inputs: &[RawWindow]) -> Result<Vec<Scaled>, DetectorError> {
    inputs.iter().map(|w| Ok((preprocessor.step_times(w), preprocessor.scoring_rows(w)?))).collect()
}

/// The sliding window of `length` steps ending at each step, flattened; steps before the
/// start repeat the first row.
pub(crate) fn sliding_windows(rows: &[Vec<f32>], length: usize) -> Vec<Vec<f32>> {
    (0..rows.len())
        .map(|t| (0..length).flat_map(|j| rows[(t + j + 1).saturating_sub(length)].iter().copied()).collect())
        .collect()
}

/// Sliding windows of the normal training and pre-training sequences, split by execution
/// into training and validation windows.
pub(crate) fn window_split(prepared: &Prepared, config: &BaselineConfig) -> (Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let all: Vec<&Vec<Vec<f32>>> = prepared.train.iter().chain(&prepared.pretrain).collect();
    let (train, valid) = crate::lstm_vae::training::split(all.len(), config.validation_fraction, config.seed);
    let windows = |idx: &[usize]| -> Vec<Vec<f32>> { idx.iter().flat_map(|&i| sliding_windows(all[i], config.window)).collect() };
    (windows(&train), windows(&valid))
}
