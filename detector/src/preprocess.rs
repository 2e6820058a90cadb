//! Preprocessing fitted on the non-anomalous training executions and stored with the
//! model: offset removal, resampling onto the model's clock, and per-channel scaling to
//! [0, 1].
//!
//! Everything is causal, so the streaming detector applies exactly what batch scoring
//! applies: offsets are each execution's first feeding sample, and a feeding window is
//! read on the model's clock, a fixed step counted from that first sample, so a step's
//! value depends only on the samples up to it. The clock is fitted with the scaling: T
//! steps span the longest normal training window. A window is never stretched to a
//! length it has not reached yet (a stream cannot know it): a longer window has more
//! steps, not slower ones, and is scored to its end. Imported series are already on an
//! even clock (the importer resamples any that are not), so each of their samples is a
//! step. Scaled values outside [0, 1] are kept: clipping would hide the very deviations
//! the detector is looking for.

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
    /// Steps of the sequences models train on (T): the first T steps of each window on
    /// the model's clock, held at the window's last value when it is shorter.
    pub steps: usize,
    /// The model's clock for feeding windows, s per step: `steps` steps span the longest
    /// normal training window. Scoring reads a window at its first sample's time plus
    /// whole steps, up to its last sample, however long it is. `None` (imported series,
    /// already on an even clock): every sample is a step.
    pub step_secs: Option<f64>,
    /// The training windows' median sample interval, s: how far apart the samples of a
    /// stream without times are taken to be (`None` with `step_secs`).
    pub sample_secs: Option<f64>,
}

/// Grid times within this share of a step of a sample take that sample's value, so data
/// logged on the clock is read as it is, without interpolation's rounding.
const SNAP_STEPS: f64 = 1e-6;

impl Preprocessor {
    /// Fits the scaling on `normal` windows (non-anomalous training executions only).
    pub fn fit(channels: &ChannelSet, normal: &[RawWindow], steps: usize) -> Result<Preprocessor, DetectorError> {
        check_steps(steps)?;
        if normal.is_empty() {
            return Err(DetectorError::NotEnoughData("no normal execution to fit the scaling on".into()));
        }
        let offsets: Vec<Offset> = channels.sources.iter().map(|&s| Offset::for_source(s)).collect();
        let (step_secs, sample_secs) = if channels.is_series() {
            (None, None)
        } else {
            (Some(clock(normal.iter().filter_map(duration).fold(0.0, f64::max), steps, "training")?), Some(median_interval(normal)?))
        };
        let mut ranges = Ranges::new(channels.len());
        for window in normal {
            check_width(channels, window)?;
            ranges.add(&offsets, window);
        }
        let Ranges { min, max } = ranges;
        Ok(Preprocessor { channels: channels.clone(), offsets, min, max, steps, step_secs, sample_secs })
    }

    /// Fits the scaling on the windows of `source` in one pass, holding a running range
    /// per channel and one number per window: for a pre-training set that is not held.
    /// The clock is the same as [`Self::fit`]'s (the longest window); the sample interval
    /// is the median of the windows' median intervals (`fit` takes the median of all
    /// intervals, which would hold every one).
    pub fn fit_source(
        channels: &ChannelSet,
        source: &dyn crate::window_source::WindowSource,
        steps: usize,
    ) -> Result<Preprocessor, DetectorError> {
        check_steps(steps)?;
        let offsets: Vec<Offset> = channels.sources.iter().map(|&s| Offset::for_source(s)).collect();
        let mut ranges = Ranges::new(channels.len());
        let (mut longest, mut medians, mut windows) = (0.0f64, Vec::new(), 0usize);
        source.each(&mut |window| {
            check_width(channels, &window)?;
            windows += 1;
            ranges.add(&offsets, &window);
            longest = duration(&window).map_or(longest, |d| longest.max(d));
            if let Ok(m) = median_interval(std::slice::from_ref(&window)) {
                medians.push(m);
            }
            Ok(())
        })?;
        if windows == 0 {
            return Err(DetectorError::NotEnoughData(
                "no normal window in the pre-training set to fit the scaling on (training.pretraining = \"shared\" fits it there)".into(),
            ));
        }
        let (step_secs, sample_secs) = match (channels.is_series(), upper_median(&mut medians)) {
            (true, _) => (None, None),
            (false, Some(m)) => (Some(clock(longest, steps, "pre-training")?), Some(m)),
            (false, None) => return Err(no_clock("pre-training")),
        };
        let Ranges { min, max } = ranges;
        Ok(Preprocessor { channels: channels.clone(), offsets, min, max, steps, step_secs, sample_secs })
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
            return Err(format!(
                "channel `{}`: min {} and max {} are not a finite range",
                self.channels.names[c], self.min[c], self.max[c]
            ));
        }
        if self.steps < 2 {
            return Err(format!("`steps` must be at least 2, got {}", self.steps));
        }
        for (name, secs) in [("step_secs", self.step_secs), ("sample_secs", self.sample_secs)] {
            if let Some(dt) = secs
                && !(dt.is_finite() && dt > 0.0)
            {
                return Err(format!("`{name}` must be a positive number of seconds, got {dt}"));
            }
        }
        if self.step_secs.is_some() != self.sample_secs.is_some() {
            return Err("`step_secs` and `sample_secs` are both given (feeding windows) or both left out (series)".into());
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
        (0..self.width()).map(|c| self.scale(c, remove_offset(self.offsets[c], row[c], first[c])) as f32).collect()
    }

    /// Steps of `window` on the model's clock: those at or before its last sample (every
    /// sample, for series).
    pub fn scoring_steps(&self, window: &RawWindow) -> usize {
        let n = window.values.len().min(window.times_s.len());
        match self.step_secs {
            None => n,
            Some(dt) => {
                let (t0, last) = (window.times_s[0], window.times_s[n - 1]);
                (1..).find(|&k| clock_step(t0, dt, k) > last + SNAP_STEPS * dt).unwrap_or(1)
            }
        }
    }

    /// The times, s, of the steps of `window` as it is scored ([`Self::scoring_rows`]).
    pub fn step_times(&self, window: &RawWindow) -> Vec<f64> {
        let n = self.scoring_steps(window);
        match self.step_secs {
            None => window.times_s[..n].to_vec(),
            Some(dt) => (0..n).map(|k| clock_step(window.times_s[0], dt, k)).collect(),
        }
    }

    /// A window as models train on it: its first `steps` steps on the model's clock
    /// (held at its last value past its end), offsets removed, scaled. Returns `steps`
    /// rows of `width` values.
    pub fn window(&self, window: &RawWindow) -> Result<Vec<Vec<f32>>, DetectorError> {
        self.rows(window, self.steps)
    }

    /// A window as it is scored: every step of the model's clock up to its last sample
    /// ([`Self::scoring_steps`], any number), offsets removed, scaled: what a stream of
    /// the same samples sees step by step.
    pub fn scoring_rows(&self, window: &RawWindow) -> Result<Vec<Vec<f32>>, DetectorError> {
        self.rows(window, self.scoring_steps(window))
    }

    fn rows(&self, window: &RawWindow, n: usize) -> Result<Vec<Vec<f32>>, DetectorError> {
        check_width(&self.channels, window)?;
        let first = &window.values[0];
        let read = match self.step_secs {
            None => (0..n).map(|k| window.values[k.min(window.values.len() - 1)].clone()).collect(),
            Some(dt) => {
                let t0 = window.times_s[0];
                on_clock(&window.times_s, &window.values, (0..n).map(|k| clock_step(t0, dt, k)), SNAP_STEPS * dt)
            }
        };
        Ok(read.iter().map(|row| self.row(row, first)).collect())
    }

    /// The tolerance within which a grid time takes a sample's own value, s (0 for
    /// series, whose samples are the steps).
    pub fn snap_secs(&self) -> f64 {
        self.step_secs.map_or(0.0, |dt| SNAP_STEPS * dt)
    }
}

/// The time of step `k` of a clock of `dt` s per step started at `t0`: the one
/// expression batch scoring and the stream both count steps with, so both land on the
/// same times to the bit.
pub fn clock_step(t0: f64, dt: f64, k: usize) -> f64 {
    t0 + k as f64 * dt
}

/// The step of `steps` steps spanning the longest of `windows`, s.
fn check_steps(steps: usize) -> Result<(), DetectorError> {
    if steps < 2 {
        return Err(DetectorError::param("steps", format!("must be at least 2, got {steps}")));
    }
    Ok(())
}

/// How long a window lasts, s (`None` without samples).
fn duration(window: &RawWindow) -> Option<f64> {
    Some(window.times_s.last()? - window.times_s.first()?)
}

/// The model's clock, s per step: `steps` steps span the `longest` window, of the normal
/// `what` windows.
fn clock(longest: f64, steps: usize, what: &str) -> Result<f64, DetectorError> {
    if !(longest > 0.0 && longest.is_finite()) {
        return Err(no_clock(what));
    }
    Ok(longest / (steps - 1) as f64)
}

fn no_clock(what: &str) -> DetectorError {
    DetectorError::NotEnoughData(format!("the normal {what} windows last no time (one sample each), so there is no clock to read them on"))
}

/// The median interval between consecutive samples of `windows`, s.
fn median_interval(windows: &[RawWindow]) -> Result<f64, DetectorError> {
    let mut intervals: Vec<f64> = windows.iter().flat_map(|w| w.times_s.windows(2).map(|p| p[1] - p[0])).filter(|d| *d > 0.0).collect();
    upper_median(&mut intervals).ok_or_else(|| {
        DetectorError::NotEnoughData("the normal training windows have no two samples at different times, so no clock".into())
    })
}

/// The middle value of `values` (the upper one of an even count), `None` when empty.
fn upper_median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    let (_, &mut m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    Some(m)
}

/// The value at time `t` between samples `(ta, a)` and `(tb, b)`: a sample's own value
/// within `snap` of it, else linear. Batch scoring and the stream both read through it,
/// so both see the same numbers.
pub fn between(ta: f64, a: &[f64], tb: f64, b: &[f64], t: f64, snap: f64) -> Vec<f64> {
    if t - ta <= snap || tb <= ta {
        return a.to_vec();
    }
    if tb - t <= snap {
        return b.to_vec();
    }
    let w = (t - ta) / (tb - ta);
    a.iter().zip(b).map(|(x, y)| x + (y - x) * w).collect()
}

/// `values` (at increasing `times_s`) read at each of `grid` (increasing): between the
/// samples around it ([`between`]), the first sample's value before the first, the last
/// one's after the last.
fn on_clock(times_s: &[f64], values: &[Vec<f64>], grid: impl Iterator<Item = f64>, snap: f64) -> Vec<Vec<f64>> {
    let n = values.len().min(times_s.len());
    let mut j = 0;
    grid.map(|t| {
        while j + 1 < n && times_s[j + 1] <= t + snap {
            j += 1;
        }
        if j + 1 == n { values[n - 1].clone() } else { between(times_s[j], &values[j], times_s[j + 1], &values[j + 1], t, snap) }
    })
    .collect()
}

/// The `k`-th of `steps` evenly spaced times from `t0` to `t1`.
fn grid_time(t0: f64, t1: f64, k: usize, steps: usize) -> f64 {
    t0 + (t1 - t0) * k as f64 / (steps - 1) as f64
}

/// Per-channel minimum and maximum after offsets, grown one window at a time.
struct Ranges {
    min: Vec<f64>,
    max: Vec<f64>,
}

impl Ranges {
    fn new(channels: usize) -> Ranges {
        Ranges { min: vec![f64::INFINITY; channels], max: vec![f64::NEG_INFINITY; channels] }
    }

    fn add(&mut self, offsets: &[Offset], window: &RawWindow) {
        let Some(first) = window.values.first() else { return };
        for row in &window.values {
            for c in 0..self.min.len() {
                let v = remove_offset(offsets[c], row[c], first[c]);
                self.min[c] = self.min[c].min(v);
                self.max[c] = self.max[c].max(v);
            }
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::Source;

    fn channels() -> ChannelSet {
        ChannelSet {
            label: "two".into(),
            names: vec!["a".into(), "b".into()],
            sources: vec![Source::Signal(0), Source::Signal(index::FORCE)],
        }
    }

    /// A 20 Hz window whose stamps jitter, `n` samples long.
    fn window(n: usize, seed: usize) -> RawWindow {
        let times_s: Vec<f64> =
            (0..n).map(|k| 3.0 + k as f64 * 0.05 + if k == 0 { 0.0 } else { ((k * 7 + seed) % 5) as f64 * 0.002 }).collect();
        RawWindow { id: seed as u32, values: times_s.iter().map(|t| vec![t.sin(), 2.0 * t]).collect(), times_s }
    }

    /// T steps span the longest normal window; a longer one is scored to its end and a
    /// shorter one to its own, each step read at the same time from the first sample, so
    /// a window's first steps do not depend on how long it goes on.
    #[test]
    fn windows_are_read_on_one_clock_from_their_first_sample_however_long_they_are() {
        let train = [window(100, 1), window(120, 2), window(110, 3)];
        let pre = Preprocessor::fit(&channels(), &train, 60).expect("fitted");
        let longest = train[1].times_s[119] - train[1].times_s[0];
        let dt = pre.step_secs.expect("a clock for feeding windows");
        assert!((dt - longest / 59.0).abs() < 1e-12, "{dt}");
        assert!((pre.sample_secs.expect("sample interval") - 0.05).abs() < 0.005);
        assert_eq!(pre.window(&train[0]).expect("rows").len(), 60, "training reads T steps");
        let long = window(200, 4);
        let rows = pre.scoring_rows(&long).expect("rows");
        assert_eq!(rows.len(), pre.scoring_steps(&long));
        assert!(
            rows.len() > 60 && pre.step_times(&long).last().is_some_and(|&t| t <= long.times_s[199] + 1e-9),
            "scored to its last sample"
        );
        let mut cut = long.clone();
        cut.values.truncate(120);
        cut.times_s.truncate(120);
        let short = pre.scoring_rows(&cut).expect("rows");
        assert!(short.len() < rows.len());
        assert_eq!(&rows[..short.len()], &short[..], "the shared steps read alike");
        // The first step is the first sample itself: offsets are removed exactly.
        assert_eq!(rows[0][1], pre.row(&[0.0, long.values[0][1]], &long.values[0])[1]);
    }

    /// Samples on the clock are read as they are, without interpolation's rounding.
    #[test]
    fn samples_on_the_clock_are_read_exactly() {
        let times_s: Vec<f64> = (0..30).map(|k| k as f64 * 0.1).collect();
        let values: Vec<Vec<f64>> = (0..30).map(|k| vec![(k as f64 * 0.37).sin(), k as f64]).collect();
        let read = on_clock(&times_s, &values, (0..30).map(|k| k as f64 * 0.1), 1e-7);
        assert_eq!(read, values);
        let halfway = on_clock(&times_s, &values, [0.05, 0.15].into_iter(), 1e-7);
        assert_eq!(halfway[0][1], 0.5);
        assert_eq!(halfway[1][1], 1.5);
        let past = on_clock(&times_s, &values, [5.0].into_iter(), 1e-7);
        assert_eq!(past[0], values[29], "held at the last sample past the end");
    }

    /// An edited clock is refused by name.
    #[test]
    fn a_broken_clock_is_named() {
        let mut pre = Preprocessor::fit(&channels(), &[window(40, 1), window(50, 2)], 20).expect("fitted");
        pre.step_secs = Some(-1.0);
        assert!(pre.check().expect_err("refused").contains("step_secs"));
        pre.step_secs = None;
        assert!(pre.check().expect_err("refused").contains("both"));
    }
}
