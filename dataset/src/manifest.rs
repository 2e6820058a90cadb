//! `manifest.json`: what a dataset holds, where it came from, and a hash of its content.

use crate::channels::{Channel, FEATURES, SIGNALS};
use crate::record::Execution;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Version of the on-disk layout; readers refuse other versions. 2: the tables are
/// folders of parts ([`crate::parts`]); 1 had one file per table.
pub const FORMAT_VERSION: u32 = 2;

/// A channel as the manifest describes it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChannelSpec {
    /// Column name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// What it measures.
    pub description: String,
}

impl From<&Channel> for ChannelSpec {
    fn from(c: &Channel) -> Self {
        ChannelSpec { name: c.name.into(), unit: c.unit.into(), description: c.description.into() }
    }
}

/// Where the data came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// Scenario name.
    pub scenario: String,
    /// The scenario file's text, verbatim.
    pub scenario_toml: String,
    /// Seed the executions were drawn from.
    pub seed: u64,
    /// The scenario file's path as it was given (its `scene` is relative to it).
    pub scenario_path: String,
    /// Program and version that wrote the dataset (e.g. `feedlab-sim 0.1.0`).
    pub generator: String,
    /// MuJoCo version the simulator linked.
    pub mujoco_version: String,
}

/// Counts of what the dataset holds.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// Executions in all.
    pub executions: usize,
    /// Anomalous executions.
    pub anomalous: usize,
    /// 20 Hz samples in all.
    pub samples: usize,
    /// Executions per set.
    pub per_set: BTreeMap<String, usize>,
    /// Executions per participant id.
    pub per_participant: BTreeMap<u32, usize>,
    /// Executions per anomaly type (`none` for non-anomalous ones).
    pub per_label: BTreeMap<String, usize>,
}

impl Counts {
    /// Counts the executions.
    pub fn of(executions: &[Execution]) -> Counts {
        let mut counts = Counts { executions: executions.len(), ..Counts::default() };
        for e in executions {
            counts.samples += e.samples.len();
            counts.anomalous += usize::from(e.label.is_anomalous());
            *counts.per_set.entry(e.info.set.clone()).or_default() += 1;
            *counts.per_participant.entry(e.info.participant_id).or_default() += 1;
            let label = e.label.anomaly_type.clone().unwrap_or_else(|| "none".into());
            *counts.per_label.entry(label).or_default() += 1;
        }
        counts
    }

    /// Adds the counts of other executions (a part or a shard) to these.
    pub fn add(&mut self, other: &Counts) {
        self.executions += other.executions;
        self.anomalous += other.anomalous;
        self.samples += other.samples;
        for (k, v) in &other.per_set {
            *self.per_set.entry(k.clone()).or_default() += v;
        }
        for (k, v) in &other.per_participant {
            *self.per_participant.entry(*k).or_default() += v;
        }
        for (k, v) in &other.per_label {
            *self.per_label.entry(k.clone()).or_default() += v;
        }
    }
}

/// The dataset's `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Layout version, [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Where the data came from.
    pub source: Source,
    /// Sampling rate of the signals.
    pub sample_rate_hz: f64,
    /// The 17 raw signals.
    pub signals: Vec<ChannelSpec>,
    /// The 4 hand-engineered features.
    pub features: Vec<ChannelSpec>,
    /// What the dataset holds.
    pub counts: Counts,
    /// SHA-256 of each data file, hex, by file name.
    pub content_sha256: BTreeMap<String, String>,
}

impl Manifest {
    /// A manifest for `executions` from `source`; the hashes are filled in when written.
    pub fn new(source: Source, executions: &[Execution]) -> Manifest {
        Manifest::of_counts(source, Counts::of(executions))
    }

    /// A manifest for executions that `counts` counts (the hashes are filled in when written).
    pub fn of_counts(source: Source, counts: Counts) -> Manifest {
        Manifest {
            format_version: FORMAT_VERSION,
            source,
            sample_rate_hz: crate::channels::SAMPLE_RATE_HZ,
            signals: SIGNALS.iter().map(ChannelSpec::from).collect(),
            features: FEATURES.iter().map(ChannelSpec::from).collect(),
            counts,
            content_sha256: BTreeMap::new(),
        }
    }
}
