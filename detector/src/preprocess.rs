//! Preprocessing fitted on the non-anomalous training executions and stored with the
//! model: offset removal, resampling of the feeding window to T steps, and per-channel
//! scaling to [0, 1].
//!
//! Offsets are causal (each execution's first feeding sample), so the streaming detector
//! applies exactly what batch scoring applies. Scaled values outside [0, 1] are kept:
//! clipping would hide the very deviations the detector is looking for.

use crate::channels::{ChannelSet, RawWindow, Source};
use crate::error::DetectorError;
use feedlab_dataset::channels::index;
use serde::{Deserialize, Serialize};

/// Ranges narrower than this are treated as constant channels (scaled by 1).
const MIN_RANGE: f64 = 1e-9;

/// How a channel's offset is removed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Offset {
    /// Used as is (sound energy, joint torques as in the study, and the features, which
    /// are offset-free by definition).
    None,
    /// Minus the execution's first feeding sample (force, spoon and mouth positions).
    FirstSample,
}

impl Offset {
    fn for_source(source: Source) -> Offset {
        // Imported columns have no known offset (`Column` falls through to `None`).
        match source {
            Source::Signal(i) if (index::FORCE..index::FORCE + 3).contains(&i) => Offset::FirstSample,
            Source::Signal(i) if i >= index::SPOON => Offset::FirstSample,
            _ => Offset::None,
        }
    }
}

/// A fitted preprocessing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preprocessor {
    /// The channels, in model order.
    pub channels: ChannelSet,
    /// Offset rule per channel.
    pub offsets: Vec<Offset>,
    /// Per-channel minimum over the normal training data (after offsets).
    pub min: Vec<f64>,
    /// Per-channel maximum over the normal training data (after offsets).
    pub max: Vec<f64>,
    /// Steps the feeding window is resampled to.
    pub steps: usize,
}

impl Preprocessor {
    /// Fits the scaling on `normal` windows (non-anomalous training executions only).
    pub fn fit(channels: &ChannelSet, normal: &[RawWindow], steps: usize) -> Result<Preprocessor, DetectorError> {
        if steps < 2 {
            return Err(DetectorError::param("steps", format!("must be at least 2, got {steps}")));
        }
        if normal.is_empty() {
            return Err(DetectorError::NotEnoughData("no normal execution to fit the scaling on".into()));
        }
        let offsets: Vec<Offset> = channels.sources.iter().map(|&s| Offset::for_source(s)).collect();
        let d = channels.len();
        let mut min = vec![f64::INFINITY; d];
        let mut max = vec![f64::NEG_INFINITY; d];
        for window in normal {
            check_width(channels, window)?;
            let first = &window.values[0];
            for row in &window.values {
                for c in 0..d {
                    let v = remove_offset(offsets[c], row[c], first[c]);
                    min[c] = min[c].min(v);
                    max[c] = max[c].max(v);
                }
            }
        }
        Ok(Preprocessor { channels: channels.clone(), offsets, min, max, steps })
    }

    /// Checks what a hand-edited or damaged `preprocess.json` could get wrong: one
    /// offset, minimum and maximum per channel, all finite, minimum not above maximum.
    pub fn check(&self) -> Result<(), String> {
        let d = self.channels.names.len();
        if self.channels.sources.len() != d {
            return Err(format!("{} channel names but {} sources", d, self.channels.sources.len()));
        }
        for (name, len) in [("offsets", self.offsets.len()), ("min", self.min.len()), ("max", self.max.len())] {
            if len != d {
                return Err(format!("`{name}` has {len} values for {d} channels"));
            }
        }
        if let Some(c) = (0..d).find(|&c| !(self.min[c].is_finite() && self.max[c].is_finite() && self.min[c] <= self.max[c])) {
            return Err(format!("channel `{}`: min {} and max {} are not a finite range", self.channels.names[c], self.min[c], self.max[c]));
        }
        if self.steps < 2 {
            return Err(format!("`steps` must be at least 2, got {}", self.steps));
        }
        Ok(())
    }

    /// Number of channels.
    pub fn width(&self) -> usize {
        self.channels.len()
    }

    /// Scales one offset-free value of channel `c`.
    fn scale(&self, c: usize, v: f64) -> f64 {
        let range = self.max[c] - self.min[c];
        let range = if range < MIN_RANGE { 1.0 } else { range };
        (v - self.min[c]) / range
    }

    /// One row, given the execution's first row: offsets removed, scaled.
    pub fn row(&self, row: &[f64], first: &[f64]) -> Vec<f32> {
        (0..self.width())
            .map(|c| self.scale(c, remove_offset(self.offsets[c], row[c], first[c])) as f32)
            .collect()
    }

    /// The times, s, of the `steps` resampled steps of `window`.
    pub fn step_times(&self, window: &RawWindow) -> Vec<f64> {
        let (t0, t1) = (window.times_s[0], window.times_s[window.times_s.len() - 1]);
        (0..self.steps).map(|k| grid_time(t0, t1, k, self.steps)).collect()
    }

    /// A whole window: resampled to `steps` evenly spaced times, offsets removed, scaled.
    /// Returns `steps` rows of `width` values.
    pub fn window(&self, window: &RawWindow) -> Result<Vec<Vec<f32>>, DetectorError> {
        check_width(&self.channels, window)?;
        let first = &window.values[0];
        Ok(resample(&window.times_s, &window.values, self.steps)
            .iter()
            .map(|row| self.row(row, first))
            .collect())
    }
}

/// The `k`-th of `steps` evenly spaced times from `t0` to `t1`.
fn grid_time(t0: f64, t1: f64, k: usize, steps: usize) -> f64 {
    t0 + (t1 - t0) * k as f64 / (steps - 1) as f64
}

fn remove_offset(offset: Offset, v: f64, first: f64) -> f64 {
    match offset {
        Offset::None => v,
        Offset::FirstSample => v - first,
    }
}

fn check_width(channels: &ChannelSet, window: &RawWindow) -> Result<(), DetectorError> {
    match window.values.iter().find(|r| r.len() != channels.len()) {
        None => Ok(()),
        Some(r) => Err(DetectorError::ChannelCount { expected: channels.len(), names: channels.joined(), got: r.len() }),
    }
}

/// Linear interpolation of `values` (at `times_s`, increasing) onto `steps` evenly
/// spaced times from the first to the last sample.
///
/// # Examples
/// ```
/// use feedlab_detector::preprocess::resample;
/// let out = resample(&[0.0, 1.0], &[vec![0.0], vec![2.0]], 3);
/// assert_eq!(out, vec![vec![0.0], vec![1.0], vec![2.0]]);
/// ```
pub fn resample(times_s: &[f64], values: &[Vec<f64>], steps: usize) -> Vec<Vec<f64>> {
    let n = values.len().min(times_s.len());
    let (t0, t1) = (times_s[0], times_s[n - 1]);
    let mut out = Vec::with_capacity(steps);
    let mut j = 0;
    for k in 0..steps {
        if k == steps - 1 {
            out.push(values[n - 1].clone());
            continue;
        }
        let t = grid_time(t0, t1, k, steps);
        while j + 2 < n && times_s[j + 1] <= t {
            j += 1;
        }
        let (ta, tb) = (times_s[j], times_s[j + 1]);
        let w = if tb > ta { ((t - ta) / (tb - ta)).clamp(0.0, 1.0) } else { 0.0 };
        if w == 0.0 {
            out.push(values[j].clone());
        } else {
            out.push(values[j].iter().zip(&values[j + 1]).map(|(a, b)| a + (b - a) * w).collect());
        }
    }
    out
}
