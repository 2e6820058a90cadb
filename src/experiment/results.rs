//! The results file of an experiment and the regression comparison between two of them.

use super::config::ExperimentFile;
use feedlab_detector::bootstrap::{BootstrapConfig, Interval};
use feedlab_detector::difficulty::Difficulty;
use feedlab_detector::difficulty::severity::Tercile;
use feedlab_detector::evaluation::{Difference, Positives, Summary, paired_difference};
use feedlab_detector::method::Method;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A method of a study: one of feedlab's, or an external detector whose scores
/// `feedlab evaluate` read (its name as given there; never a name of ours).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MethodId {
    /// A method of feedlab's.
    Ours(Method),
    /// An external detector's scores.
    External(String),
}

impl MethodId {
    /// The name in results files (`lstm_vae`, or the external name).
    pub fn name(&self) -> &str {
        match self {
            MethodId::Ours(m) => m.name(),
            MethodId::External(name) => name,
        }
    }

    /// The name in tables and legends.
    pub fn title(&self) -> &str {
        match self {
            MethodId::Ours(m) => m.title(),
            MethodId::External(name) => name,
        }
    }

    /// Whether this is `m`.
    pub fn is(&self, m: Method) -> bool {
        *self == MethodId::Ours(m)
    }
}

impl From<Method> for MethodId {
    fn from(m: Method) -> MethodId {
        MethodId::Ours(m)
    }
}

/// One method on one input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Input label (`features4`, `raw17`, ...).
    pub input: String,
    /// Method.
    pub method: MethodId,
    /// Metrics.
    pub summary: Summary,
    /// Summed wall time of its folds (fit and score), s.
    pub duration_secs: f64,
    /// Per anomaly type, detection by terciles of the anomaly's size.
    #[serde(default)]
    pub by_severity: BTreeMap<String, Vec<Tercile>>,
}

/// What the dataset was.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetInfo {
    /// Folder.
    pub path: String,
    /// Scenario name and seed.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Executions in the evaluated set, and of those anomalous.
    pub executions: usize,
    /// Anomalous executions in the evaluated set.
    pub anomalous: usize,
    /// Participants (folds).
    pub participants: usize,
    /// SHA-256 of the dataset's tables.
    pub content_sha256: BTreeMap<String, String>,
}

/// Two methods on one input: AUC of `first` minus AUC of `second`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Input label.
    pub input: String,
    /// The first method.
    pub first: MethodId,
    /// The second method.
    pub second: MethodId,
    /// The difference and its paired interval.
    pub difference: Difference,
}

/// A cross-robot study's cost of changing robots, for one method: the AUC of a model
/// tested on the other robot minus the AUC of the same training tested on its own robot,
/// paired over participants (each is tested on both robots).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferDifference {
    /// The row group tested on the other robot (`raw17_pr2_to_fr3`).
    pub across: String,
    /// The row group tested on the training robot (`raw17_pr2_to_pr2`).
    pub within: String,
    /// The method.
    pub method: MethodId,
    /// AUC across minus AUC within, with its paired interval.
    pub difference: Difference,
}

/// One part of the simulator's realism switched back to ideal: the study's ablation
/// methods on the dataset regenerated that way, against the realistic one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ablation {
    /// The part (`people`, `planning`, `sensors`, `clock`, `contacts`).
    pub part: String,
    /// The regenerated dataset's content hashes, per file.
    pub content_sha256: BTreeMap<String, String>,
    /// Its rows, labelled with the realistic study's inputs.
    pub rows: Vec<Row>,
    /// Per row: its AUC minus the realistic dataset's, paired over participants.
    pub differences: Vec<AblationDifference>,
    /// Anomaly types a one-liner solves (AUC ≥ 0.95) on it.
    pub one_liner_solved: usize,
}

/// One method's AUC with a part ideal minus with it real.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AblationDifference {
    /// Input label.
    pub input: String,
    /// The method.
    pub method: MethodId,
    /// AUC with the part ideal minus AUC realistic, with its paired interval.
    pub difference: Difference,
}

fn protocol_1() -> u32 {
    1
}

/// A results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// The evaluation protocol's version ([`feedlab_detector::evaluation::PROTOCOL_VERSION`];
    /// files from before it was recorded are version 1).
    #[serde(default = "protocol_1")]
    pub protocol_version: u32,
    /// Experiment name.
    pub experiment: String,
    /// Versions of feedlab and of its detector stack.
    pub versions: BTreeMap<String, String>,
    /// The dataset.
    pub dataset: DatasetInfo,
    /// The experiment's settings.
    pub config: ExperimentFile,
    /// One row per (input, method).
    pub rows: Vec<Row>,
    /// Every pair of methods on each input.
    #[serde(default)]
    pub comparisons: Vec<Comparison>,
    /// A cross-robot study's AUC differences, across minus within robot.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub transfer: Vec<TransferDifference>,
    /// How hard the evaluated set is without any learnt detector.
    #[serde(default)]
    pub difficulty: Option<Difficulty>,
    /// The difficulty report's ablation, one entry per part switched back to ideal.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ablation: Vec<Ablation>,
    /// Wall time of the whole run, s.
    pub duration_secs: f64,
}

impl Results {
    /// The row of `input` and `method`.
    pub fn row(&self, input: &str, method: &MethodId) -> Option<&Row> {
        self.rows.iter().find(|r| r.input == input && r.method == *method)
    }
}

/// One AUC of the baseline checked against the current results.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// Input label.
    pub input: String,
    /// Method.
    pub method: MethodId,
    /// `overall` or an anomaly type.
    pub what: String,
    /// Baseline AUC.
    pub baseline: f64,
    /// Current AUC (`None`: missing from the current results).
    pub current: Option<f64>,
    /// Current minus baseline, with its paired bootstrap interval over participants.
    pub change: Option<Difference>,
    /// Whether it counts as a fall.
    pub fell: bool,
}

/// Checks every AUC (overall and per anomaly type) of `baseline` against `current`: a
/// fall is a missing or NaN AUC, or one whose paired interval of (current − baseline)
/// lies wholly below −`tolerance` — a change the resampling of participants cannot
/// explain, so noise passes and a real fall does not.
pub fn check(baseline: &Results, current: &Results, tolerance: f64, bootstrap: &BootstrapConfig) -> Vec<Check> {
    let mut out = Vec::new();
    for b in &baseline.rows {
        let c = current.row(&b.input, &b.method);
        let mut push = |what: &str, base: f64, positives: Positives| {
            let now = c.map(|r| match positives {
                Positives::All => r.summary.auc,
                Positives::OfType(t) => r.summary.auc_per_type.get(t).copied().unwrap_or(f64::NAN),
            });
            let change = c.map(|r| paired_difference(&r.summary.statistics, &b.summary.statistics, positives, bootstrap));
            let fell = match (now, change) {
                // An interval that cannot be computed (too few resamples hold the type)
                // says nothing; a NaN AUC always fails.
                (Some(v), Some(d)) => v.is_nan() || d.interval.hi < -tolerance,
                _ => true,
            };
            out.push(Check {
                input: b.input.clone(),
                method: b.method.clone(),
                what: what.to_string(),
                baseline: base,
                current: now,
                change,
                fell,
            });
        };
        push("overall", b.summary.auc, Positives::All);
        for (t, base) in &b.summary.auc_per_type {
            push(t, *base, Positives::OfType(t));
        }
    }
    out
}

/// The interval of a check, for printing.
pub fn interval_text(i: Option<Interval>) -> String {
    i.map_or(String::new(), |i| format!("[{:+.3}, {:+.3}]", i.lo, i.hi))
}
