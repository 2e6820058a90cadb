//! The whole LSTM-VAE detector: preprocessing, model, state-based threshold and the
//! calibrated constants, fitted from executions in one call.

use std::time::Instant;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use burn::module::Module;
use feedlab_dataset::Execution;
use serde::{Deserialize, Serialize};

use super::config::{CheckedConfig, LstmVaeConfig, Pretraining};
use super::data::Sequences;
use super::host_step::HostModel;
use super::inference::{StreamingDetector, score_ragged};
use super::model::LstmVae;
use super::pretrained::{Pretrained, pretrain};
use super::training::{EpochReport, StageReport, split, train_stage};
use crate::backend;
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;
use crate::threshold::{StateThreshold, ThresholdKind, alarm_statistic, c_for_false_alarm_rate, margins};
use crate::window_source::WindowSource;

/// The constants c chosen on normal calibration executions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// c of the state-based threshold.
    pub c_state_based: f64,
    /// c of the fixed threshold.
    pub c_fixed: f64,
    /// Normal calibration executions they were chosen on (held out from the weights,
    /// early stopping and the SVR).
    pub executions: usize,
    /// The false-alarm rate aimed at.
    pub target_false_alarm_rate: f64,
    /// When c was chosen across people (`feedlab train` on several participants): how,
    /// and the within-people c it replaced. `None`: c is the within-people one.
    #[serde(default)]
    pub across_people: Option<super::AcrossPeople>,
}

impl Calibration {
    /// c of the threshold `kind`.
    pub fn c(&self, kind: ThresholdKind) -> f64 {
        match kind {
            ThresholdKind::StateBased => self.c_state_based,
            ThresholdKind::Fixed => self.c_fixed,
        }
    }
}

/// The four disjoint parts of the normal training sequences.
struct Parts {
    weights: Vec<usize>,
    early_stopping: Vec<usize>,
    svr: Vec<usize>,
    calibration: Vec<usize>,
}

impl Parts {
    const MIN: usize = 4;

    /// `holdout` of `n` (at least 2) for the threshold, split in half between the SVR
    /// and c; of the rest, `validation` for early stopping (at least 1 of each).
    fn new(n: usize, validation: f64, holdout: f64, seed: u64) -> Parts {
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed.wrapping_add(2)));
        let held = ((n as f64 * holdout).round() as usize).clamp(2, n - 2);
        let threshold = order.split_off(n - held);
        let (svr, calibration) = threshold.split_at(held / 2);
        let (w, v) = split(order.len(), validation, seed);
        Parts {
            weights: w.iter().map(|&i| order[i]).collect(),
            early_stopping: v.iter().map(|&i| order[i]).collect(),
            svr: svr.to_vec(),
            calibration: calibration.to_vec(),
        }
    }
}

/// How fitting went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Pre-training (if any), then fine-tuning.
    pub stages: Vec<StageReport>,
    /// Steps the SVR was fitted on, and of how many.
    pub svr_points: (usize, usize),
    /// Normal training sequences used for the weights, early stopping, the SVR and c.
    #[serde(default)]
    pub split: (usize, usize, usize, usize),
    /// The tensor backend.
    pub backend: String,
    /// Wall time of the whole fit.
    pub duration_secs: f64,
}

/// A fitted LSTM-VAE detector.
#[derive(Debug)]
pub struct LstmVaeDetector {
    /// Its hyperparameters.
    pub config: CheckedConfig,
    /// Its preprocessing.
    pub preprocessor: Preprocessor,
    /// The model, in inference mode.
    pub model: LstmVae,
    /// The state-based threshold's SVR.
    pub threshold: StateThreshold,
    /// The default constants c.
    pub calibration: Calibration,
    /// How it was fitted.
    pub report: FitReport,
    /// The point-wise pipeline of the study that saved it (imported series only): how
    /// rows are normalised, margins smoothed and made relative, and its c per step.
    pub pipeline: Option<crate::series_pipeline::SeriesPipeline>,

    /// The model on the host, for streaming and batch scoring.
    pub(crate) host: HostModel,
}

/// Per-step scores of one execution's feeding window.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutionScores {
    /// Execution id.
    pub execution_id: u32,
    /// Time of each step of the model's clock, s, counted as the execution counts time.
    pub time_s: Vec<f64>,
    /// Anomaly score per step.
    pub score: Vec<f64>,
    /// SVR(z_t): the expected score at the step's latent state.
    pub expected: Vec<f64>,
    /// Latent mean per step.
    pub z: Vec<Vec<f32>>,
}

impl ExecutionScores {
    /// Score minus the threshold without its constant c.
    pub fn margins(&self, kind: ThresholdKind) -> Vec<f64> {
        crate::threshold::margins(kind, &self.score, &self.expected)
    }

    /// The margins of `kind` with their step times, as every method reports them.
    pub fn step_margins(&self, kind: ThresholdKind) -> StepMargins {
        StepMargins { execution_id: self.execution_id, time_s: self.time_s.clone(), margin: self.margins(kind) }
    }

    /// The threshold eta_t of each step.
    pub fn thresholds(&self, kind: ThresholdKind, c: f64) -> Vec<f64> {
        match kind {
            ThresholdKind::StateBased => self.expected.iter().map(|e| e + c).collect(),
            ThresholdKind::Fixed => vec![c; self.score.len()],
        }
    }

    /// The step at which the alarm is raised, if it is.
    pub fn alarm_step(&self, kind: ThresholdKind, c: f64, min_steps: usize) -> Option<usize> {
        let mut counter = crate::threshold::AlarmCounter::new(min_steps);
        for (s, t) in self.score.iter().zip(self.thresholds(kind, c)) {
            counter.push(*s, t);
        }
        counter.alarm_step()
    }

    /// The protocol's execution statistic (counting steps from `onset_s` on, for an
    /// anomalous execution): alarm exactly when it exceeds c.
    pub fn statistic(&self, kind: ThresholdKind, min_steps: usize, onset_s: Option<f64>) -> f64 {
        crate::evaluation::execution_statistic(&self.time_s, &self.margins(kind), min_steps, onset_s)
    }
}

impl LstmVaeDetector {
    /// Fits the detector on the normal executions of `train` (after pre-training on the
    /// normal executions of `pretrain`, when given). Anomalous executions are ignored.
    pub fn fit(
        train: &[Execution],
        pretrain: &[Execution],
        channels: &ChannelSet,
        config: LstmVaeConfig,
        on_epoch: &mut dyn FnMut(&EpochReport),
    ) -> Result<LstmVaeDetector, DetectorError> {
        Self::fit_windows(&channels.normal_windows(train)?, &channels.normal_windows(pretrain)?, channels, config, on_epoch)
    }

    /// Fits the detector on normal sequences: feeding windows of non-anomalous
    /// executions, or anomaly-free chunks of imported series. The pre-training windows
    /// are read in one pass, preprocessed as they come, and held within
    /// `training.pretrain_memory_mib` ([`crate::sequence_store::SequenceStore`]).
    pub fn fit_windows(
        train_windows: &[RawWindow],
        pretrain_windows: &dyn WindowSource,
        channels: &ChannelSet,
        config: LstmVaeConfig,
        on_epoch: &mut dyn FnMut(&EpochReport),
    ) -> Result<LstmVaeDetector, DetectorError> {
        let started = Instant::now();
        let config = config.check()?;
        let t = &config.training;
        if train_windows.len() < Parts::MIN {
            return Err(DetectorError::NotEnoughData(format!(
                "training needs at least {} normal sequences (for the weights, early stopping, the SVR and c), the training data has {}",
                Parts::MIN,
                train_windows.len()
            )));
        }
        let (preprocessor, model, mut stages) = match t.pretraining {
            Pretraining::EachFit => Self::pretrain_for_this_fit(train_windows, pretrain_windows, channels, &config, on_epoch)?,
            Pretraining::Shared => {
                let shared = Pretrained::shared(pretrain_windows, channels, &config, on_epoch)?;
                (shared.preprocessor, shared.model, vec![shared.report])
            }
        };
        let sequences = |windows: &[RawWindow]| -> Result<Sequences, DetectorError> {
            let rows = windows.iter().map(|w| preprocessor.window(w)).collect::<Result<Vec<_>, _>>()?;
            Ok(Sequences::from_rows(config.model.steps, channels.len(), rows))
        };
        let subset = |all: &Sequences, idx: &[usize]| Sequences {
            steps: all.steps,
            width: all.width,
            data: idx.iter().map(|&i| all.data[i].clone()).collect(),
        };
        let train_device = backend::device().autodiff();
        let all = sequences(train_windows)?;
        let parts = Parts::new(all.len(), t.validation_fraction, config.threshold.holdout_fraction, t.seed);
        let valid = subset(&all, &parts.early_stopping);
        let (model, report) = train_stage(model, &subset(&all, &parts.weights), &valid, &config, "train", &train_device, on_epoch)?;
        stages.push(report);
        let model = model.valid();

        // The SVR and c each come from normal executions of their own, which neither the
        // weights nor early stopping saw, so the false-alarm rate c was chosen for is
        // not optimistic.
        let host = model.host()?;
        // The SVR and c see whole windows, read as scoring and the stream read them.
        let whole = |idx: &[usize]| -> Result<Vec<Vec<Vec<f32>>>, DetectorError> {
            idx.iter().map(|&i| preprocessor.scoring_rows(&train_windows[i])).collect()
        };
        let svr_scored = score_ragged(&host, &whole(&parts.svr)?, t.batch_size);
        let z: Vec<Vec<f32>> = svr_scored.iter().flat_map(|s| s.z.iter().cloned()).collect();
        let scores: Vec<f32> = svr_scored.iter().flat_map(|s| s.score.iter().copied()).collect();
        let threshold = StateThreshold::fit(&z, &scores, &config.threshold, t.seed)?;
        let scored = score_ragged(&host, &whole(&parts.calibration)?, t.batch_size);
        let min_steps = config.threshold.min_alarm_steps;
        let rate = config.threshold.target_false_alarm_rate;
        let calibration_scores: Vec<(Vec<f64>, Vec<f64>)> = scored
            .iter()
            .map(|s| (s.score.iter().map(|&v| v as f64).collect(), s.z.iter().map(|z| threshold.expected(z)).collect()))
            .collect();
        let stats = |kind: ThresholdKind| -> Vec<f64> {
            calibration_scores.iter().map(|(score, expected)| alarm_statistic(&margins(kind, score, expected), min_steps)).collect()
        };
        let calibration = Calibration {
            c_state_based: c_for_false_alarm_rate(&stats(ThresholdKind::StateBased), rate),
            c_fixed: c_for_false_alarm_rate(&stats(ThresholdKind::Fixed), rate),
            executions: scored.len(),
            target_false_alarm_rate: rate,
            across_people: None,
        };
        let report = FitReport {
            stages,
            svr_points: (threshold.fitted_points, threshold.available_points),
            split: (parts.weights.len(), parts.early_stopping.len(), parts.svr.len(), parts.calibration.len()),
            backend: backend::name().to_string(),
            duration_secs: started.elapsed().as_secs_f64(),
        };
        Ok(LstmVaeDetector { config, preprocessor, model, threshold, calibration, report, pipeline: None, host })
    }

    /// The preprocessing fitted on this fit's training windows, and the model pre-trained
    /// with it on `pretrain_windows`, with the stage's report if it pre-trained.
    fn pretrain_for_this_fit(
        train_windows: &[RawWindow],
        pretrain_windows: &dyn WindowSource,
        channels: &ChannelSet,
        config: &CheckedConfig,
        on_epoch: &mut dyn FnMut(&EpochReport),
    ) -> Result<(Preprocessor, LstmVae, Vec<StageReport>), DetectorError> {
        let preprocessor = Preprocessor::fit(channels, train_windows, config.model.steps)?;
        let (model, report) = pretrain(&preprocessor, pretrain_windows, channels, config, on_epoch)?;
        Ok((preprocessor, model, report.into_iter().collect()))
    }

    pub(crate) fn from_parts(
        config: CheckedConfig,
        preprocessor: Preprocessor,
        model: LstmVae,
        threshold: StateThreshold,
        calibration: Calibration,
        report: FitReport,
    ) -> Result<LstmVaeDetector, DetectorError> {
        let host = model.host()?;
        Ok(LstmVaeDetector { config, preprocessor, model, threshold, calibration, report, pipeline: None, host })
    }

    /// The channels it reads.
    pub fn channels(&self) -> &ChannelSet {
        &self.preprocessor.channels
    }

    /// Scores the feeding windows of `executions` (batch mode).
    pub fn score(&self, executions: &[Execution]) -> Result<Vec<ExecutionScores>, DetectorError> {
        self.score_windows(&self.channels().windows(executions)?)
    }

    /// Scores windows (batch mode): feeding windows or chunks of a series, each read on
    /// the model's clock from its first sample to its last, as a stream of the same
    /// samples reads it.
    pub fn score_windows(&self, windows: &[RawWindow]) -> Result<Vec<ExecutionScores>, DetectorError> {
        let rows = windows.iter().map(|w| self.preprocessor.scoring_rows(w)).collect::<Result<Vec<_>, _>>()?;
        let scored = score_ragged(&self.host, &rows, self.config.training.batch_size);
        Ok(windows
            .iter()
            .zip(scored)
            .map(|(w, s)| ExecutionScores {
                execution_id: w.id,
                time_s: self.preprocessor.step_times(w),
                score: s.score.iter().map(|&v| v as f64).collect(),
                expected: s.z.iter().map(|z| self.threshold.expected(z)).collect(),
                z: s.z,
            })
            .collect())
    }

    /// A streaming detector with the calibrated c of `kind`.
    pub fn stream(&self, kind: ThresholdKind) -> StreamingDetector<'_> {
        StreamingDetector::new(self, kind, self.calibration.c(kind))
    }

    /// A streaming detector with an explicit c.
    pub fn stream_with_c(&self, kind: ThresholdKind, c: f64) -> StreamingDetector<'_> {
        StreamingDetector::new(self, kind, c)
    }
}
