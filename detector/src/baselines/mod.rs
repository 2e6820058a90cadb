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

use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;
use crate::sequence_store::SequenceStore;
use crate::window_source::WindowSource;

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
    /// MiB the preprocessed pre-training sequences may hold in memory (OSVM, HMM-GP,
    /// AE, EncDec-AD); past it they go to an anonymous temporary file. Bounds memory,
    /// changes no result.
    pub pretrain_memory_mib: usize,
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
            pretrain_memory_mib: 16,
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
            return Err(DetectorError::param(
                "baselines.window",
                format!("must not exceed baselines.steps ({}), got {}", self.steps, self.window),
            ));
        }
        at_least("baselines.min_alarm_steps", self.min_alarm_steps, 1)?;
        fraction("baselines.osvm_nu", self.osvm_nu, true)?;
        if !(self.osvm_gamma.is_finite() && self.osvm_gamma >= 0.0) {
            return Err(DetectorError::param(
                "baselines.osvm_gamma",
                format!("must be >= 0 (0: 1 / (window * channels)), got {}", self.osvm_gamma),
            ));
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
/// with the preprocessing fitted on the normal training executions. Every sequence has
/// `steps` rows.
pub(crate) struct Prepared {
    pub preprocessor: Preprocessor,
    pub train: Vec<Vec<Vec<f32>>>,
    /// Held within `pretrain_memory_mib`.
    pub pretrain: SequenceStore,
}

impl Prepared {
    /// Training then pre-training sequences.
    pub fn len(&self) -> usize {
        self.train.len() + self.pretrain.len()
    }

    /// Sequence `i` of the training then pre-training sequences.
    pub fn rows(&self, i: usize) -> Result<Vec<Vec<f32>>, DetectorError> {
        match self.train.get(i) {
            Some(rows) => Ok(rows.clone()),
            None => self.pretrain.rows(i - self.train.len()),
        }
    }

    /// Appends rows `steps` of sequence `i` (training then pre-training), flattened.
    fn extend_steps(&self, i: usize, steps: std::ops::Range<usize>, values: &mut Vec<f32>) -> Result<(), DetectorError> {
        match self.train.get(i) {
            Some(rows) => {
                rows[steps].iter().for_each(|r| values.extend_from_slice(r));
                Ok(())
            }
            None => self.pretrain.extend_steps(i - self.train.len(), steps, values),
        }
    }
}

/// `train` and `pretrain` are the normal windows (anomalous ones already left out); the
/// pre-training windows are preprocessed as they stream into a store held within
/// `config.pretrain_memory_mib`.
pub(crate) fn prepare(
    train: &[RawWindow],
    pretrain: &dyn WindowSource,
    channels: &ChannelSet,
    config: &BaselineConfig,
) -> Result<Prepared, DetectorError> {
    if train.len() < 2 {
        return Err(DetectorError::NotEnoughData(format!("a baseline needs at least 2 normal sequences, got {}", train.len())));
    }
    let preprocessor = Preprocessor::fit(channels, train, config.steps)?;
    let train = train.iter().map(|w| preprocessor.window(w)).collect::<Result<Vec<_>, _>>()?;
    let pretrain = SequenceStore::preprocessed(pretrain, &preprocessor, config.pretrain_memory_mib)?;
    Ok(Prepared { preprocessor, train, pretrain })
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
    (0..rows.len()).map(|t| (0..length).flat_map(|j| rows[(t + j + 1).saturating_sub(length)].iter().copied()).collect()).collect()
}

/// The sliding windows (of `window` steps) of some of a [`Prepared`]'s sequences, made
/// when read: sample `j` is the window ending at step `j % steps` of sequence
/// `sequences[j / steps]`, as [`sliding_windows`] makes it.
pub(crate) struct WindowSamples<'a> {
    prepared: &'a Prepared,
    sequences: Vec<usize>,
    window: usize,
    steps: usize,
}

impl<'a> WindowSamples<'a> {
    /// The windows of `sequences` (positions in `prepared`: training then pre-training).
    pub fn new(prepared: &'a Prepared, sequences: Vec<usize>, config: &BaselineConfig) -> WindowSamples<'a> {
        WindowSamples { prepared, sequences, window: config.window, steps: config.steps }
    }

    /// The sequence and step of sample `j`.
    pub fn locate(&self, j: usize) -> (usize, usize) {
        (self.sequences[j / self.steps], j % self.steps)
    }
}

impl nn::Samples for WindowSamples<'_> {
    fn len(&self) -> usize {
        self.sequences.len() * self.steps
    }

    fn width(&self) -> usize {
        self.window * self.prepared.preprocessor.width()
    }

    fn extend_with(&self, j: usize, values: &mut Vec<f32>) -> Result<(), DetectorError> {
        let (i, t) = self.locate(j);
        let first = (t + 1).saturating_sub(self.window);
        let mut rows = Vec::with_capacity(self.width());
        self.prepared.extend_steps(i, first..t + 1, &mut rows)?;
        // Steps before the start repeat the first row, as in `sliding_windows`.
        let width = self.prepared.preprocessor.width();
        for _ in 0..self.window - (t + 1 - first) {
            values.extend_from_slice(&rows[..width]);
        }
        values.extend_from_slice(&rows);
        Ok(())
    }
}

/// Sliding windows of the normal training and pre-training sequences, split by execution
/// into training and validation windows.
pub(crate) fn window_split<'a>(prepared: &'a Prepared, config: &BaselineConfig) -> (WindowSamples<'a>, WindowSamples<'a>) {
    let (train, valid) = crate::lstm_vae::training::split(prepared.len(), config.validation_fraction, config.seed);
    (WindowSamples::new(prepared, train, config), WindowSamples::new(prepared, valid, config))
}

#[cfg(test)]
mod tests {
    use super::nn::Samples;
    use super::*;
    use crate::channels::Source;

    fn channels() -> ChannelSet {
        ChannelSet { label: "two".into(), names: vec!["a".into(), "b".into()], sources: vec![Source::Column(0), Source::Column(1)] }
    }

    fn window(id: u32) -> RawWindow {
        let phase = id as f64 * 0.7;
        let times_s: Vec<f64> = (0..24).map(|k| k as f64 * 0.05).collect();
        let values = times_s.iter().map(|t| vec![(t * 3.0 + phase).sin(), 0.5 * (t * 5.0 - phase).cos() + id as f64 * 0.01]).collect();
        RawWindow { id, times_s, values }
    }

    fn config(pretrain_memory_mib: usize) -> BaselineConfig {
        BaselineConfig {
            steps: 20,
            window: 3,
            max_epochs: 3,
            hmm_states: 4,
            hmm_iterations: 3,
            hmm_regression_points: 50,
            osvm_max_points: 200,
            batch_size: 16,
            pretrain_memory_mib,
            ..BaselineConfig::default()
        }
    }

    /// A budget of 0 sends every pre-training sequence to the file.
    fn prepared(pretrain_memory_mib: usize) -> Prepared {
        let train: Vec<RawWindow> = (0..6).map(window).collect();
        let pretrain: Vec<RawWindow> = (100..130).map(window).collect();
        prepare(&train, &pretrain, &channels(), &config(pretrain_memory_mib)).expect("prepares")
    }

    #[test]
    fn window_samples_are_the_sliding_windows_of_their_sequences_held_or_spilled() {
        for budget in [16, 0] {
            let prepared = prepared(budget);
            assert_eq!(prepared.pretrain.spilled(), budget == 0);
            let sequences = vec![3, 0, 20, 7, 35];
            let samples = WindowSamples::new(&prepared, sequences.clone(), &config(budget));
            let expected: Vec<Vec<f32>> = sequences.iter().flat_map(|&i| sliding_windows(&prepared.rows(i).expect("rows"), 3)).collect();
            assert_eq!(samples.len(), expected.len());
            assert_eq!(samples.width(), expected[0].len());
            for (j, want) in expected.iter().enumerate() {
                let mut got = Vec::new();
                samples.extend_with(j, &mut got).expect("sample");
                assert_eq!(&got, want, "sample {j} (budget {budget} MiB)");
            }
        }
    }

    /// Holding the pre-training sequences in a file instead of memory changes no margin
    /// of any baseline that pre-trains.
    #[test]
    fn pre_training_past_its_budget_changes_no_baseline() {
        let train: Vec<RawWindow> = (0..6).map(window).collect();
        let pretrain: Vec<RawWindow> = (100..130).map(window).collect();
        let test: Vec<RawWindow> = (200..203).map(window).collect();
        type Fit = fn(&[RawWindow], &dyn WindowSource, &ChannelSet, &BaselineConfig) -> Result<Box<dyn Baseline>, DetectorError>;
        let fits: [(&str, Fit); 4] = [
            ("osvm", |t, p, c, b| Ok(Box::new(osvm::Osvm::fit(t, p, c, b)?))),
            ("hmm_gp", |t, p, c, b| Ok(Box::new(hmm_gp::HmmGp::fit(t, p, c, b)?))),
            ("ae", |t, p, c, b| Ok(Box::new(autoencoder::Autoencoder::fit(t, p, c, b)?))),
            ("encdec_ad", |t, p, c, b| Ok(Box::new(encdec_ad::EncDecAd::fit(t, p, c, b)?))),
        ];
        for (name, fit) in fits {
            let margins =
                |budget: usize| fit(&train, &pretrain, &channels(), &config(budget)).expect("fits").margins(&test).expect("scores");
            let (held, spilled) = (margins(16), margins(0));
            assert_eq!(held, spilled, "{name}");
            assert!(held.iter().flat_map(|m| &m.margin).all(|v| v.is_finite()), "{name}");
        }
    }
}
