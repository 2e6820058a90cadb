//! The experiment file: which dataset (generated from a scenario when missing), which
//! inputs and methods, and every setting of the protocol and the detectors.

use anyhow::{Context, Result};
use feedlab_detector::baselines::BaselineConfig;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::evaluation::EvaluationConfig;
use feedlab_detector::lstm_vae::LstmVaeConfig;
use feedlab_detector::method::Method;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

fn train_set() -> String {
    "train".into()
}
fn pretrain_set() -> String {
    "pretrain".into()
}
fn pretrain_inputs() -> Vec<String> {
    vec!["raw17".into()]
}

/// An experiment TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Name, used in reports.
    pub name: String,
    /// Scenario to generate the dataset from (relative to the experiment file).
    pub scenario: PathBuf,
    /// Dataset folder (relative to the experiment file), generated when missing.
    pub dataset: PathBuf,
    /// The set whose participants are left out one at a time.
    #[serde(default = "train_set")]
    pub set: String,
    /// The pre-training set.
    #[serde(default = "pretrain_set")]
    pub pretrain_set: String,
    /// Inputs: `raw17`, `features4` or channel lists.
    pub inputs: Vec<String>,
    /// Inputs for which methods pre-train on the pre-training set (the paper: 17 signals).
    #[serde(default = "pretrain_inputs")]
    pub pretrain_inputs: Vec<String>,
    /// Methods, in column order.
    pub methods: Vec<Method>,
    /// Protocol settings.
    #[serde(default)]
    pub evaluation: EvaluationConfig,
    /// LSTM-VAE hyperparameters.
    #[serde(default)]
    pub lstm_vae: LstmVaeConfig,
    /// Baseline hyperparameters.
    #[serde(default)]
    pub baselines: BaselineConfig,
}

/// A loaded, checked experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The file's contents.
    pub file: ExperimentFile,
    /// Where it was read from.
    pub path: PathBuf,
    /// Scenario path, resolved.
    pub scenario: PathBuf,
    /// Dataset path, resolved.
    pub dataset: PathBuf,
    /// Parsed inputs.
    pub inputs: Vec<ChannelSet>,
}

impl Experiment {
    /// Reads and checks an experiment file.
    pub fn load(path: &Path) -> Result<Experiment> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let file: ExperimentFile = toml::from_str(&text).with_context(|| format!("{}: malformed experiment", path.display()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let inputs = file
            .inputs
            .iter()
            .map(|i| ChannelSet::parse(i).with_context(|| format!("{}: inputs", path.display())))
            .collect::<Result<Vec<_>>>()?;
        if inputs.is_empty() || file.methods.is_empty() {
            anyhow::bail!("{}: needs at least one input and one method", path.display());
        }
        file.lstm_vae.clone().check().with_context(|| format!("{}: [lstm_vae]", path.display()))?;
        if file.evaluation.min_alarm_steps == 0 {
            anyhow::bail!("{}: evaluation.min_alarm_steps must be at least 1", path.display());
        }
        Ok(Experiment { scenario: base.join(&file.scenario), dataset: base.join(&file.dataset), inputs, path: path.to_path_buf(), file })
    }
}
