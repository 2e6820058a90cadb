//! Which channels a detector sees: the 17 raw signals, the 4 hand-engineered features,
//! a subset by name, or the columns of an imported series, and how to read them out of
//! an execution's feeding window.

use crate::error::DetectorError;
use feedlab_dataset::channels::{FEATURES, SIGNALS};
use feedlab_dataset::{Execution, Sample};
use serde::{Deserialize, Serialize};

/// Where a channel's values live in a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Source {
    /// Index into the 17 raw signals.
    Signal(usize),
    /// Index into the 4 features.
    Feature(usize),
    /// Index into the channels of an imported series.
    Column(usize),
}

/// An ordered set of named channels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChannelSet {
    /// The name given on the command line (`raw17`, `features4`, or the names).
    pub label: String,
    /// Channel names, in model order.
    pub names: Vec<String>,
    /// Where each channel is read from.
    pub sources: Vec<Source>,
}

impl ChannelSet {
    /// The 17 raw signals.
    pub fn raw17() -> ChannelSet {
        ChannelSet {
            label: "raw17".into(),
            names: SIGNALS.iter().map(|c| c.name.to_string()).collect(),
            sources: (0..SIGNALS.len()).map(Source::Signal).collect(),
        }
    }

    /// The 4 hand-engineered features.
    pub fn features4() -> ChannelSet {
        ChannelSet {
            label: "features4".into(),
            names: FEATURES.iter().map(|c| c.name.to_string()).collect(),
            sources: (0..FEATURES.len()).map(Source::Feature).collect(),
        }
    }

    /// Parses `raw17`, `features4` or comma-separated channel names (where `raw17` and
    /// `features4` stand for their channels).
    ///
    /// # Examples
    /// ```
    /// use feedlab_detector::channels::ChannelSet;
    /// assert_eq!(ChannelSet::parse("raw17").unwrap().len(), 17);
    /// let some = ChannelSet::parse("sound_energy,feat_accumulated_force_ns").unwrap();
    /// assert_eq!(some.len(), 2);
    /// assert_eq!(ChannelSet::parse("raw17,feat_accumulated_force_ns").unwrap().len(), 18);
    /// assert!(ChannelSet::parse("no_such_channel").is_err());
    /// ```
    pub fn parse(spec: &str) -> Result<ChannelSet, DetectorError> {
        match spec.trim() {
            "raw17" => return Ok(ChannelSet::raw17()),
            "features4" => return Ok(ChannelSet::features4()),
            _ => {}
        }
        let mut names = Vec::new();
        let mut sources = Vec::new();
        // A group name inside a list stands for its channels: `raw17,feat_accumulated_force_ns`.
        let items = spec.split(',').map(str::trim).filter(|n| !n.is_empty()).flat_map(|item| match item {
            "raw17" => SIGNALS.iter().map(|c| c.name).collect::<Vec<_>>(),
            "features4" => FEATURES.iter().map(|c| c.name).collect(),
            name => vec![name],
        });
        for name in items {
            let source = if let Some(i) = SIGNALS.iter().position(|c| c.name == name) {
                Source::Signal(i)
            } else if let Some(i) = FEATURES.iter().position(|c| c.name == name) {
                Source::Feature(i)
            } else {
                return Err(DetectorError::UnknownChannel(name.to_string()));
            };
            if names.iter().any(|n| n == name) {
                return Err(DetectorError::param("channels", format!("`{name}` is named twice")));
            }
            names.push(name.to_string());
            sources.push(source);
        }
        if names.is_empty() {
            return Err(DetectorError::param("channels", "no channel named"));
        }
        Ok(ChannelSet { label: spec.trim().to_string(), names, sources })
    }

    /// Channels of an imported series: `all` (or empty) for every one of `available`,
    /// else comma-separated names among them.
    ///
    /// # Examples
    /// ```
    /// use feedlab_detector::channels::ChannelSet;
    /// let available = vec!["a".to_string(), "b".to_string()];
    /// assert_eq!(ChannelSet::of_columns("all", &available).unwrap().len(), 2);
    /// assert_eq!(ChannelSet::of_columns("b", &available).unwrap().names, vec!["b"]);
    /// assert!(ChannelSet::of_columns("c", &available).is_err());
    /// ```
    pub fn of_columns(spec: &str, available: &[String]) -> Result<ChannelSet, DetectorError> {
        let spec = spec.trim();
        let names: Vec<&str> = if spec.is_empty() || spec == "all" {
            available.iter().map(String::as_str).collect()
        } else {
            spec.split(',').map(str::trim).filter(|n| !n.is_empty()).collect()
        };
        let mut set =
            ChannelSet { label: if spec.is_empty() { "all".into() } else { spec.to_string() }, names: Vec::new(), sources: Vec::new() };
        for name in names {
            let i = available.iter().position(|a| a == name).ok_or_else(|| {
                DetectorError::param("channels", format!("`{name}` is not a channel of the dataset (channels: {})", available.join(",")))
            })?;
            if set.names.iter().any(|n| n == name) {
                return Err(DetectorError::param("channels", format!("`{name}` is named twice")));
            }
            set.names.push(name.to_string());
            set.sources.push(Source::Column(i));
        }
        if set.names.is_empty() {
            return Err(DetectorError::param("channels", "no channel named"));
        }
        Ok(set)
    }

    /// Whether the set reads imported series columns (rather than feeding executions);
    /// [`ChannelSet::of_columns`] makes such sets, and nothing mixes the two.
    pub fn is_series(&self) -> bool {
        self.sources.iter().all(|s| matches!(s, Source::Column(_)))
    }

    /// Reads this set's values from a row of series channels (a series set only:
    /// [`crate::series::chunks`] checks that once for all rows).
    pub fn read_columns(&self, row: &[f64]) -> Vec<f64> {
        self.sources
            .iter()
            .map(|s| match *s {
                Source::Column(i) => row[i],
                Source::Signal(_) | Source::Feature(_) => f64::NAN,
            })
            .collect()
    }

    /// The series columns this set reads (a series set only; other sources are skipped).
    pub fn columns(&self) -> Vec<usize> {
        self.sources
            .iter()
            .filter_map(|s| match *s {
                Source::Column(i) => Some(i),
                Source::Signal(_) | Source::Feature(_) => None,
            })
            .collect()
    }

    /// Number of channels.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the set is empty (never, once parsed).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The channel names joined by commas (for messages and CSV headers).
    pub fn joined(&self) -> String {
        self.names.join(",")
    }

    /// Reads this set's values from one sample; `None` where a feature is missing.
    fn read(&self, sample: &Sample) -> Option<Vec<f64>> {
        self.sources
            .iter()
            .map(|s| match *s {
                Source::Signal(i) => Some(sample.signals[i]),
                Source::Feature(i) => sample.features.map(|f| f[i]),
                Source::Column(_) => None,
            })
            .collect()
    }

    /// The feeding window of an execution in this channel set: sample times (s) and
    /// values, checked for missing and non-finite values.
    pub fn window(&self, execution: &Execution) -> Result<RawWindow, DetectorError> {
        let what = format!("execution {}", execution.info.execution_id);
        if self.is_series() {
            return Err(DetectorError::param(
                "channels",
                format!("{what}: `{}` names imported series columns, not feeding signals", self.label),
            ));
        }
        let mut times_s = Vec::new();
        let mut values = Vec::new();
        for (step, sample) in execution.feeding_window().enumerate() {
            let row = self
                .read(sample)
                .ok_or_else(|| DetectorError::NotEnoughData(format!("{what}: features missing at feeding step {step}")))?;
            check_finite(&what, &self.names, step, &row)?;
            times_s.push(sample.time_s);
            values.push(row);
        }
        if values.len() < 2 {
            return Err(DetectorError::NotEnoughData(format!("{what}: the feeding window has {} samples (need at least 2)", values.len())));
        }
        Ok(RawWindow { id: execution.info.execution_id, times_s, values })
    }

    /// The feeding windows of `executions`.
    pub fn windows(&self, executions: &[Execution]) -> Result<Vec<RawWindow>, DetectorError> {
        executions.iter().map(|e| self.window(e)).collect()
    }
}

impl ChannelSet {
    /// The feeding windows of the non-anomalous executions among `executions`.
    pub fn normal_windows(&self, executions: &[Execution]) -> Result<Vec<RawWindow>, DetectorError> {
        executions.iter().filter(|e| !e.label.is_anomalous()).map(|e| self.window(e)).collect()
    }
}

/// One sequence before preprocessing: an execution's feeding window, or a chunk of an
/// imported series.
#[derive(Debug, Clone, PartialEq)]
pub struct RawWindow {
    /// Execution id, or chunk id (see [`crate::series`]).
    pub id: u32,
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// One row per sample, one value per channel.
    pub values: Vec<Vec<f64>>,
}

/// Fails on the first NaN or infinity of a row, naming channel and step.
pub(crate) fn check_finite(what: &str, names: &[String], step: usize, row: &[f64]) -> Result<(), DetectorError> {
    match row.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(DetectorError::NonFinite { what: what.to_string(), channel: names[i].clone(), step, value: row[i] }),
    }
}
