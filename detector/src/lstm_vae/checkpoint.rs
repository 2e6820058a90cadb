//! A checkpoint folder: the weights (burn's burnpack record), the preprocessing, the
//! SVR, the calibrated constants, the config and a format version. Written to a
//! temporary sibling and renamed, so a failed save leaves nothing half-written.

use std::fs;
use std::path::Path;

use feedlab_dataset::atomic::{Artifact, write_dir};

use burn::module::Module;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::config::LstmVaeConfig;
use super::detector::{Calibration, FitReport, LstmVaeDetector};
use super::model::LstmVae;
use crate::backend;
use crate::channels::ChannelSet;
use crate::error::DetectorError;
use crate::preprocess::Preprocessor;
use crate::threshold::StateThreshold;

/// Bumped whenever the files' meaning changes; other versions are refused. 2: the SVR
/// acts on standardised scores and c is calibrated on executions the SVR did not see.
/// 3: `feedlab train` chooses c across people (cross-fitting), with the pool's medians.
/// 4: windows are read on a fixed clock from their first sample (`preprocess.json`
/// `step_secs`), as a stream reads them, not stretched to T steps.
/// 5: a point-wise study's checkpoint carries its pipeline (`pipeline.json`: per-run
/// normalisation, whitening, smoothing, relative margins, c per step), and series are
/// scored in chunks every `steps` samples with a shorter last one, as a stream reads them.
/// 6: the pipeline's margins are combined over time scales (`scales` per threshold, with
/// their maps), replacing one smoothing length.
pub const FORMAT_VERSION: u32 = 6;

const HEADER: &str = "checkpoint.json";
const CONFIG: &str = "config.json";
const PREPROCESS: &str = "preprocess.json";
const THRESHOLD: &str = "threshold.json";
const REPORT: &str = "training.json";
const WEIGHTS: &str = "model.bpk";
const PIPELINE: &str = "pipeline.json";

/// A detector checkpoint folder: what `train --force` may replace.
pub const CHECKPOINT: Artifact =
    Artifact { what: "a feedlab detector checkpoint", recognise: |dir| read_json::<Header>(dir, HEADER).is_ok() };

#[derive(Debug, Serialize, Deserialize)]
struct Header {
    format_version: u32,
    detector: String,
    channels: ChannelSet,
    written_by: String,
}

#[derive(Debug, Serialize, Deserialize)]
struct ThresholdFile {
    svr: StateThreshold,
    calibration: Calibration,
}

fn write_json<T: Serialize>(dir: &Path, name: &str, value: &T) -> Result<(), DetectorError> {
    let path = dir.join(name);
    let text = serde_json::to_string_pretty(value).map_err(|e| DetectorError::checkpoint(&path, e.to_string()))?;
    fs::write(&path, text).map_err(DetectorError::io(&path))
}

fn read_json<T: DeserializeOwned>(dir: &Path, name: &str) -> Result<T, DetectorError> {
    let path = dir.join(name);
    let text = fs::read_to_string(&path).map_err(DetectorError::io(&path))?;
    serde_json::from_str(&text).map_err(|e| DetectorError::checkpoint(&path, format!("malformed ({e})")))
}

impl LstmVaeDetector {
    /// Writes the checkpoint folder `dir`; an existing folder is replaced only with
    /// `force`.
    pub fn save(&self, dir: &Path, force: bool) -> Result<(), DetectorError> {
        write_dir(dir, force, &CHECKPOINT, |staging: &Path| -> Result<(), DetectorError> {
            let header = Header {
                format_version: FORMAT_VERSION,
                detector: "lstm_vae".into(),
                channels: self.channels().clone(),
                written_by: format!("feedlab-detector {}", env!("CARGO_PKG_VERSION")),
            };
            write_json(staging, HEADER, &header)?;
            write_json(staging, CONFIG, &*self.config)?;
            write_json(staging, PREPROCESS, &self.preprocessor)?;
            write_json(staging, THRESHOLD, &ThresholdFile { svr: self.threshold.clone(), calibration: self.calibration.clone() })?;
            write_json(staging, REPORT, &self.report)?;
            if let Some(pipeline) = &self.pipeline {
                write_json(staging, PIPELINE, pipeline)?;
            }
            let weights = staging.join(WEIGHTS);
            self.model.clone().save_file(&weights).map_err(|e| DetectorError::checkpoint(&weights, e.to_string()))
        })
    }

    /// Reads a checkpoint folder. With `channels`, also refuses a checkpoint trained on
    /// another channel set.
    pub fn load(dir: &Path, channels: Option<&ChannelSet>) -> Result<LstmVaeDetector, DetectorError> {
        if !dir.join(HEADER).is_file() {
            return Err(DetectorError::checkpoint(dir, format!("not a detector checkpoint (no {HEADER})")));
        }
        let header: Header = read_json(dir, HEADER)?;
        if header.format_version != FORMAT_VERSION {
            return Err(DetectorError::checkpoint(
                dir.join(HEADER),
                format!(
                    "format version {} (this build reads version {FORMAT_VERSION}: windows read on a fixed clock as a stream reads them, c chosen across people, a point-wise study's pipeline with its time scales); refit it: `feedlab train --data DATASET --out {} --force` (a point-wise study's model: run its `feedlab experiment` again)",
                    header.format_version,
                    dir.display()
                ),
            ));
        }
        if header.detector != "lstm_vae" {
            return Err(DetectorError::checkpoint(dir.join(HEADER), format!("a `{}` checkpoint, not an LSTM-VAE", header.detector)));
        }
        if let Some(expected) = channels
            && expected.names != header.channels.names
        {
            return Err(DetectorError::checkpoint(
                dir,
                format!(
                    "trained on channels `{}` ({}), not `{}` ({})",
                    header.channels.label,
                    header.channels.joined(),
                    expected.label,
                    expected.joined()
                ),
            ));
        }
        let config: LstmVaeConfig = read_json(dir, CONFIG)?;
        let config = config.check()?;
        let preprocessor: Preprocessor = read_json(dir, PREPROCESS)?;
        preprocessor.check().map_err(|problem| DetectorError::checkpoint(dir.join(PREPROCESS), problem))?;
        if preprocessor.channels != header.channels || preprocessor.steps != config.model.steps {
            return Err(DetectorError::checkpoint(dir.join(PREPROCESS), "does not match the checkpoint's channels or steps"));
        }
        let threshold: ThresholdFile = read_json(dir, THRESHOLD)?;
        if threshold.svr.latent != config.model.latent || !(threshold.svr.score_std > 0.0 && threshold.svr.score_mean.is_finite()) {
            return Err(DetectorError::checkpoint(
                dir.join(THRESHOLD),
                "the SVR's latent size does not match the config, or its score scale is not a positive number",
            ));
        }
        let report: FitReport = read_json(dir, REPORT)?;
        let weights = dir.join(WEIGHTS);
        let model = LstmVae::new(&config.model, header.channels.len(), &backend::device())
            .try_load_file(&weights)
            .map_err(|e| DetectorError::checkpoint(&weights, e.to_string()))?;
        let mut detector = LstmVaeDetector::from_parts(config, preprocessor, model, threshold.svr, threshold.calibration, report)?;
        if dir.join(PIPELINE).is_file() {
            let pipeline: crate::series_pipeline::SeriesPipeline = read_json(dir, PIPELINE)?;
            pipeline.check(&detector).map_err(|problem| DetectorError::checkpoint(dir.join(PIPELINE), problem))?;
            detector.pipeline = Some(pipeline);
        }
        Ok(detector)
    }
}
