//! The study's evaluation protocol on per-step margins: an execution is flagged at the
//! `min_alarm_steps`-th step over c; a flagged normal execution is a false positive, and
//! an anomalous one is a true positive when it is flagged at or after the anomaly's
//! onset, counting only the steps from the onset on. (Counting from the onset keeps the
//! true-positive rate monotone in c: with the first alarm of the whole window instead, a
//! low c flags every anomalous execution before its onset and the curve folds back.) Sweeping c over pooled folds gives the ROC curve, its AUC (trapezoid), the
//! AUC per anomaly type, detection delays and the true-positive rate at a low
//! false-positive rate.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::method::StepMargins;
use crate::metrics::{RocPoint, auc};
use crate::threshold::alarm_statistic;

/// One test execution's labels and margins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Participant (the fold it was held out in).
    pub participant_id: u32,
    /// Anomaly type; `None` for a normal execution.
    pub anomaly_type: Option<String>,
    /// Anomaly onset, s, on the execution's clock.
    pub onset_s: Option<f64>,
    /// The method's margins.
    pub margins: StepMargins,
}

impl Outcome {
    /// When the alarm is raised at constant `c`: for an anomalous execution counting only
    /// the steps from its onset on, for a normal one all steps.
    pub fn alarm_time_s(&self, c: f64, min_steps: usize) -> Option<f64> {
        alarm_time_s(&self.margins, c, min_steps, self.anomaly_type.as_ref().and(self.onset_s))
    }
}

/// Protocol settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvaluationConfig {
    /// Over-threshold steps that flag an execution (the original used 2).
    pub min_alarm_steps: usize,
    /// Values of c swept (quantiles of the execution statistics), besides the two ends.
    pub sweep_points: usize,
    /// False-positive rate at which detection delays are reported.
    pub delay_at_fpr: f64,
    /// False-positive rate at which the true-positive rate is reported.
    pub tpr_at_fpr: f64,
}

impl Default for EvaluationConfig {
    fn default() -> Self {
        EvaluationConfig { min_alarm_steps: 2, sweep_points: 200, delay_at_fpr: 0.10, tpr_at_fpr: 0.05 }
    }
}

/// Counts at one c.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// The constant.
    pub c: f64,
    /// True positives.
    pub tp: usize,
    /// False positives.
    pub fp: usize,
    /// True negatives.
    pub tn: usize,
    /// False negatives.
    pub fn_: usize,
}

impl SweepPoint {
    fn roc(&self) -> RocPoint {
        let p = (self.tp + self.fn_).max(1) as f64;
        let n = (self.fp + self.tn).max(1) as f64;
        RocPoint { fpr: self.fp as f64 / n, tpr: self.tp as f64 / p }
    }
}

/// When the alarm is raised at constant `c`, counting steps from `from_s` on, if it is.
pub fn alarm_time_s(m: &StepMargins, c: f64, min_steps: usize, from_s: Option<f64>) -> Option<f64> {
    let mut over = 0;
    for (t, v) in m.time_s.iter().zip(&m.margin) {
        if from_s.is_none_or(|from| *t >= from) && *v > c {
            over += 1;
            if over >= min_steps {
                return Some(*t);
            }
        }
    }
    None
}

fn count(outcomes: &[&Outcome], c: f64, min_steps: usize) -> SweepPoint {
    let mut p = SweepPoint { c, tp: 0, fp: 0, tn: 0, fn_: 0 };
    for o in outcomes {
        match (&o.anomaly_type, o.alarm_time_s(c, min_steps)) {
            (None, Some(_)) => p.fp += 1,
            (None, None) => p.tn += 1,
            (Some(_), Some(_)) => p.tp += 1,
            (Some(_), None) => p.fn_ += 1,
        }
    }
    p
}

/// The sweep over c: +infinity (nothing flagged), quantiles of the executions'
/// statistics, and the lowest value (everything flagged as early as possible).
pub fn sweep(outcomes: &[&Outcome], config: &EvaluationConfig) -> Vec<SweepPoint> {
    let k = config.min_alarm_steps;
    let mut stats: Vec<f64> = outcomes.iter().map(|o| alarm_statistic(&o.margins.margin, k)).filter(|s| s.is_finite()).collect();
    stats.sort_by(f64::total_cmp);
    stats.dedup();
    let mut cs = vec![f64::INFINITY];
    if !stats.is_empty() {
        let n = config.sweep_points.max(2).min(stats.len());
        for i in (0..n).rev() {
            // Just below each chosen statistic, so that execution is flagged.
            let s = stats[i * (stats.len() - 1) / (n - 1).max(1)];
            cs.push(s - 1e-9 * s.abs().max(1.0));
        }
    }
    cs.push(f64::NEG_INFINITY);
    cs.into_iter().map(|c| count(outcomes, c, k)).collect()
}

/// The ROC curve of a sweep, closed at (1, 1) (flagging everything regardless of timing)
/// for anomalies that leave fewer steps after their onset than an alarm needs.
pub fn roc_of(sweep: &[SweepPoint]) -> Vec<RocPoint> {
    let mut points: Vec<RocPoint> = sweep.iter().map(SweepPoint::roc).collect();
    points.push(RocPoint { fpr: 1.0, tpr: 1.0 });
    points.sort_by(|a, b| a.fpr.total_cmp(&b.fpr).then(a.tpr.total_cmp(&b.tpr)));
    points
}

/// Whether `o` is a failure at constant `c`: a missed anomaly or a false alarm.
pub fn failure(o: &Outcome, c: f64, min_steps: usize) -> Option<&'static str> {
    match (&o.anomaly_type, o.alarm_time_s(c, min_steps)) {
        (None, Some(_)) => Some("false alarm"),
        (Some(_), None) => Some("missed anomaly"),
        _ => None,
    }
}

/// What one method scored on one input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Area under the pooled ROC curve.
    pub auc: f64,
    /// AUC of each anomaly type's executions against all normal ones.
    pub auc_per_type: BTreeMap<String, f64>,
    /// True-positive rate at `tpr_at_fpr` false positives.
    pub tpr_at_low_fpr: f64,
    /// Median delay from onset to alarm of the true positives at `delay_at_fpr`, s.
    pub delay_median_s: Option<f64>,
    /// 90th percentile of those delays, s.
    pub delay_p90_s: Option<f64>,
    /// The constant c of the operating point at `delay_at_fpr` (where delays and
    /// failures are reported).
    #[serde(default)]
    pub operating_c: Option<f64>,
    /// The pooled ROC curve.
    pub roc: Vec<RocPoint>,
    /// Normal and anomalous test executions.
    pub counts: (usize, usize),
}

fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    Some(sorted[i])
}

/// Evaluates pooled outcomes of all folds.
pub fn summarise(outcomes: &[Outcome], config: &EvaluationConfig) -> Summary {
    let all: Vec<&Outcome> = outcomes.iter().collect();
    let points = sweep(&all, config);
    let roc = roc_of(&points);
    let normal: Vec<&Outcome> = outcomes.iter().filter(|o| o.anomaly_type.is_none()).collect();
    let mut types: BTreeMap<String, Vec<&Outcome>> = BTreeMap::new();
    for o in outcomes {
        if let Some(t) = &o.anomaly_type {
            types.entry(t.clone()).or_default().push(o);
        }
    }
    let auc_per_type = types
        .into_iter()
        .map(|(t, pos)| {
            let subset: Vec<&Outcome> = normal.iter().copied().chain(pos).collect();
            (t, auc(&roc_of(&sweep(&subset, config))))
        })
        .collect();
    let best_under = |fpr: f64| {
        points.iter().filter(|p| p.roc().fpr <= fpr + 1e-12).max_by(|a, b| a.roc().tpr.total_cmp(&b.roc().tpr)).copied()
    };
    let tpr_at_low_fpr = best_under(config.tpr_at_fpr).map_or(0.0, |p| p.roc().tpr);
    let mut delays: Vec<f64> = Vec::new();
    let operating = best_under(config.delay_at_fpr);
    if let Some(p) = operating {
        for o in outcomes.iter().filter(|o| o.anomaly_type.is_some()) {
            if let Some(t) = o.alarm_time_s(p.c, config.min_alarm_steps) {
                // Onsets before the feeding window count from its start.
                let onset = o.onset_s.unwrap_or(o.margins.time_s[0]).max(o.margins.time_s[0]);
                delays.push(t - onset);
            }
        }
    }
    delays.sort_by(f64::total_cmp);
    Summary {
        auc: auc(&roc),
        auc_per_type,
        tpr_at_low_fpr,
        delay_median_s: percentile(&delays, 0.5),
        delay_p90_s: percentile(&delays, 0.9),
        operating_c: operating.map(|p| p.c).filter(|c| c.is_finite()),
        roc,
        counts: (normal.len(), outcomes.len() - normal.len()),
    }
}
