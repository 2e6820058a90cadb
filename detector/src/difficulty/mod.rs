//! How hard a dataset is, measured without any learnt detector: the best single-channel
//! one-liner per anomaly type (Wu & Keogh's triviality test), nuisance cues that should
//! say nothing, and the between-participant share of nominal variation. Every choice
//! is made leave-one-person-out on the training participants only; the AUCs are of the
//! held-out participants, with bootstrap intervals over participants.

pub mod icc;
pub mod nuisance;
pub mod one_liner;
pub mod selection;
pub mod severity;

use crate::bootstrap::{BootstrapConfig, Interval};
use crate::evaluation::{Positives, Scored, auc, auc_interval};
use feedlab_dataset::Execution;
use selection::{Choice, Meta, Table, most_chosen, select};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A cue chosen per fold, and how it did on the held-out participants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChosenCue {
    /// The cue most folds chose.
    pub cue: String,
    /// How many folds chose it, of `folds`.
    pub chosen_in: usize,
    /// Folds.
    pub folds: usize,
    /// AUC of the held-out participants' statistics, pooled over folds.
    #[serde(with = "crate::json_f64")]
    pub auc: f64,
    /// Its bootstrap interval over participants.
    pub auc_interval: Interval,
    /// Each fold's choice.
    pub choices: Vec<Choice>,
}

/// A cue scored as it is (no choice made from the labels).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cue {
    /// Name.
    pub cue: String,
    /// AUC of every execution's value (high values flagging).
    #[serde(with = "crate::json_f64")]
    pub auc: f64,
    /// Its bootstrap interval over participants.
    pub auc_interval: Interval,
}

/// The difficulty report of one evaluated set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Difficulty {
    /// The best one-liner of each anomaly type, against the normal executions.
    pub one_liner_per_type: BTreeMap<String, ChosenCue>,
    /// The best one-liner for all anomalous executions at once.
    pub one_liner_pooled: ChosenCue,
    /// Nuisance cues (execution length, start of the feeding window, initial values),
    /// each scored as is over every execution.
    pub nuisance: Vec<Cue>,
    /// ICC(1) of nominal descriptors over participants (normal executions only): the
    /// signal descriptors of [`icc::DESCRIPTORS`], then the simulator's drawn behaviour
    /// (`behaviour.NAME`) where the dataset records it.
    pub icc: BTreeMap<String, Option<f64>>,
    /// Between-person CV of the same descriptors (the spread of the participants' means).
    #[serde(default)]
    pub between_cv: BTreeMap<String, Option<f64>>,
}

fn metas(executions: &[Execution]) -> Vec<Meta> {
    executions
        .iter()
        .map(|e| Meta {
            execution_id: e.info.execution_id,
            participant_id: e.info.participant_id,
            anomaly_type: e.label.anomaly_type.clone(),
        })
        .collect()
}

fn chosen(scored: &[Scored], choices: Vec<Choice>, positives: Positives, bootstrap: &BootstrapConfig) -> ChosenCue {
    let (cue, chosen_in) = most_chosen(&choices);
    ChosenCue {
        cue,
        chosen_in,
        folds: choices.len(),
        auc: auc(scored, positives),
        auc_interval: auc_interval(scored, positives, bootstrap),
        choices,
    }
}

/// Assesses `executions` (the evaluated set, every participant a fold).
pub fn assess(executions: &[Execution], bootstrap: &BootstrapConfig) -> Difficulty {
    let metas = metas(executions);
    let mut participants: Vec<u32> = metas.iter().map(|m| m.participant_id).collect();
    participants.sort_unstable();
    participants.dedup();
    let windows = one_liner::Windows::new(executions);
    let tables: BTreeMap<u32, Table> = participants.iter().map(|&p| (p, windows.table(executions, p))).collect();
    let mut types: Vec<String> = metas.iter().filter_map(|m| m.anomaly_type.clone()).collect();
    types.sort();
    types.dedup();
    let one_liner_per_type = types
        .iter()
        .map(|t| {
            let positives = Positives::OfType(t);
            let (scored, choices) = select(&metas, positives, |p| &tables[&p]);
            (t.clone(), chosen(&scored, choices, positives, bootstrap))
        })
        .collect();
    let (scored, choices) = select(&metas, Positives::All, |p| &tables[&p]);
    let one_liner_pooled = chosen(&scored, choices, Positives::All, bootstrap);
    let nuisance = nuisance::FAMILIES
        .iter()
        .flat_map(|family| {
            let table = nuisance::table(executions, family);
            (0..table.names.len())
                .map(|j| {
                    let scored: Vec<Scored> = metas
                        .iter()
                        .zip(&table.values)
                        .map(|(m, v)| Scored {
                            execution_id: m.execution_id,
                            participant_id: m.participant_id,
                            anomaly_type: m.anomaly_type.clone(),
                            statistic: v[j],
                        })
                        .collect();
                    Cue {
                        cue: table.names[j].clone(),
                        auc: auc(&scored, Positives::All),
                        auc_interval: auc_interval(&scored, Positives::All, bootstrap),
                    }
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let normal: Vec<&Execution> = executions.iter().filter(|e| !e.label.is_anomalous()).collect();
    let mut values: BTreeMap<String, Vec<(u32, f64)>> = icc::DESCRIPTORS
        .iter()
        .map(|d| (d.to_string(), normal.iter().map(|e| (e.info.participant_id, icc::descriptor(e, d))).collect()))
        .collect();
    for e in &normal {
        for (name, v) in &e.info.behaviour {
            values.entry(format!("behaviour.{name}")).or_default().push((e.info.participant_id, *v));
        }
    }
    let icc = values.iter().map(|(name, v)| (name.clone(), icc::icc1(v))).collect();
    let between_cv = values.iter().map(|(name, v)| (name.clone(), icc::between_cv(v))).collect();
    Difficulty { one_liner_per_type, one_liner_pooled, nuisance, icc, between_cv }
}
