//! Point-wise evaluation of continuous series, as public anomaly benchmarks report it:
//! every step is a prediction. Precision, recall and F1 are point-wise (no point
//! adjustment); the point-adjusted F1 is reported beside them under its own name,
//! because it credits a whole segment for a single alarm and inflates scores.
//!
//! The alarm threshold is chosen on normal training data only ([`quantile`]), never on
//! test labels.

use serde::{Deserialize, Serialize};

use crate::metrics::{RocPoint, auc, roc, threshold_sweep};

/// The point-wise protocol's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PointwiseConfig {
    /// Samples per chunk: the sequence length every detector reads (overrides the
    /// LSTM-VAE's and the baselines' `steps`).
    pub steps: usize,
    /// The alarm constant c is this quantile of the margins on held-out normal
    /// training chunks.
    pub threshold_quantile: f64,
    /// Share of the normal training chunks held out to choose c (never test data).
    pub calibration_fraction: f64,
    /// Which chunks are held out: `later` (the last share of each training series in
    /// time, the default) or `random` (a seeded draw from anywhere).
    pub held_out: crate::series::HeldOut,
    /// Seed of the held-out choice.
    pub seed: u64,
    /// How series are standardised first: `auto` (per-series when there are test series
    /// and every one has training rows of its own file), `per-series` or `pooled`.
    pub normalise: crate::normalise::Normalise,
    /// Whether each input's channels are also decorrelated (ZCA-whitened) by the
    /// covariance of the same training rows ([`crate::normalise::whiten`]).
    pub whiten: bool,
    /// `pooled`: one model per method on every training series; `per-series`: one model
    /// per file, fitted on that file's own training rows and tested on its test rows.
    pub fit: Fit,
    /// Share of each scoring chunk that is context only: chunks overlap by it and its
    /// margins are discarded, so a kept margin has at least that much of the series
    /// before it (but in a series' first chunk) and an anomaly on a chunk boundary is not
    /// cut. In [0, 1); 0 (the default) scores non-overlapping chunks (see
    /// [`crate::series::DEFAULT_WARMUP_FRACTION`] for why).
    pub warmup_fraction: f64,
    /// Samples between the starts of the chunks models fit on: the chunk length (0, the
    /// default) cuts the training rows into non-overlapping chunks; less gives
    /// overlapping ones, many more sequences from few training rows. Chunks held out to
    /// choose c never overlap a fitting chunk.
    pub train_stride: usize,
    /// Whether small data adapts the fit (`crate::small_data`: overlapping fitting chunks
    /// when `train_stride` is 0, the LSTM-VAE's batch and patience); `false` fits with the
    /// settings as given (but a batch never larger than the chunks).
    pub adapt_small_data: bool,
    /// The time scales every margin series is scored at before c is chosen and alarms
    /// are counted ([`crate::scales`]): the steps of a causal moving mean ([`smooth`]),
    /// each put in common units on the held-out margins, the largest taken. A step whose
    /// deviation is one sample of noise is hard to tell from a normal one; an anomaly
    /// lasting several steps keeps its margin up in the mean, and a short spike stays
    /// visible at scale 1. Unset (the default): 1, 4, 16, … up to a quarter of a chunk
    /// ([`crate::scales::default_scales`]); `[1]` leaves margins as scored.
    pub scales: Option<Vec<usize>>,
    /// Replaced by `scales` (`smooth_steps = k` is `scales = [k]`); refused with that
    /// message so an old study file is not silently read another way.
    pub smooth_steps: Option<usize>,
    /// Margins taken relative to their own series' recent past ([`relative`]): each
    /// (after smoothing) becomes its robust z against the last `relative_steps` margins of
    /// its series, the file's held-out training margins first; 0 (the default) leaves
    /// them absolute. Slow drift of a run away from its training rows then moves the
    /// window with it instead of every later margin past c.
    pub relative_steps: usize,
    /// What the `all` input does with channels whose training rows drift
    /// ([`crate::drift`]): `exclude` (the default) leaves out those drifting more than
    /// `drift_limit`, `keep` keeps them.
    pub drifting: crate::drift::Drifting,
    /// The drift above which a channel is left out: the median over the training series
    /// of its least-squares rise across the series, in the series' standard deviations.
    pub drift_limit: f64,
}

/// Which training rows a point-wise model is fitted on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fit {
    /// One model on all training series.
    #[default]
    Pooled,
    /// One model per file (the common protocol of multi-run benchmarks).
    PerSeries,
}

impl PointwiseConfig {
    /// The time scales margins are scored at (the default's when none are named).
    pub fn scales(&self) -> Vec<usize> {
        self.scales.clone().unwrap_or_else(|| crate::scales::default_scales(self.steps))
    }

    /// The fitting chunks' stride in samples.
    pub fn stride(&self) -> usize {
        if self.train_stride == 0 { self.steps } else { self.train_stride }
    }
}

impl Default for PointwiseConfig {
    fn default() -> Self {
        PointwiseConfig {
            steps: 64,
            threshold_quantile: 0.99,
            calibration_fraction: 0.3,
            held_out: crate::series::HeldOut::Later,
            seed: 0,
            normalise: crate::normalise::Normalise::Auto,
            whiten: false,
            fit: Fit::Pooled,
            warmup_fraction: crate::series::DEFAULT_WARMUP_FRACTION,
            train_stride: 0,
            adapt_small_data: true,
            scales: None,
            smooth_steps: None,
            relative_steps: 0,
            drifting: crate::drift::Drifting::Exclude,
            drift_limit: 1.0,
        }
    }
}

impl PointwiseConfig {
    /// Checks the settings; names the first one out of range.
    pub fn check(&self) -> Result<(), crate::DetectorError> {
        use crate::DetectorError;
        if self.steps < 4 {
            return Err(DetectorError::param("pointwise.steps", format!("must be at least 4, got {}", self.steps)));
        }
        if !(self.threshold_quantile > 0.0 && self.threshold_quantile <= 1.0) {
            return Err(DetectorError::param(
                "pointwise.threshold_quantile",
                format!("must be in (0, 1], got {}", self.threshold_quantile),
            ));
        }
        if !(self.warmup_fraction >= 0.0 && self.warmup_fraction < 1.0) {
            return Err(DetectorError::param("pointwise.warmup_fraction", format!("must be in [0, 1), got {}", self.warmup_fraction)));
        }
        if !(self.drift_limit > 0.0 && self.drift_limit.is_finite()) {
            return Err(DetectorError::param("pointwise.drift_limit", format!("must be a positive number, got {}", self.drift_limit)));
        }
        if self.train_stride > self.steps {
            return Err(DetectorError::param(
                "pointwise.train_stride",
                format!("must be at most the chunk length {} (0: the chunk length), got {}", self.steps, self.train_stride),
            ));
        }
        if !(self.calibration_fraction > 0.0 && self.calibration_fraction < 1.0) {
            return Err(DetectorError::param(
                "pointwise.calibration_fraction",
                format!("must be in (0, 1), got {}", self.calibration_fraction),
            ));
        }
        if let Some(k) = self.smooth_steps {
            return Err(DetectorError::param(
                "pointwise.smooth_steps",
                format!(
                    "was replaced by pointwise.scales: write scales = [{k}] for one scale of {k} steps (the default is {:?})",
                    crate::scales::default_scales(self.steps)
                ),
            ));
        }
        crate::scales::check_steps(&self.scales(), self.steps).map_err(|problem| DetectorError::param("pointwise.scales", problem))?;
        if self.relative_steps == 1 || self.relative_steps == 2 {
            return Err(DetectorError::param(
                "pointwise.relative_steps",
                format!("must be 0 (absolute margins) or at least 3, got {}", self.relative_steps),
            ));
        }
        Ok(())
    }
}

/// Each of `margins` as its robust z against its recent past: (m − median) / MAD over the
/// window of the last `steps` values of `history` followed by `margins`, up to and
/// including it. Causal, and free of labels: `history` is what came before `margins` in
/// the same series (the file's held-out training margins). A window with no spread
/// (MAD 0, as at the very start) gives 0; NaNs stay NaN and are left out of windows.
///
/// # Examples
/// ```
/// use feedlab_detector::pointwise::relative;
/// // The same jump scores alike after a low and after a high stretch.
/// let low = relative(&[11.0], &[1.0, 2.0, 1.0, 2.0], 5);
/// let high = relative(&[110.0], &[100.0, 101.0, 100.0, 101.0], 5);
/// assert_eq!(low, high);
/// assert_eq!(relative(&[4.0], &[], 5), vec![0.0]);
/// ```
pub fn relative(margins: &[f64], history: &[f64], steps: usize) -> Vec<f64> {
    let all: Vec<f64> = history.iter().chain(margins).copied().collect();
    let mut window = Vec::with_capacity(steps);
    (history.len()..all.len())
        .map(|t| {
            if all[t].is_nan() {
                return f64::NAN;
            }
            window.clear();
            window.extend(all[(t + 1).saturating_sub(steps)..=t].iter().copied().filter(|v| !v.is_nan()));
            robust_z(all[t], &mut window)
        })
        .collect()
}

/// `value`'s robust z against `window` (its NaN-free recent past, itself included;
/// reordered): (value − median) / MAD, 0 where the MAD is 0. [`relative`] per step, and
/// a stream's margin filter, share it.
pub(crate) fn robust_z(value: f64, window: &mut [f64]) -> f64 {
    let mid = median(window);
    window.iter_mut().for_each(|v| *v = (*v - mid).abs());
    let mad = median(window);
    if mad > 0.0 { (value - mid) / mad } else { 0.0 }
}

/// The median of `values` (reordered), NaN-free and non-empty.
fn median(values: &mut [f64]) -> f64 {
    let n = values.len();
    let (_, &mut upper, _) = values.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        return upper;
    }
    let lower = values[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lower + upper) / 2.0
}

/// The causal moving mean of `margins` over `steps` steps: each step's value is the mean
/// of itself and the `steps - 1` before it (fewer at the start), so an alarm never waits
/// for a later sample. Summed afresh per step, in order, so the value does not depend on
/// what came before the window. A NaN stays in every mean it enters.
///
/// # Examples
/// ```
/// use feedlab_detector::pointwise::smooth;
/// assert_eq!(smooth(&[3.0, 0.0, 6.0, 0.0], 2), vec![3.0, 1.5, 3.0, 3.0]);
/// assert_eq!(smooth(&[3.0, 0.0], 1), vec![3.0, 0.0]);
/// ```
pub fn smooth(margins: &[f64], steps: usize) -> Vec<f64> {
    let steps = steps.max(1);
    (0..margins.len())
        .map(|t| {
            let window = &margins[(t + 1).saturating_sub(steps)..=t];
            window.iter().sum::<f64>() / window.len() as f64
        })
        .collect()
}

/// One step of a precision-recall curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PrPoint {
    /// Recall.
    pub recall: f64,
    /// Precision.
    pub precision: f64,
}

/// Confusion counts of per-step alarms.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepCounts {
    /// Anomalous steps with an alarm.
    pub tp: usize,
    /// Normal steps with an alarm.
    pub fp: usize,
    /// Normal steps without an alarm.
    pub tn: usize,
    /// Anomalous steps without an alarm.
    pub fn_: usize,
}

impl StepCounts {
    /// Counts `alarms` against `labels`.
    pub fn of(labels: &[bool], alarms: &[bool]) -> StepCounts {
        let mut c = StepCounts::default();
        for (&l, &a) in labels.iter().zip(alarms) {
            match (l, a) {
                (true, true) => c.tp += 1,
                (false, true) => c.fp += 1,
                (false, false) => c.tn += 1,
                (true, false) => c.fn_ += 1,
            }
        }
        c
    }

    fn add(&mut self, o: StepCounts) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.tn += o.tn;
        self.fn_ += o.fn_;
    }

    /// TP / (TP + FP); 0 when nothing is flagged.
    pub fn precision(&self) -> f64 {
        ratio(self.tp, self.tp + self.fp)
    }

    /// TP / (TP + FN).
    pub fn recall(&self) -> f64 {
        ratio(self.tp, self.tp + self.fn_)
    }

    /// Harmonic mean of precision and recall (0 when both are 0).
    pub fn f1(&self) -> f64 {
        let (p, r) = (self.precision(), self.recall());
        if p + r == 0.0 { 0.0 } else { 2.0 * p * r / (p + r) }
    }

    /// FP / (FP + TN): share of normal steps that raise an alarm.
    pub fn false_alarm_rate(&self) -> f64 {
        ratio(self.fp, self.fp + self.tn)
    }

    /// FN / (TP + FN): share of anomalous steps without an alarm.
    pub fn missed_alarm_rate(&self) -> f64 {
        ratio(self.fn_, self.tp + self.fn_)
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Alarms with every labelled segment that holds at least one alarm filled in whole: the
/// "point adjustment" of the benchmark literature.
///
/// # Examples
/// ```
/// use feedlab_detector::pointwise::point_adjusted;
/// let labels = [false, true, true, true, false];
/// let alarms = [false, false, true, false, true];
/// assert_eq!(point_adjusted(&labels, &alarms), vec![false, true, true, true, true]);
/// ```
pub fn point_adjusted(labels: &[bool], alarms: &[bool]) -> Vec<bool> {
    let mut out = alarms.to_vec();
    for seg in feedlab_dataset::series::segments(labels) {
        if alarms[seg.clone()].iter().any(|&a| a) {
            out[seg].iter_mut().for_each(|a| *a = true);
        }
    }
    out
}

/// The precision-recall curve of per-step scores, one point per distinct threshold
/// (highest first).
pub fn pr_curve(positives: &[f64], negatives: &[f64]) -> Vec<PrPoint> {
    let np = positives.len().max(1) as f64;
    threshold_sweep(positives, negatives).into_iter().map(|(tp, fp)| PrPoint { recall: tp / np, precision: tp / (tp + fp) }).collect()
}

/// Average precision: the sum over thresholds of the recall gained times the precision
/// there (the step-wise area under the PR curve, without interpolation).
///
/// # Examples
/// ```
/// use feedlab_detector::pointwise::{average_precision, pr_curve};
/// assert_eq!(average_precision(&pr_curve(&[3.0, 2.0], &[1.0])), 1.0);
/// // Scores 3 (normal), 2 (anomalous), 1 (anomalous): (1/2)(1/2) + (1/2)(2/3).
/// let ap = average_precision(&pr_curve(&[2.0, 1.0], &[3.0]));
/// assert!((ap - (0.25 + 1.0 / 3.0)).abs() < 1e-12);
/// ```
pub fn average_precision(points: &[PrPoint]) -> f64 {
    let mut previous = 0.0;
    let mut area = 0.0;
    for p in points {
        area += (p.recall - previous) * p.precision;
        previous = p.recall;
    }
    area
}

/// The `q`-quantile of `values` (linear between order statistics); the threshold rule
/// for point-wise alarms, applied to the margins of normal training data.
///
/// # Examples
/// ```
/// use feedlab_detector::pointwise::quantile;
/// assert_eq!(quantile(&[3.0, 1.0, 2.0, 4.0, 5.0], 0.5), 3.0);
/// assert_eq!(quantile(&[0.0, 10.0], 0.9), 9.0);
/// ```
pub fn quantile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return f64::INFINITY;
    }
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    if lo == hi { v[lo] } else { v[lo] + (v[hi] - v[lo]) * (pos - lo as f64) }
}

/// One series' per-step margins with its labels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoredSeries {
    /// Series id.
    pub series_id: u32,
    /// The file it came from.
    pub file: String,
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Per-step label.
    pub anomalous: Vec<bool>,
    /// Per-step margin (score minus its c-free threshold; higher = more anomalous).
    pub margin: Vec<f64>,
}

impl ScoredSeries {
    /// `series` with its per-step `margin`.
    pub fn of(series: &feedlab_dataset::series::Series, margin: Vec<f64>) -> ScoredSeries {
        ScoredSeries {
            series_id: series.series_id,
            file: series.file.clone(),
            time_s: series.time_s.clone(),
            anomalous: series.anomalous.clone(),
            margin,
        }
    }

    /// The point-wise alarm of each step: its margin exceeds `c`.
    pub fn alarms(&self, c: f64) -> Vec<bool> {
        self.margin.iter().map(|&m| m > c).collect()
    }
}

/// How one labelled segment was found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentDelay {
    /// Series id.
    pub series_id: u32,
    /// First and last-plus-one step of the segment.
    pub steps: (usize, usize),
    /// Segment start, s.
    pub start_s: f64,
    /// Seconds from the segment's first step to its first alarm; `None` when missed.
    pub delay_s: Option<f64>,
}

/// The false alarms of one test file.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileFalseAlarms {
    /// The file.
    pub file: String,
    /// Its normal test steps.
    pub normal_steps: usize,
    /// Those that alarmed.
    pub false_alarms: usize,
    /// Of its normal steps, those within the detector's memory after an anomalous step
    /// (a chunk: a model's state and the longest moving mean still hold the anomaly).
    #[serde(default)]
    pub normal_steps_after_anomaly: usize,
    /// Those of them that alarmed.
    #[serde(default)]
    pub false_alarms_after_anomaly: usize,
    /// Of its normal steps, those before the series' first anomalous step (all of a
    /// series without one): the system still in the state its training rows were in.
    #[serde(default)]
    pub normal_steps_before_anomaly: usize,
    /// Those of them that alarmed.
    #[serde(default)]
    pub false_alarms_before_anomaly: usize,
}

impl FileFalseAlarms {
    /// Share of the file's normal steps that alarmed (0 with none).
    pub fn rate(&self) -> f64 {
        ratio(self.false_alarms, self.normal_steps)
    }

    /// Adds another series' counts of the same file.
    fn add(&mut self, other: &FileFalseAlarms) {
        self.normal_steps += other.normal_steps;
        self.false_alarms += other.false_alarms;
        self.normal_steps_after_anomaly += other.normal_steps_after_anomaly;
        self.false_alarms_after_anomaly += other.false_alarms_after_anomaly;
        self.normal_steps_before_anomaly += other.normal_steps_before_anomaly;
        self.false_alarms_before_anomaly += other.false_alarms_before_anomaly;
    }

    /// The false alarms of `s` at `alarms`, with those within `memory_steps` after an
    /// anomalous step, and those before the first one, counted apart.
    fn of(s: &ScoredSeries, alarms: &[bool], memory_steps: usize) -> FileFalseAlarms {
        let mut out = FileFalseAlarms { file: s.file.clone(), ..FileFalseAlarms::default() };
        let mut since_anomaly = None;
        for (&anomalous, &alarm) in s.anomalous.iter().zip(alarms) {
            if anomalous {
                since_anomaly = Some(0);
                continue;
            }
            since_anomaly = since_anomaly.map(|n: usize| n + 1);
            let after = since_anomaly.is_some_and(|n| n <= memory_steps);
            out.normal_steps += 1;
            out.false_alarms += usize::from(alarm);
            out.normal_steps_after_anomaly += usize::from(after);
            out.false_alarms_after_anomaly += usize::from(after && alarm);
            let before = since_anomaly.is_none();
            out.normal_steps_before_anomaly += usize::from(before);
            out.false_alarms_before_anomaly += usize::from(before && alarm);
        }
        out
    }
}

/// Pooled false-alarm rates of a method's test files (see [`false_alarm_rates`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FalseAlarmRates {
    /// Over all normal test steps.
    pub all: f64,
    /// Over those more than the memory after any anomaly: the rate c promises, since
    /// held-out training chunks hold no anomaly to remember.
    pub away: f64,
    /// Over those before each series' first anomaly: the system in the state its
    /// training rows came from (an anomaly may leave it in another). `None` without
    /// such steps (or counts from before they were kept).
    pub before_any: Option<f64>,
}

/// The false-alarm rates of `files` pooled: over all their normal steps, away from any
/// anomaly (more than the memory after one), and before the first anomaly.
pub fn false_alarm_rates(files: &[FileFalseAlarms]) -> FalseAlarmRates {
    let sum = |f: fn(&FileFalseAlarms) -> usize| files.iter().map(f).sum::<usize>();
    let (n, fa) = (sum(|f| f.normal_steps), sum(|f| f.false_alarms));
    let (n_after, fa_after) = (sum(|f| f.normal_steps_after_anomaly), sum(|f| f.false_alarms_after_anomaly));
    let (n_before, fa_before) = (sum(|f| f.normal_steps_before_anomaly), sum(|f| f.false_alarms_before_anomaly));
    FalseAlarmRates {
        all: ratio(fa, n),
        away: ratio(fa - fa_after, n - n_after),
        before_any: (n_before > 0).then(|| ratio(fa_before, n_before)),
    }
}

/// Point-wise results of one method at one threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointwiseSummary {
    /// The constant c: a step alarms when its margin exceeds it.
    pub threshold_c: f64,
    /// Confusion counts over every test step.
    pub counts: StepCounts,
    /// Point-wise precision.
    pub precision: f64,
    /// Point-wise recall.
    pub recall: f64,
    /// Point-wise F1.
    pub f1: f64,
    /// F1 after point adjustment (reported for comparison with the literature only).
    pub f1_point_adjusted: f64,
    /// FP / (FP + TN).
    pub false_alarm_rate: f64,
    /// FN / (TP + FN).
    pub missed_alarm_rate: f64,
    /// Area under the ROC curve of the per-step margin.
    pub roc_auc: f64,
    /// Its bootstrap interval over the test series (whole series resampled: steps of
    /// one series are not independent); set by the study.
    #[serde(default)]
    pub roc_auc_interval: Option<crate::bootstrap::Interval>,
    /// The F1's bootstrap interval over the test series; set by the study.
    #[serde(default)]
    pub f1_interval: Option<crate::bootstrap::Interval>,
    /// The false-alarm rate's bootstrap interval over the test series; set by the study.
    #[serde(default)]
    pub false_alarm_interval: Option<crate::bootstrap::Interval>,
    /// Average precision of the per-step margin.
    pub pr_auc: f64,
    /// The best F1 over every threshold, chosen with the test labels: an oracle, not a
    /// detector's result, reported only for comparison with papers that report it.
    #[serde(default)]
    pub best_f1_oracle: f64,
    /// Labelled segments, and how many drew an alarm.
    pub segments: usize,
    /// Segments with at least one alarm.
    pub segments_detected: usize,
    /// Median delay over the detected segments, s.
    pub delay_median_s: Option<f64>,
    /// When the test series hold both anomaly-free and anomalous ones (one execution per
    /// file): the execution-level AUC of the study's statistic (the `min_alarm_steps`-th
    /// highest margin of each series).
    pub execution_auc: Option<f64>,
    /// Per segment.
    pub delays: Vec<SegmentDelay>,
    /// Per test file, in file order: its normal steps and how many alarmed (whether c
    /// keeps its promise run by run, not only pooled).
    #[serde(default)]
    pub per_file: Vec<FileFalseAlarms>,
    /// ROC curve (thinned to at most [`CURVE_POINTS`] points).
    pub roc: Vec<RocPoint>,
    /// PR curve (thinned likewise).
    pub pr: Vec<PrPoint>,
}

/// Curves are thinned to this many points for reports.
pub const CURVE_POINTS: usize = 200;

fn thin<T: Copy>(points: &[T]) -> Vec<T> {
    if points.len() <= CURVE_POINTS {
        return points.to_vec();
    }
    let last = points.len() - 1;
    (0..CURVE_POINTS).map(|k| points[k * last / (CURVE_POINTS - 1)]).collect()
}

/// The bootstrap interval of the per-step ROC-AUC over `series`: each resample draws
/// whole series with replacement and pools their steps.
pub fn roc_auc_interval(series: &[ScoredSeries], config: &crate::bootstrap::BootstrapConfig) -> crate::bootstrap::Interval {
    crate::bootstrap::interval(series.len(), config, |resample| {
        let (mut pos, mut neg) = (Vec::new(), Vec::new());
        for &i in resample {
            for (&m, &l) in series[i].margin.iter().zip(&series[i].anomalous) {
                if l { pos.push(m) } else { neg.push(m) }
            }
        }
        crate::metrics::mann_whitney_auc(&pos, &neg)
    })
}

/// Bootstrap intervals of the point-wise F1 and false-alarm rate at `c`, whole test series
/// resampled as for [`roc_auc_interval`] (the steps of one series are not independent).
pub fn f1_and_false_alarm_intervals(
    series: &[ScoredSeries],
    c: f64,
    config: &crate::bootstrap::BootstrapConfig,
) -> (crate::bootstrap::Interval, crate::bootstrap::Interval) {
    let counts: Vec<StepCounts> = series.iter().map(|s| StepCounts::of(&s.anomalous, &s.alarms(c))).collect();
    let pooled = |resample: &[usize]| {
        let mut total = StepCounts::default();
        resample.iter().for_each(|&i| total.add(counts[i]));
        total
    };
    let f1 = crate::bootstrap::interval(series.len(), config, |r| pooled(r).f1());
    let far = crate::bootstrap::interval(series.len(), config, |r| pooled(r).false_alarm_rate());
    (f1, far)
}

/// Summarises `series` with alarms where the margin exceeds `c`; `min_alarm_steps` is the
/// execution-level alarm rule for [`PointwiseSummary::execution_auc`]; the per-file false
/// alarms count those within `memory_steps` after an anomalous step apart.
pub fn summarise(series: &[ScoredSeries], c: f64, min_alarm_steps: usize, memory_steps: usize) -> PointwiseSummary {
    let mut counts = StepCounts::default();
    let mut adjusted = StepCounts::default();
    let mut delays = Vec::new();
    let mut per_file: std::collections::BTreeMap<&str, FileFalseAlarms> = std::collections::BTreeMap::new();
    let (mut positives, mut negatives) = (Vec::new(), Vec::new());
    for s in series {
        let alarms = s.alarms(c);
        let own = StepCounts::of(&s.anomalous, &alarms);
        counts.add(own);
        let file = FileFalseAlarms::of(s, &alarms, memory_steps);
        per_file.entry(s.file.as_str()).and_modify(|f| f.add(&file)).or_insert(file);
        adjusted.add(StepCounts::of(&s.anomalous, &point_adjusted(&s.anomalous, &alarms)));
        for seg in feedlab_dataset::series::segments(&s.anomalous) {
            let first = (seg.start..seg.end).find(|&t| alarms[t]);
            delays.push(SegmentDelay {
                series_id: s.series_id,
                steps: (seg.start, seg.end),
                start_s: s.time_s[seg.start],
                delay_s: first.map(|t| s.time_s[t] - s.time_s[seg.start]),
            });
        }
        for (&m, &l) in s.margin.iter().zip(&s.anomalous) {
            if l { positives.push(m) } else { negatives.push(m) }
        }
    }
    let roc_curve = roc(&positives, &negatives);
    let pr = pr_curve(&positives, &negatives);
    let (mut anomalous_series, mut normal_series) = (Vec::new(), Vec::new());
    for s in series {
        // The feeding protocol's statistic: an anomalous series counts from its first
        // anomalous step on.
        let onset = s.anomalous.iter().position(|&a| a).and_then(|t| s.time_s.get(t).copied());
        let statistic = crate::evaluation::execution_statistic(&s.time_s, &s.margin, min_alarm_steps, onset);
        if onset.is_some() { anomalous_series.push(statistic) } else { normal_series.push(statistic) }
    }
    let execution_auc = (!anomalous_series.is_empty() && !normal_series.is_empty())
        .then(|| crate::metrics::mann_whitney_auc(&anomalous_series, &normal_series));
    let mut detected: Vec<f64> = delays.iter().filter_map(|d| d.delay_s).collect();
    detected.sort_by(f64::total_cmp);
    PointwiseSummary {
        threshold_c: c,
        counts,
        precision: counts.precision(),
        recall: counts.recall(),
        f1: counts.f1(),
        f1_point_adjusted: adjusted.f1(),
        false_alarm_rate: counts.false_alarm_rate(),
        missed_alarm_rate: counts.missed_alarm_rate(),
        roc_auc: auc(&roc_curve),
        roc_auc_interval: None,
        f1_interval: None,
        false_alarm_interval: None,
        pr_auc: average_precision(&pr),
        best_f1_oracle: pr
            .iter()
            .map(|p| if p.precision + p.recall > 0.0 { 2.0 * p.precision * p.recall / (p.precision + p.recall) } else { 0.0 })
            .fold(0.0, f64::max),
        segments: delays.len(),
        segments_detected: detected.len(),
        delay_median_s: (!detected.is_empty()).then(|| quantile(&detected, 0.5)),
        execution_auc,
        delays,
        per_file: per_file.into_values().collect(),
        roc: thin(&roc_curve),
        pr: thin(&pr),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scales out of range, unordered or empty are refused by name, as is the old
    /// `smooth_steps`; the smoothing is causal (a step never sees a later one) and a NaN
    /// stays in the means it enters.
    #[test]
    fn smoothing_is_checked_and_causal() {
        for bad in [vec![0], vec![65], vec![], vec![4, 4], vec![16, 4]] {
            let config = PointwiseConfig { scales: Some(bad.clone()), ..PointwiseConfig::default() };
            let e = config.check().expect_err("refused").to_string();
            assert!(e.contains("pointwise.scales") && e.contains(&format!("{bad:?}")), "{e}");
        }
        let old = PointwiseConfig { smooth_steps: Some(3), ..PointwiseConfig::default() }.check().expect_err("refused").to_string();
        assert!(old.contains("pointwise.smooth_steps") && old.contains("scales = [3]"), "{old}");
        assert!(PointwiseConfig { scales: Some(vec![1, 64]), ..PointwiseConfig::default() }.check().is_ok());
        assert_eq!(PointwiseConfig::default().scales(), vec![1, 4, 16]);
        let margins = [1.0, 2.0, 3.0, 4.0, 100.0];
        let smoothed = smooth(&margins, 3);
        assert_eq!(&smoothed[..4], &[1.0, 1.5, 2.0, 3.0], "the spike at the end moves nothing before it");
        assert_eq!(smoothed[4], (3.0 + 4.0 + 100.0) / 3.0);
        let with_nan = smooth(&[1.0, f64::NAN, 1.0, 1.0, 1.0], 2);
        assert!(with_nan[1].is_nan() && with_nan[2].is_nan() && with_nan[3] == 1.0, "{with_nan:?}");
    }

    /// `relative_steps` of 1 or 2 is refused by name; relative margins are causal, do not
    /// see an offset or a scale shared by the window, follow a slow drift, and keep a
    /// jump standing out.
    #[test]
    fn relative_margins_are_checked_causal_and_follow_drift() {
        for bad in [1, 2] {
            let e = PointwiseConfig { relative_steps: bad, ..PointwiseConfig::default() }.check().expect_err("refused").to_string();
            assert!(e.contains("pointwise.relative_steps") && e.contains(&bad.to_string()), "{e}");
        }
        assert!(PointwiseConfig { relative_steps: 3, ..PointwiseConfig::default() }.check().is_ok());
        // A noisy level that drifts upward, with one jump of 5 at step 300.
        let noise = |t: usize| ((t * 7919 % 1000) as f64 / 1000.0 - 0.5) * 0.2;
        let mut margins: Vec<f64> = (0..400).map(|t| t as f64 * 0.002 + noise(t)).collect();
        margins[300] += 5.0;
        let history: Vec<f64> = (0..50).map(|t| noise(t + 1000)).collect();
        let z = relative(&margins, &history, 50);
        assert_eq!(z.len(), margins.len());
        let mut later = margins.clone();
        later[399] += 100.0;
        assert_eq!(&relative(&later, &history, 50)[..399], &z[..399], "a later margin moves nothing before it");
        let scaled: Vec<f64> = margins.iter().map(|m| 3.0 * m + 7.0).collect();
        let history_scaled: Vec<f64> = history.iter().map(|m| 3.0 * m + 7.0).collect();
        let z_scaled = relative(&scaled, &history_scaled, 50);
        assert!(z.iter().zip(&z_scaled).all(|(a, b)| (a - b).abs() < 1e-9), "offset and scale do not matter");
        // The drift takes the absolute margins from 0 to 0.8, eight times the noise;
        // relative ones stay small.
        let quiet = z.iter().enumerate().filter(|&(t, _)| t != 300).map(|(_, v)| v.abs()).fold(0.0, f64::max);
        assert!(quiet < 4.0, "drift followed: largest |z| off the jump {quiet}");
        assert!(z[300] > 2.0 * quiet, "the jump stands out: {} against {quiet}", z[300]);
        let with_nan = relative(&[1.0, f64::NAN, 2.0], &[], 3);
        assert!(with_nan[1].is_nan() && with_nan[2].is_finite(), "{with_nan:?}");
    }

    /// Ten steps worked by hand: labels 0001111000, margins below; c = 0.5.
    #[test]
    fn a_small_example_matches_the_hand_computed_metrics() {
        let anomalous: Vec<bool> = "0001111000".chars().map(|c| c == '1').collect();
        let margin = vec![0.1, 0.6, 0.2, 0.3, 0.7, 0.9, 0.4, 0.2, 0.1, 0.0];
        let s = ScoredSeries { series_id: 0, file: "x".into(), time_s: (0..10).map(|i| i as f64 * 0.5).collect(), anomalous, margin };
        let r = summarise(&[s], 0.5, 2, 2);
        // Alarms at steps 1, 4, 5: TP 2 (4, 5), FP 1 (1), FN 2 (3, 6), TN 5.
        assert_eq!(r.counts, StepCounts { tp: 2, fp: 1, tn: 5, fn_: 2 });
        assert!((r.precision - 2.0 / 3.0).abs() < 1e-12);
        assert!((r.recall - 0.5).abs() < 1e-12);
        assert!((r.f1 - 4.0 / 7.0).abs() < 1e-12, "2PR/(P+R) = (2/3)/(7/6)");
        assert!((r.false_alarm_rate - 1.0 / 6.0).abs() < 1e-12);
        assert!((r.missed_alarm_rate - 0.5).abs() < 1e-12);
        // Normal steps 0, 1, 2 before the segment, 7, 8, 9 after it; with a memory of 2,
        // steps 7 and 8 are after the anomaly (neither alarmed), so away from it 1 of 4;
        // before it, 1 of 3.
        let file = &r.per_file[0];
        assert_eq!((file.normal_steps, file.false_alarms, file.normal_steps_after_anomaly, file.false_alarms_after_anomaly), (6, 1, 2, 0));
        assert_eq!((file.normal_steps_before_anomaly, file.false_alarms_before_anomaly), (3, 1));
        assert_eq!(false_alarm_rates(&r.per_file), FalseAlarmRates { all: 1.0 / 6.0, away: 1.0 / 4.0, before_any: Some(1.0 / 3.0) });
        // Point adjustment fills the segment 3..7: TP 4, FP 1 -> P 4/5, R 1, F1 8/9.
        assert!((r.f1_point_adjusted - 8.0 / 9.0).abs() < 1e-12);
        // The oracle's best threshold admits the top 5 margins (0.9, 0.7, 0.6, 0.4, 0.3):
        // P 4/5, R 1 -> 8/9, above the 4/7 that c = 0.5 gives.
        assert!((r.best_f1_oracle - 8.0 / 9.0).abs() < 1e-12, "{}", r.best_f1_oracle);
        // ROC-AUC by pair counting: positives {0.3, 0.7, 0.9, 0.4} vs negatives
        // {0.1, 0.6, 0.2, 0.2, 0.1, 0.0}: 0.3 beats 5, 0.7 and 0.9 beat 6, 0.4 beats 5 -> 22/24.
        assert!((r.roc_auc - 22.0 / 24.0).abs() < 1e-12, "{}", r.roc_auc);
        // AP: ranks 0.9 (P), 0.7 (P), 0.6 (N), 0.4 (P), 0.3 (P):
        // 1/4 * (1 + 1 + 3/4 + 4/5).
        assert!((r.pr_auc - (1.0 + 1.0 + 0.75 + 0.8) / 4.0).abs() < 1e-12, "{}", r.pr_auc);
        // First alarm of the segment at step 4, which starts at step 3: 0.5 s.
        assert_eq!(r.segments, 1);
        assert_eq!(r.delays[0].delay_s, Some(0.5));
        assert_eq!(r.delay_median_s, Some(0.5));
        assert_eq!(r.execution_auc, None, "one series: no execution-level AUC");
        assert_eq!(
            r.per_file,
            vec![FileFalseAlarms {
                file: "x".into(),
                normal_steps: 6,
                false_alarms: 1,
                normal_steps_after_anomaly: 2,
                false_alarms_after_anomaly: 0,
                normal_steps_before_anomaly: 3,
                false_alarms_before_anomaly: 1
            }]
        );
    }

    /// The F1 and false-alarm intervals resample whole series: they hold the point
    /// values, are degenerate when every series counts alike, and widen when series differ.
    #[test]
    fn f1_and_false_alarm_intervals_resample_whole_series() {
        let series = |id, margin: Vec<f64>, anomalous: Vec<bool>| ScoredSeries {
            series_id: id,
            file: format!("f{id}"),
            time_s: (0..margin.len()).map(|i| i as f64).collect(),
            anomalous,
            margin,
        };
        let config = crate::bootstrap::BootstrapConfig::default();
        // Each: 2 anomalous steps, one caught; 4 normal, one flagged.
        let alike: Vec<ScoredSeries> =
            (0..6).map(|id| series(id, vec![2.0, 0.0, 2.0, 0.0, 0.0, 0.0], vec![true, true, false, false, false, false])).collect();
        let (f1, far) = f1_and_false_alarm_intervals(&alike, 1.0, &config);
        let point = summarise(&alike, 1.0, 1, 0);
        assert_eq!((f1.lo, f1.hi), (point.f1, point.f1), "{f1:?}");
        assert_eq!((far.lo, far.hi), (0.25, 0.25), "{far:?}");
        // Half the series flag all their normal steps, half none.
        let mixed: Vec<ScoredSeries> =
            (0..6).map(|id| series(id, vec![2.0, 2.0, if id % 2 == 0 { 2.0 } else { 0.0 }, 0.0], vec![true, true, false, false])).collect();
        let (f1, far) = f1_and_false_alarm_intervals(&mixed, 1.0, &config);
        let point = summarise(&mixed, 1.0, 1, 0);
        assert!(far.lo < point.false_alarm_rate && point.false_alarm_rate < far.hi, "{far:?} around {}", point.false_alarm_rate);
        assert!(f1.lo < point.f1 && point.f1 < f1.hi, "{f1:?} around {}", point.f1);
    }

    #[test]
    fn whole_series_get_an_execution_level_auc() {
        let series = |id, anomalous: bool, margin: Vec<f64>| ScoredSeries {
            series_id: id,
            file: "x".into(),
            time_s: (0..margin.len()).map(|i| i as f64).collect(),
            anomalous: vec![anomalous; margin.len()],
            margin,
        };
        // Second-highest margins: normal 0.2 and 0.5, anomalous 0.4 and 0.9: 3 of 4 pairs.
        let all = [
            series(0, false, vec![0.1, 0.2, 0.3]),
            series(1, false, vec![0.5, 0.9, 0.0]),
            series(2, true, vec![0.4, 0.4, 0.1]),
            series(3, true, vec![0.9, 1.0, 0.2]),
        ];
        assert_eq!(summarise(&all, 0.5, 2, 0).execution_auc, Some(0.75));
    }

    #[test]
    fn a_missed_segment_has_no_delay() {
        let s = ScoredSeries {
            series_id: 3,
            file: "x".into(),
            time_s: vec![0.0, 1.0, 2.0],
            anomalous: vec![false, true, false],
            margin: vec![0.0, 0.1, 0.0],
        };
        let r = summarise(&[s], 1.0, 2, 0);
        assert_eq!((r.segments, r.segments_detected, r.delay_median_s), (1, 0, None));
        assert_eq!(r.recall, 0.0);
        assert_eq!(r.precision, 0.0);
    }
}
