//! The experiment file: which dataset (generated from a scenario when missing, or an
//! imported series dataset), which inputs and methods, and every setting of the
//! protocol and the detectors.

use anyhow::{Context, Result};
use feedlab_dataset::store::Kind;
use feedlab_detector::baselines::BaselineConfig;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::evaluation::EvaluationConfig;
use feedlab_detector::lstm_vae::{LstmVaeConfig, Pretraining};
use feedlab_detector::method::Method;
use feedlab_detector::pointwise::PointwiseConfig;
use feedlab_sim::realism::Part;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

fn train_set() -> String {
    "train".into()
}
fn pretrain_set() -> String {
    "pretrain".into()
}
fn all_inputs() -> Vec<String> {
    vec!["all".into()]
}
fn pretrain_inputs() -> Vec<String> {
    vec!["raw17".into()]
}

/// A second dataset of the same people fed by another robot: the study trains on each
/// dataset and tests on both, so every (training robot, test robot) pair is a row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferFile {
    /// The main dataset's robot, as rows name it (`pr2`).
    pub name: String,
    /// The other dataset's robot (`fr3`).
    pub other: String,
    /// The other dataset's scenario (relative to the experiment file).
    pub scenario: PathBuf,
    /// The other dataset's folder (relative to the experiment file), generated when missing.
    pub dataset: PathBuf,
}

/// An experiment TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Name, used in reports.
    pub name: String,
    /// Scenario to generate the dataset from (relative to the experiment file); none for
    /// an imported dataset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<PathBuf>,
    /// Dataset folder (relative to the experiment file), generated when missing.
    pub dataset: PathBuf,
    /// The set whose participants are left out one at a time.
    #[serde(default = "train_set")]
    pub set: String,
    /// The pre-training set.
    #[serde(default = "pretrain_set")]
    pub pretrain_set: String,
    /// Inputs: `raw17`, `features4` or channel lists; for an imported dataset `all` or
    /// lists of its columns.
    #[serde(default = "all_inputs")]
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
    /// The point-wise protocol (imported series datasets).
    #[serde(default)]
    pub pointwise: PointwiseConfig,
    /// Train on one robot's executions, test on another's (the cross-robot study).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transfer: Option<TransferFile>,
    /// The difficulty report's options.
    #[serde(default, skip_serializing_if = "DifficultyFile::is_default")]
    pub difficulty: DifficultyFile,
}

/// The `[difficulty]` section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DifficultyFile {
    /// Parts of the simulator's realism to switch back to ideal one at a time (`people`,
    /// `planning`, `sensors`, `clock`): each regenerates the dataset from the scenario
    /// with that part ideal and runs the nominal band and the LSTM-VAE on it.
    #[serde(default)]
    pub ablate: Vec<Part>,
}

impl DifficultyFile {
    fn is_default(&self) -> bool {
        self == &DifficultyFile::default()
    }
}

/// The other robot's dataset of a cross-robot study, resolved.
#[derive(Debug, Clone)]
pub struct Transfer {
    /// The main dataset's robot name.
    pub name: String,
    /// The other robot's name.
    pub other: String,
    /// Its scenario path.
    pub scenario: PathBuf,
    /// Its dataset path.
    pub dataset: PathBuf,
}

/// A loaded, checked experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The file's contents.
    pub file: ExperimentFile,
    /// Where it was read from (`None`: made on the command line).
    pub path: Option<PathBuf>,
    /// Scenario path, resolved.
    pub scenario: Option<PathBuf>,
    /// Dataset path, resolved.
    pub dataset: PathBuf,
    /// Simulated feeding executions or an imported series dataset.
    pub kind: Kind,
    /// Parsed inputs (feeding datasets; series inputs are parsed against the dataset's
    /// columns when it is read).
    pub inputs: Vec<ChannelSet>,
    /// The other robot's dataset of a cross-robot study.
    pub transfer: Option<Transfer>,
}

impl Experiment {
    /// Reads and checks an experiment file.
    pub fn load(path: &Path) -> Result<Experiment> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let file: ExperimentFile = toml::from_str(&text).with_context(|| format!("{}: malformed experiment", path.display()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        Experiment::check(file, Some(path), base).with_context(|| format!("{}", path.display()))
    }

    /// An experiment on an existing (typically imported) dataset, from the command line.
    pub fn for_dataset(dataset: &Path, methods: Vec<Method>, inputs: Vec<String>) -> Result<Experiment> {
        let name = dataset.file_name().map_or_else(|| "dataset".to_string(), |n| n.to_string_lossy().into_owned());
        let file = ExperimentFile {
            name,
            scenario: None,
            dataset: dataset.to_path_buf(),
            set: train_set(),
            pretrain_set: pretrain_set(),
            inputs: if inputs.is_empty() { all_inputs() } else { inputs },
            pretrain_inputs: pretrain_inputs(),
            methods,
            evaluation: EvaluationConfig::default(),
            lstm_vae: LstmVaeConfig::default(),
            baselines: BaselineConfig::default(),
            pointwise: PointwiseConfig::default(),
            transfer: None,
            difficulty: DifficultyFile::default(),
        };
        Experiment::check(file, None, Path::new(""))
    }

    fn check(file: ExperimentFile, path: Option<&Path>, base: &Path) -> Result<Experiment> {
        let dataset = base.join(&file.dataset);
        let scenario = file.scenario.as_ref().map(|s| base.join(s));
        let kind = if dataset.join(feedlab_dataset::store::MANIFEST_FILE).is_file() {
            feedlab_dataset::store::kind(&dataset)?
        } else if scenario.is_some() {
            Kind::Feeding
        } else {
            anyhow::bail!("dataset {} does not exist and no scenario is given to generate it", dataset.display());
        };
        if kind == Kind::Feeding && scenario.is_none() {
            anyhow::bail!("a simulated dataset needs its `scenario` (to check it is current)");
        }
        let inputs = match kind {
            Kind::Feeding => file.inputs.iter().map(|i| ChannelSet::parse(i).context("inputs")).collect::<Result<Vec<_>>>()?,
            Kind::Series => Vec::new(),
        };
        if file.inputs.is_empty() || file.methods.is_empty() {
            anyhow::bail!("needs at least one input and one method");
        }
        file.lstm_vae.clone().check().context("[lstm_vae]")?;
        check_shared_pretraining(&file, kind, &inputs).context("[lstm_vae.training]")?;
        file.pointwise.check().context("[pointwise]")?;
        file.evaluation.check().context("[evaluation]")?;
        file.baselines.check().context("[baselines]")?;
        let transfer = file.transfer.as_ref().map(|t| check_transfer(t, kind, base)).transpose().context("[transfer]")?;
        check_ablation(&file.difficulty, kind, transfer.is_some()).context("[difficulty]")?;
        Ok(Experiment { scenario, dataset, kind, inputs, path: path.map(Path::to_path_buf), file, transfer })
    }

    /// The results folder: `out` if given, else `out/experiments/NAME`.
    pub fn out_dir(&self, out: Option<&Path>) -> PathBuf {
        out.map_or_else(|| PathBuf::from("out/experiments").join(&self.file.name), Path::to_path_buf)
    }

    /// The experiment as TOML, for the results folder.
    pub fn toml(&self) -> Result<String> {
        match &self.path {
            Some(p) => std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display())),
            None => toml::to_string(&self.file).context("writing the experiment as TOML"),
        }
    }
}

/// Shared pre-training fits the LSTM-VAE's scaling on the pre-training set, so every
/// input the LSTM-VAE runs on must pre-train (a fold would otherwise fail at its fit,
/// after the others ran).
fn check_shared_pretraining(file: &ExperimentFile, kind: Kind, inputs: &[ChannelSet]) -> Result<()> {
    let lstm_vae = file.methods.iter().any(|m| matches!(m, Method::LstmVae | Method::LstmVaeFixed));
    if file.lstm_vae.training.pretraining != Pretraining::Shared || !lstm_vae {
        return Ok(());
    }
    if kind == Kind::Series {
        anyhow::bail!(
            "lstm_vae.training.pretraining = \"shared\" pre-trains on a pre-training set of feeding executions; a point-wise study of imported series has none (leave it at \"each_fit\")"
        );
    }
    match inputs.iter().find(|i| !file.pretrain_inputs.contains(&i.label)) {
        Some(input) => anyhow::bail!(
            "lstm_vae.training.pretraining = \"shared\" fits the scaling on the pre-training set, but input `{}` is not in `pretrain_inputs` (so it has none): add it there, or leave pretraining at \"each_fit\"",
            input.label
        ),
        None => Ok(()),
    }
}

fn check_ablation(d: &DifficultyFile, kind: Kind, transfer: bool) -> Result<()> {
    if d.ablate.is_empty() {
        return Ok(());
    }
    if kind != Kind::Feeding || transfer {
        anyhow::bail!("`ablate` regenerates a simulated dataset with one part ideal: it needs a simulated study of one robot");
    }
    let mut seen = d.ablate.clone();
    seen.sort_unstable();
    if let Some(w) = seen.windows(2).find(|w| w[0] == w[1]) {
        anyhow::bail!("`ablate` names `{}` twice", w[0].name());
    }
    Ok(())
}

fn check_transfer(t: &TransferFile, kind: Kind, base: &Path) -> Result<Transfer> {
    if kind != Kind::Feeding {
        anyhow::bail!("a cross-robot study needs simulated feeding datasets");
    }
    for (key, name) in [("name", &t.name), ("other", &t.other)] {
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric()) {
            anyhow::bail!("`{key}` = \"{name}\": a robot's name in row labels is letters and digits");
        }
    }
    if t.name == t.other {
        anyhow::bail!("`name` and `other` are both `{}`: name the two robots apart", t.name);
    }
    Ok(Transfer { name: t.name.clone(), other: t.other.clone(), scenario: base.join(&t.scenario), dataset: base.join(&t.dataset) })
}

#[cfg(test)]
mod tests {
    use feedlab_detector::calibration::{CalibrationConfig, CrossFitGroups};

    #[test]
    fn cross_fit_groups_read_as_a_number_or_people_and_anything_else_is_refused_by_name() {
        let read = |text: &str| toml::from_str::<CalibrationConfig>(text).map(|c| c.groups);
        assert_eq!(read("").expect("default"), CrossFitGroups::Count(2));
        assert_eq!(read("groups = \"people\"").expect("people"), CrossFitGroups::EachPerson);
        assert_eq!(read("groups = 3").expect("a number"), CrossFitGroups::Count(3));
        let err = read("groups = \"half\"").expect_err("refused").to_string();
        assert!(err.contains("groups") && err.contains("\"half\""), "{err}");
        let each = CalibrationConfig { groups: CrossFitGroups::EachPerson, ..Default::default() };
        let back = toml::to_string(&each).expect("written");
        assert!(back.contains("groups = \"people\""), "{back}");
    }
}
