//! One pre-training that every fit starts from (`[training] pretraining = "shared"`):
//! the pre-training windows alone fit the preprocessing and pre-train the weights, and
//! each fit of a study (every fold, every cross-fitting group) or of `feedlab train`
//! fine-tunes a copy. Pre-training on 20,000 executions then costs once, not once per fit.

use std::collections::HashMap;
use std::sync::{Arc, LazyLock, Mutex};

use super::config::CheckedConfig;
use super::model::LstmVae;
use super::training::{EpochReport, StageReport, split, train_stage};
use crate::backend;
use crate::channels::ChannelSet;
use crate::error::DetectorError;
use crate::preprocess::Preprocessor;
use crate::sequence_store::SequenceStore;
use crate::window_source::WindowSource;

/// Weights pre-trained on a pre-training set with the preprocessing fitted on it.
#[derive(Debug, Clone)]
pub struct Pretrained {
    /// The preprocessing every fit that starts from it uses.
    pub preprocessor: Preprocessor,
    /// The pre-trained model (on the training device).
    pub model: LstmVae,
    /// How pre-training went.
    pub report: StageReport,
}

impl Pretrained {
    /// Pre-trains on `source` (two passes: the scaling, then the sequences, held within
    /// `training.pretrain_memory_mib`).
    pub fn fit(
        source: &dyn WindowSource,
        channels: &ChannelSet,
        config: &CheckedConfig,
        on_epoch: &mut dyn FnMut(&EpochReport),
    ) -> Result<Pretrained, DetectorError> {
        let preprocessor = Preprocessor::fit_source(channels, source, config.model.steps)?;
        let (model, report) = pretrain(&preprocessor, source, channels, config, on_epoch)?;
        let report = report.ok_or_else(|| {
            DetectorError::NotEnoughData(
                "training.pretraining = \"shared\" pre-trains on the pre-training set alone, which needs at least 2 normal sequences, found fewer".into(),
            )
        })?;
        Ok(Pretrained { preprocessor, model, report })
    }

    /// The pre-training of `source` with `config`: fitted by the first fit of this process
    /// that asks for it, and shared with every later one (the same windows and settings
    /// give the same weights, so sharing changes no result). A source that cannot name
    /// itself without being read ([`WindowSource::identity`]) is pre-trained on each time.
    pub fn shared(
        source: &dyn WindowSource,
        channels: &ChannelSet,
        config: &CheckedConfig,
        on_epoch: &mut dyn FnMut(&EpochReport),
    ) -> Result<Pretrained, DetectorError> {
        let Some(identity) = source.identity() else {
            return Pretrained::fit(source, channels, config, on_epoch);
        };
        let settings = serde_json::to_string(&**config).map_err(|e| DetectorError::Backend(format!("settings as JSON: {e}")))?;
        fn poisoned<T>(_: T) -> DetectorError {
            DetectorError::Backend("a fit that pre-trained for the others panicked while it held the pre-training".into())
        }
        let slot = MEMO.lock().map_err(poisoned)?.entry(format!("{identity} {settings}")).or_default().clone();
        // One slot per pre-training: a fit that finds it being fitted waits for it.
        let mut held = slot.lock().map_err(poisoned)?;
        if let Some(done) = &*held {
            return Ok(done.clone());
        }
        let done = Pretrained::fit(source, channels, config, on_epoch)?;
        *held = Some(done.clone());
        Ok(done)
    }
}

/// The model initialised from `config`'s seed and pre-trained on the windows of `source`
/// read through `preprocessor` (in one pass, held within `training.pretrain_memory_mib`),
/// with the stage's report; as initialised, without a report, when `source` has fewer
/// than 2 sequences. Shared pre-training and a fit pre-training for itself both do this.
pub(crate) fn pretrain(
    preprocessor: &Preprocessor,
    source: &dyn WindowSource,
    channels: &ChannelSet,
    config: &CheckedConfig,
    on_epoch: &mut dyn FnMut(&EpochReport),
) -> Result<(LstmVae, Option<StageReport>), DetectorError> {
    let t = &config.training;
    let train_device = backend::device().autodiff();
    let model = backend::seeded(&train_device, t.seed, || LstmVae::new(&config.model, channels.len(), &train_device));
    let store = SequenceStore::preprocessed(source, preprocessor, t.pretrain_memory_mib)?;
    if store.len() < 2 {
        return Ok((model, None));
    }
    let (tr, va) = split(store.len(), t.validation_fraction, t.seed.wrapping_add(1));
    let (model, report) = train_stage(model, &store.view(tr), &store.view(va), config, "pretrain", &train_device, on_epoch)?;
    Ok((model, Some(report)))
}

/// The pre-trainings of this process, by pre-training set and settings (a model each,
/// a few hundred KB; a study has one per input).
type Slot = Arc<Mutex<Option<Pretrained>>>;
static MEMO: LazyLock<Mutex<HashMap<String, Slot>>> = LazyLock::new(Default::default);
