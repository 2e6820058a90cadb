//! Imported datasets: labelled multivariate time series of any channels, one label per
//! row, as `feedlab import` writes them from CSV or Parquet files.
//!
//! A series dataset is a folder like a feeding dataset, told apart by its manifest's
//! `kind = "series"`:
//! - `steps.parquet`: one row per sample: `series_id`, `file`, `set`, `time_s`, one
//!   `Float64` column per channel, `anomalous` (bool) and `change_point` (bool);
//! - `manifest.json`: what was imported from where (each input's SHA-256), with which
//!   options, the channels, counts and the SHA-256 of the table.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use crate::manifest::ChannelSpec;

/// Version of the series layout; readers refuse other versions.
pub const SERIES_FORMAT_VERSION: u32 = 1;

/// The manifest's `kind` of a series dataset.
pub const SERIES_KIND: &str = "series";

/// The set of the rows detectors are fitted on (anomaly-free by construction).
pub const TRAIN_SET: &str = "train";
/// The set of the rows detectors are evaluated on.
pub const TEST_SET: &str = "test";

/// One continuous, evenly sampled series: a whole file, or the training or test part of
/// one.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Id, unique in the dataset and equal to its position.
    pub series_id: u32,
    /// The file it was imported from, as given.
    pub file: String,
    /// [`TRAIN_SET`] or [`TEST_SET`].
    pub set: String,
    /// Sample times, s (on the file's clock; ISO datetimes count from the file's first row).
    pub time_s: Vec<f64>,
    /// One row per sample, one value per channel (in the manifest's channel order).
    pub values: Vec<Vec<f64>>,
    /// Per-sample label: inside an anomaly.
    pub anomalous: Vec<bool>,
    /// Per-sample change-point flag (all false when the files had no such column).
    pub change_point: Vec<bool>,
}

impl Series {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether it has no sample.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The anomalous segments as half-open step ranges `[start, end)`.
    pub fn segments(&self) -> Vec<std::ops::Range<usize>> {
        segments(&self.anomalous)
    }
}

/// Runs of `true` in `labels` as half-open ranges.
///
/// # Examples
/// ```
/// use feedlab_dataset::series::segments;
/// assert_eq!(segments(&[false, true, true, false, true]), vec![1..3, 4..5]);
/// ```
pub fn segments(labels: &[bool]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &a) in labels.iter().enumerate() {
        match (a, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(s..i);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push(s..labels.len());
    }
    out
}

/// One imported file, for provenance.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImportedFile {
    /// The path as given.
    pub path: String,
    /// SHA-256 of its bytes, hex.
    pub sha256: String,
    /// Data rows read from it.
    pub rows: usize,
    /// Set of its rows: `train`, `test`, or `train+test` when split by rows.
    pub sets: String,
}

/// Counts of what a series dataset holds.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SeriesCounts {
    /// Series in all.
    pub series: usize,
    /// Samples in all.
    pub samples: usize,
    /// Samples labelled anomalous.
    pub anomalous_samples: usize,
    /// Anomalous segments.
    pub segments: usize,
    /// Samples per set.
    pub samples_per_set: BTreeMap<String, usize>,
}

impl SeriesCounts {
    /// Counts `series`.
    pub fn of(series: &[Series]) -> SeriesCounts {
        let mut counts = SeriesCounts { series: series.len(), ..SeriesCounts::default() };
        for s in series {
            counts.samples += s.len();
            counts.anomalous_samples += s.anomalous.iter().filter(|&&a| a).count();
            counts.segments += s.segments().len();
            *counts.samples_per_set.entry(s.set.clone()).or_default() += s.len();
        }
        counts
    }
}

/// The `manifest.json` of a series dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesManifest {
    /// Always [`SERIES_KIND`].
    pub kind: String,
    /// Layout version, [`SERIES_FORMAT_VERSION`].
    pub format_version: u32,
    /// Program and version that wrote it.
    pub generator: String,
    /// The files imported, in order.
    pub inputs: Vec<ImportedFile>,
    /// The import options, as given.
    pub options: serde_json::Value,
    /// Sampling rate of every series after import.
    pub sample_rate_hz: f64,
    /// The channels, in column order.
    pub channels: Vec<ChannelSpec>,
    /// What it holds.
    pub counts: SeriesCounts,
    /// SHA-256 of each data file, hex, by file name.
    pub content_sha256: BTreeMap<String, String>,
}

impl SeriesManifest {
    /// The channel names, in order.
    pub fn channel_names(&self) -> Vec<String> {
        self.channels.iter().map(|c| c.name.clone()).collect()
    }
}

/// A series dataset in memory.
#[derive(Debug, Clone)]
pub struct SeriesDataset {
    /// The folder it was read from (empty before it is written).
    pub dir: std::path::PathBuf,
    /// Its manifest.
    pub manifest: SeriesManifest,
    /// Its series, in id order.
    pub series: Vec<Series>,
}

impl SeriesDataset {
    /// The series of one set.
    pub fn of_set<'a>(&'a self, set: &'a str) -> impl Iterator<Item = &'a Series> + 'a {
        self.series.iter().filter(move |s| s.set == set)
    }
}
