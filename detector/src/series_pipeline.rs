//! The point-wise scoring pipeline of a study of imported series, carried in the
//! LSTM-VAE's checkpoint so that `feedlab detect` does what the study measured: each run
//! standardised (and whitened) by its own training rows or by the pooled ones, the
//! margins scored at the study's time scales (smoothed, made relative to their run's
//! past, combined: [`crate::scales`]), and an alarm wherever a margin exceeds the study's
//! c.
//!
//! [`SeriesStream`] applies it one row at a time. A run's stream begins with its
//! training rows (`baseline_rows` of them): they fit the run's transform and, with
//! relative margins, their held-out chunks are scored as the study scored them to give
//! the run's past; every row after them is scored and alarmed on.

use std::collections::VecDeque;

use feedlab_dataset::series::{Series, TRAIN_SET};
use serde::{Deserialize, Serialize};

use crate::channels::ChannelSet;
use crate::error::DetectorError;
use crate::lstm_vae::{LstmVaeDetector, StreamingDetector};
use crate::normalise::RunTransform;
use crate::pointwise::smooth;
use crate::scales::{Scale, combine};
use crate::series::{HeldOut, fitting_and_held_out, own_pasts};
use crate::threshold::ThresholdKind;

/// What a point-wise study did to a series between its rows and its alarms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesPipeline {
    /// Each run standardised (and whitened) by its own training rows; otherwise by
    /// `pooled`.
    pub per_run: bool,
    /// The transform of all the study's training rows (when not per run).
    pub pooled: Option<RunTransform>,
    /// Whether the transform whitens.
    pub whiten: bool,
    /// Samples per chunk (the model's sequence length).
    pub steps: usize,
    /// Which training chunks chose c (and, with relative margins, give a run's past).
    pub held_out: HeldOut,
    /// Their share of the training chunks.
    pub calibration_fraction: f64,
    /// Samples of warm-up of overlapping scoring chunks (0: none).
    pub warmup: usize,
    /// Steps of the relative margins' past (0: absolute margins).
    pub relative_steps: usize,
    /// The quantile of the held-out margins that c is.
    pub threshold_quantile: f64,
    /// The state-based threshold's scales and c, if the study ran it.
    pub state_based: Option<PipelineThreshold>,
    /// The fixed threshold's scales and c, if the study ran it.
    pub fixed: Option<PipelineThreshold>,
    /// Training rows each test run of the study began with (0: none of its own), when
    /// all had the same number: what a stream's baseline defaults to.
    pub training_rows: Option<usize>,
}

impl SeriesPipeline {
    /// Checks it against the detector it was saved with; names the problem.
    pub fn check(&self, detector: &LstmVaeDetector) -> Result<(), String> {
        if !detector.channels().is_series() {
            return Err("a point-wise pipeline in a checkpoint of feeding signals".into());
        }
        if self.steps != detector.preprocessor.steps {
            return Err(format!("steps {} but the model reads sequences of {}", self.steps, detector.preprocessor.steps));
        }
        if self.relative_steps == 1 || self.relative_steps == 2 {
            return Err(format!("relative_steps {} out of range", self.relative_steps));
        }
        for threshold in [&self.state_based, &self.fixed].into_iter().flatten() {
            threshold.check(self.steps)?;
        }
        if self.per_run == self.pooled.is_some() {
            return Err("a pooled transform must be given exactly when runs are not normalised by their own rows".into());
        }
        if let Some(t) = &self.pooled
            && t.width() != detector.channels().len()
        {
            return Err(format!("the pooled transform has {} channels, the model {}", t.width(), detector.channels().len()));
        }
        Ok(())
    }

    /// The scales and c of `kind`.
    pub fn threshold(&self, kind: ThresholdKind) -> Result<&PipelineThreshold, DetectorError> {
        let threshold = match kind {
            ThresholdKind::StateBased => &self.state_based,
            ThresholdKind::Fixed => &self.fixed,
        };
        threshold.as_ref().ok_or_else(|| {
            DetectorError::param(
                "threshold",
                format!("the study that saved this model did not run the {kind:?} threshold (methods lstm_vae / lstm_vae_fixed)"),
            )
        })
    }

    /// The c of `kind`.
    pub fn c(&self, kind: ThresholdKind) -> Result<f64, DetectorError> {
        Ok(self.threshold(kind)?.c)
    }
}

/// One threshold's alarm rule: the scales its margins are combined at, and c.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineThreshold {
    /// The alarm constant.
    pub c: f64,
    /// The scales, in increasing steps, with their maps.
    pub scales: Vec<Scale>,
}

impl PipelineThreshold {
    fn check(&self, chunk_steps: usize) -> Result<(), String> {
        if !self.c.is_finite() {
            return Err("a c that is not a number".into());
        }
        let steps: Vec<usize> = self.scales.iter().map(|s| s.steps).collect();
        crate::scales::check_steps(&steps, chunk_steps).map_err(|problem| format!("scales: {problem}"))?;
        if self.scales.iter().any(|s| !(s.centre.is_finite() && s.spread > 0.0 && s.spread.is_finite())) {
            return Err("a scale whose centre is not a number or whose spread is not positive".into());
        }
        Ok(())
    }
}

/// [`smooth`] then [`crate::pointwise::relative`], one margin at a time: the same
/// arithmetic, so a stream's margins equal the study's bit for bit (tested).
#[derive(Debug, Clone)]
pub struct MarginFilter {
    smooth_steps: usize,
    relative_steps: usize,
    recent: VecDeque<f64>,
    past: VecDeque<f64>,
    window: Vec<f64>,
}

impl MarginFilter {
    /// A filter whose relative margins start from `history` (a run's held-out margins,
    /// already smoothed, in time order).
    pub fn new(smooth_steps: usize, relative_steps: usize, history: &[f64]) -> MarginFilter {
        let past = history[history.len().saturating_sub(relative_steps)..].iter().copied().collect();
        MarginFilter { smooth_steps: smooth_steps.max(1), relative_steps, recent: VecDeque::new(), past, window: Vec::new() }
    }

    /// The next margin, filtered.
    pub fn push(&mut self, margin: f64) -> f64 {
        if self.recent.len() == self.smooth_steps {
            self.recent.pop_front();
        }
        self.recent.push_back(margin);
        let smoothed = self.recent.iter().sum::<f64>() / self.recent.len() as f64;
        if self.relative_steps == 0 {
            return smoothed;
        }
        if self.past.len() == self.relative_steps {
            self.past.pop_front();
        }
        self.past.push_back(smoothed);
        if smoothed.is_nan() {
            return f64::NAN;
        }
        self.window.clear();
        self.window.extend(self.past.iter().copied().filter(|v| !v.is_nan()));
        crate::pointwise::robust_z(smoothed, &mut self.window)
    }
}

/// One scored row of a [`SeriesStream`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesStep {
    /// 0-based row since the run's training rows.
    pub step: usize,
    /// The pipeline's margin.
    pub margin: f64,
    /// Whether it exceeds c.
    pub alarm: bool,
}

/// Rows after the training rows.
struct Scoring<'a> {
    transform: RunTransform,
    stream: StreamingDetector<'a>,
    /// One per scale.
    filters: Vec<MarginFilter>,
}

/// A checkpoint's point-wise pipeline applied to a stream of runs, one row at a time.
pub struct SeriesStream<'a> {
    detector: &'a LstmVaeDetector,
    pipeline: &'a SeriesPipeline,
    kind: ThresholdKind,
    c: f64,
    scales: &'a [Scale],
    baseline_rows: usize,
    baseline: Vec<Vec<f64>>,
    scoring: Option<Scoring<'a>>,
    step: usize,
}

impl<'a> SeriesStream<'a> {
    /// A stream of `detector`'s pipeline at its c of `kind` (or `c`), each run beginning
    /// with `baseline_rows` training rows (the pipeline's `training_rows` when not
    /// given), which are not scored. What a stream cannot do as the study did is refused
    /// by name.
    pub fn new(
        detector: &'a LstmVaeDetector,
        kind: ThresholdKind,
        c: Option<f64>,
        baseline_rows: Option<usize>,
    ) -> Result<SeriesStream<'a>, DetectorError> {
        let pipeline = detector
            .pipeline
            .as_ref()
            .ok_or_else(|| DetectorError::param("model", "has no point-wise pipeline (a point-wise study's checkpoint has one)"))?;
        if pipeline.warmup > 0 {
            return Err(DetectorError::param(
                "pointwise.warmup_fraction",
                "the study scored overlapping chunks; a stream scores chunks one after the other (refit with warmup_fraction = 0)",
            ));
        }
        if pipeline.relative_steps > 0 && pipeline.held_out != HeldOut::Later {
            return Err(DetectorError::param(
                "pointwise.held_out",
                "relative margins start from a run's held-out chunks, which `random` draws across all runs; a stream knows only its own (refit with held_out = \"later\")",
            ));
        }
        let threshold = pipeline.threshold(kind)?;
        let c = c.unwrap_or(threshold.c);
        let baseline_rows = baseline_rows.or(pipeline.training_rows).unwrap_or(0);
        if pipeline.per_run && baseline_rows < 2 {
            return Err(DetectorError::param(
                "baseline_rows",
                format!(
                    "the study standardised each run by its own training rows; say how many rows each run begins with (--baseline-rows N, at least 2; got {baseline_rows})"
                ),
            ));
        }
        Ok(SeriesStream {
            detector,
            pipeline,
            kind,
            c,
            scales: &threshold.scales,
            baseline_rows,
            baseline: Vec::new(),
            scoring: None,
            step: 0,
        })
    }

    /// The c alarms are raised above.
    pub fn c(&self) -> f64 {
        self.c
    }

    /// Starts a new run.
    pub fn reset(&mut self) {
        (self.baseline, self.scoring, self.step) = (Vec::new(), None, 0);
    }

    /// Takes one row (the model's channels, in its order, raw units): `None` while it is
    /// one of the run's training rows, else the row's margin and alarm.
    pub fn push(&mut self, row: &[f64]) -> Result<Option<SeriesStep>, DetectorError> {
        let width = self.detector.channels().len();
        if row.len() != width {
            return Err(DetectorError::ChannelCount { expected: width, names: self.detector.channels().joined(), got: row.len() });
        }
        if self.scoring.is_none() {
            if self.baseline.len() < self.baseline_rows {
                crate::channels::check_finite("baseline", &self.detector.channels().names, self.baseline.len(), row)?;
                self.baseline.push(row.to_vec());
                return Ok(None);
            }
            self.scoring = Some(self.start()?);
        }
        let Some(scoring) = self.scoring.as_mut() else { return Ok(None) };
        let out = scoring.stream.push(&scoring.transform.apply(row))?;
        // c = 0 in the inner stream: its threshold is the study's margin's reference.
        let raw = out.score - out.threshold;
        let margin = combine(self.scales, scoring.filters.iter_mut().map(|f| f.push(raw)));
        let step = SeriesStep { step: self.step, margin, alarm: margin > self.c };
        self.step += 1;
        Ok(Some(step))
    }

    /// The run's transform and past, from its training rows.
    fn start(&self) -> Result<Scoring<'a>, DetectorError> {
        let p = self.pipeline;
        let transform = match &p.pooled {
            Some(pooled) => pooled.clone(),
            None => RunTransform::fit(&self.baseline, p.whiten).ok_or_else(|| {
                DetectorError::NotEnoughData(format!("{} training rows: too few for a run's transform", self.baseline.len()))
            })?,
        };
        let histories = if p.relative_steps > 0 && !self.baseline.is_empty() {
            self.held_out_margins(&transform)?
        } else {
            vec![Vec::new(); self.scales.len()]
        };
        let filters =
            self.scales.iter().zip(&histories).map(|(s, history)| MarginFilter::new(s.steps, p.relative_steps, history)).collect();
        Ok(Scoring { transform, stream: self.detector.stream_with_c(self.kind, 0.0), filters })
    }

    /// The run's held-out training chunks scored and smoothed at each scale as the study
    /// did, in time order: the past its relative margins start from, one per scale.
    fn held_out_margins(&self, transform: &RunTransform) -> Result<Vec<Vec<f64>>, DetectorError> {
        let p = self.pipeline;
        let n = self.baseline.len();
        let run = Series {
            series_id: 0,
            file: "stream".into(),
            set: TRAIN_SET.into(),
            time_s: (0..n).map(|i| i as f64).collect(),
            values: self.baseline.iter().map(|r| transform.apply(r)).collect(),
            anomalous: vec![false; n],
            change_point: vec![false; n],
        };
        let channels = ChannelSet::of_columns("all", &self.detector.channels().names)?;
        let split = fitting_and_held_out(&[&run], &channels, p.steps, p.steps, p.held_out, p.calibration_fraction, 0)?;
        let margins: Vec<Vec<f64>> = self.detector.score_windows(&split.held_out)?.iter().map(|s| s.margins(self.kind)).collect();
        Ok(self
            .scales
            .iter()
            .map(|s| {
                let smoothed: Vec<Vec<f64>> = margins.iter().map(|m| smooth(m, s.steps)).collect();
                own_pasts(&[&run], &split.held_out_places, &smoothed).into_values().next().unwrap_or_default()
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pointwise::relative;

    #[test]
    fn the_margin_filter_equals_smoothing_then_relative_margins_bit_for_bit() {
        let value = |i: usize| ((i * 7919 + 13) % 101) as f64 / 10.0 - 5.0 + if i.is_multiple_of(37) { 20.0 } else { 0.0 };
        let history: Vec<f64> = (0..90).map(|i| value(i + 500)).collect();
        let margins: Vec<f64> = (0..300).map(value).collect();
        for (smooth_steps, relative_steps) in [(1, 0), (3, 0), (1, 50), (3, 50), (5, 200), (4, 7)] {
            let want = if relative_steps == 0 {
                smooth(&margins, smooth_steps)
            } else {
                relative(&smooth(&margins, smooth_steps), &history, relative_steps)
            };
            let mut filter = MarginFilter::new(smooth_steps, relative_steps, &history);
            let got: Vec<f64> = margins.iter().map(|&m| filter.push(m)).collect();
            assert_eq!(got, want, "smooth {smooth_steps}, relative {relative_steps}");
        }
    }
}
