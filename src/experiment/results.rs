//! The results file of an experiment and the regression comparison between two of them.

use super::config::ExperimentFile;
use feedlab_detector::evaluation::Summary;
use feedlab_detector::method::Method;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One method on one input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Input label (`features4`, `raw17`, ...).
    pub input: String,
    /// Method.
    pub method: Method,
    /// Metrics.
    pub summary: Summary,
    /// Summed wall time of its folds (fit and score), s.
    pub duration_secs: f64,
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

/// A results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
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
    /// Wall time of the whole run, s.
    pub duration_secs: f64,
}

impl Results {
    /// The row of `input` and `method`.
    pub fn row(&self, input: &str, method: Method) -> Option<&Row> {
        self.rows.iter().find(|r| r.input == input && r.method == method)
    }
}

/// One AUC that fell.
#[derive(Debug, Clone, PartialEq)]
pub struct Drop {
    /// Input label.
    pub input: String,
    /// Method.
    pub method: Method,
    /// `overall` or an anomaly type.
    pub what: String,
    /// Baseline AUC.
    pub baseline: f64,
    /// Current AUC (`None`: missing from the current results).
    pub current: Option<f64>,
}

/// Every AUC (overall and per anomaly type) of `baseline` that `current` lacks or has
/// lower by more than `tolerance`.
pub fn drops(baseline: &Results, current: &Results, tolerance: f64) -> Vec<Drop> {
    let mut out = Vec::new();
    for b in &baseline.rows {
        let c = current.row(&b.input, b.method);
        let mut check = |what: &str, base: f64, now: Option<f64>| {
            if now.is_none_or(|v| v < base - tolerance) {
                out.push(Drop { input: b.input.clone(), method: b.method, what: what.to_string(), baseline: base, current: now });
            }
        };
        check("overall", b.summary.auc, c.map(|r| r.summary.auc));
        for (t, base) in &b.summary.auc_per_type {
            check(t, *base, c.and_then(|r| r.summary.auc_per_type.get(t).copied()));
        }
    }
    out
}
