//! The study's evaluation protocol on per-step margins. An execution is flagged at the
//! `min_alarm_steps`-th step whose margin exceeds c; a flagged normal execution is a
//! false positive, an anomalous one a true positive when flagged counting only the steps
//! from its onset on. So each execution has one exact statistic — the `min_alarm_steps`-th
//! largest margin over the steps that count (from the onset for an anomalous execution,
//! the whole window for a normal one) — and it is flagged at c exactly when that
//! statistic exceeds c. Everything derives from these statistics: the AUC (the exact
//! Mann–Whitney statistic, ties ½), the ROC curve, the AUC per anomaly type, the
//! true-positive rate at a low false-positive rate, the operating point of the delays,
//! and the bootstrap intervals over participants.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::bootstrap::{self, BootstrapConfig, Interval};
use crate::calibration::CalibrationConfig;
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::metrics::{RocPoint, mann_whitney_auc, roc};
use crate::threshold::alarm_statistic;

/// Bumped whenever a number of the protocol changes meaning; results of another version
/// are not compared. 2: exact statistics from the onset, Mann–Whitney AUC, intervals.
pub const PROTOCOL_VERSION: u32 = 2;

/// A constant c chosen for a false-alarm rate: by the study's cross-fitting on people
/// the fold's model never saw, by the LSTM-VAE on held-out executions of its own
/// training people, or by an external detector itself.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibratedC {
    /// The constant.
    #[serde(with = "crate::json_f64")]
    pub c: f64,
    /// The false-alarm rate it was chosen for.
    pub target_false_alarm_rate: f64,
    /// Median statistic of the normal executions c was chosen on (what an adaptation to
    /// a new person re-centres against); `None` when they are not known.
    #[serde(default)]
    pub pool_median: Option<f64>,
    /// How many normal executions c was chosen on (0 when not known).
    #[serde(default)]
    pub pool_executions: usize,
}

impl CalibratedC {
    /// A c whose calibration executions are not known (an external detector's own).
    pub fn given(c: f64, target_false_alarm_rate: f64) -> CalibratedC {
        CalibratedC { c, target_false_alarm_rate, pool_median: None, pool_executions: 0 }
    }

    /// c for `target_false_alarm_rate` on the pooled normal `statistics`.
    pub fn from_pool(statistics: &[f64], target_false_alarm_rate: f64) -> CalibratedC {
        CalibratedC {
            c: crate::threshold::c_for_false_alarm_rate(statistics, target_false_alarm_rate),
            target_false_alarm_rate,
            pool_median: crate::calibration::median(statistics),
            pool_executions: statistics.len(),
        }
    }
}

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
    /// The c chosen for this fold across people (cross-fitting), or an external
    /// detector's own.
    #[serde(default)]
    pub calibrated: Option<CalibratedC>,
    /// The c the method chose itself on held-out executions of its training people (the
    /// LSTM-VAE), reported beside the cross-fitted one.
    #[serde(default)]
    pub within: Option<CalibratedC>,
}

impl Outcome {
    /// From when steps count: the onset of an anomalous execution, else every step.
    pub fn counted_from_s(&self) -> Option<f64> {
        self.anomaly_type.as_ref().and(self.onset_s)
    }

    /// When the alarm is raised at constant `c` (counting steps from the onset on for
    /// an anomalous execution).
    pub fn alarm_time_s(&self, c: f64, min_steps: usize) -> Option<f64> {
        alarm_time_s(&self.margins, c, min_steps, self.counted_from_s())
    }

    /// Seconds from the onset (or from the window's start, for an onset before it) to the
    /// alarm at constant `c`; `None` when no alarm is raised.
    pub fn delay_s(&self, c: f64, min_steps: usize) -> Option<f64> {
        let first = *self.margins.time_s.first()?;
        Some(self.alarm_time_s(c, min_steps)? - self.onset_s.unwrap_or(first).max(first))
    }

    /// The execution's statistic: flagged at c exactly when it exceeds c.
    pub fn statistic(&self, min_steps: usize) -> f64 {
        execution_statistic(&self.margins.time_s, &self.margins.margin, min_steps, self.counted_from_s())
    }
}

/// Protocol settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvaluationConfig {
    /// Over-threshold steps that flag an execution (the original used 2).
    pub min_alarm_steps: usize,
    /// False-positive rate at which detection delays are reported.
    pub delay_at_fpr: f64,
    /// False-positive rate at which the true-positive rate is reported.
    pub tpr_at_fpr: f64,
    /// Confidence intervals.
    pub bootstrap: BootstrapConfig,
    /// How c is chosen across people, and the adaptations reported.
    pub calibration: CalibrationConfig,
}

impl Default for EvaluationConfig {
    fn default() -> Self {
        EvaluationConfig {
            min_alarm_steps: 2,
            delay_at_fpr: 0.10,
            tpr_at_fpr: 0.05,
            bootstrap: BootstrapConfig::default(),
            calibration: CalibrationConfig::default(),
        }
    }
}

impl EvaluationConfig {
    /// Checks every value once.
    pub fn check(&self) -> Result<(), DetectorError> {
        if self.min_alarm_steps == 0 {
            return Err(DetectorError::param("evaluation.min_alarm_steps", "must be at least 1, got 0"));
        }
        for (name, v) in [("evaluation.delay_at_fpr", self.delay_at_fpr), ("evaluation.tpr_at_fpr", self.tpr_at_fpr)] {
            if !(v > 0.0 && v < 1.0) {
                return Err(DetectorError::param(name, format!("must be in (0, 1), got {v}")));
            }
        }
        self.bootstrap.check()?;
        self.calibration.check()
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

/// The `min_steps`-th largest of the margins `margin` (at times `time_s`) over the steps
/// from `from_s` on (all steps when
/// `None`): the alarm at c is raised exactly when this exceeds c. -inf when fewer steps
/// count (no c raises it), NaN when a counted margin is NaN.
///
/// # Examples
/// ```
/// use feedlab_detector::evaluation::execution_statistic;
/// let (time_s, margin) = ([0.0, 1.0, 2.0, 3.0], [9.0, 8.0, 1.0, 2.0]);
/// assert_eq!(execution_statistic(&time_s, &margin, 2, None), 8.0);
/// // From an onset at 2 s the early peak does not count.
/// assert_eq!(execution_statistic(&time_s, &margin, 2, Some(2.0)), 1.0);
/// assert_eq!(execution_statistic(&time_s, &margin, 2, Some(3.0)), f64::NEG_INFINITY);
/// ```
pub fn execution_statistic(time_s: &[f64], margin: &[f64], min_steps: usize, from_s: Option<f64>) -> f64 {
    let counted: Vec<f64> = time_s.iter().zip(margin).filter(|(t, _)| from_s.is_none_or(|from| **t >= from)).map(|(_, v)| *v).collect();
    alarm_statistic(&counted, min_steps)
}

/// One test execution's statistic, with what the protocol needs of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scored {
    /// Execution id.
    pub execution_id: u32,
    /// Participant (fold).
    pub participant_id: u32,
    /// Anomaly type; `None` for a normal execution.
    pub anomaly_type: Option<String>,
    /// The execution statistic.
    #[serde(with = "crate::json_f64")]
    pub statistic: f64,
}

impl Scored {
    /// The statistics of `outcomes`.
    pub fn of(outcomes: &[Outcome], min_steps: usize) -> Vec<Scored> {
        outcomes
            .iter()
            .map(|o| Scored {
                execution_id: o.margins.execution_id,
                participant_id: o.participant_id,
                anomaly_type: o.anomaly_type.clone(),
                statistic: o.statistic(min_steps),
            })
            .collect()
    }
}

/// Which anomalous executions are the positives: all, or one type's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Positives<'a> {
    /// Every anomalous execution.
    All,
    /// The executions of one anomaly type.
    OfType(&'a str),
}

impl Positives<'_> {
    fn admits(&self, s: &Scored) -> Option<bool> {
        self.admits_type(s.anomaly_type.as_deref())
    }

    /// Whether an execution of `anomaly_type` is a positive (`Some(true)`), a negative
    /// (a normal one, `Some(false)`) or neither (another type's).
    pub fn admits_type(&self, anomaly_type: Option<&str>) -> Option<bool> {
        match (anomaly_type, self) {
            (None, _) => Some(false),
            (Some(_), Positives::All) => Some(true),
            (Some(t), Positives::OfType(want)) => (t == *want).then_some(true),
        }
    }
}

/// The statistics of positives and negatives among `scored`.
fn split<'a>(scored: impl Iterator<Item = &'a Scored>, positives: Positives) -> (Vec<f64>, Vec<f64>) {
    let (mut pos, mut neg) = (Vec::new(), Vec::new());
    for s in scored {
        match positives.admits(s) {
            Some(true) => pos.push(s.statistic),
            Some(false) => neg.push(s.statistic),
            None => {}
        }
    }
    (pos, neg)
}

/// The exact AUC of `scored` with `positives` against every normal execution.
pub fn auc(scored: &[Scored], positives: Positives) -> f64 {
    let (pos, neg) = split(scored.iter(), positives);
    mann_whitney_auc(&pos, &neg)
}

/// Scored executions grouped by participant, for resampling.
struct ByParticipant<'a> {
    ids: Vec<u32>,
    groups: Vec<Vec<&'a Scored>>,
}

impl<'a> ByParticipant<'a> {
    fn new(scored: &'a [Scored]) -> Self {
        let mut map: BTreeMap<u32, Vec<&Scored>> = BTreeMap::new();
        for s in scored {
            map.entry(s.participant_id).or_default().push(s);
        }
        let (ids, groups) = map.into_iter().unzip();
        ByParticipant { ids, groups }
    }

    fn auc(&self, resample: &[usize], positives: Positives) -> f64 {
        let (pos, neg) = split(resample.iter().flat_map(|&p| self.groups[p].iter().copied()), positives);
        mann_whitney_auc(&pos, &neg)
    }
}

/// The bootstrap interval over participants of the AUC of `scored`.
pub fn auc_interval(scored: &[Scored], positives: Positives, config: &BootstrapConfig) -> Interval {
    let groups = ByParticipant::new(scored);
    bootstrap::interval(groups.ids.len(), config, |r| groups.auc(r, positives))
}

/// A paired comparison of two methods (or a new run and its baseline) on the same
/// participants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Difference {
    /// AUC of the first minus AUC of the second.
    #[serde(with = "crate::json_f64")]
    pub difference: f64,
    /// Its paired bootstrap interval over participants.
    pub interval: Interval,
}

/// The AUC of `a` minus that of `b`, with the paired bootstrap interval: each resample
/// draws participants (of those both were tested on) and computes both AUCs on them.
pub fn paired_difference(a: &[Scored], b: &[Scored], positives: Positives, config: &BootstrapConfig) -> Difference {
    let (ga, gb) = (ByParticipant::new(a), ByParticipant::new(b));
    let common: Vec<(usize, usize)> =
        ga.ids.iter().enumerate().filter_map(|(i, id)| gb.ids.iter().position(|x| x == id).map(|j| (i, j))).collect();
    let on = |g: &ByParticipant, side: fn(&(usize, usize)) -> usize, r: &[usize]| -> f64 {
        let idx: Vec<usize> = r.iter().map(|&k| side(&common[k])).collect();
        g.auc(&idx, positives)
    };
    let all: Vec<usize> = (0..common.len()).collect();
    let difference = on(&ga, |p| p.0, &all) - on(&gb, |p| p.1, &all);
    let interval = bootstrap::interval(common.len(), config, |r| on(&ga, |p| p.0, r) - on(&gb, |p| p.1, r));
    Difference { difference, interval }
}

/// The realised rates at a calibrated c, on the held-out people's test executions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationCheck {
    /// The false-alarm rate aimed at.
    pub target_false_alarm_rate: f64,
    /// The share of test normal executions flagged.
    pub false_alarm_rate: f64,
    /// The share of test anomalous executions flagged.
    pub detection_rate: f64,
    /// Test normal executions and how many were flagged.
    #[serde(default)]
    pub false_alarms: (usize, usize),
    /// Test anomalous executions and how many were flagged.
    #[serde(default)]
    pub detections: (usize, usize),
    /// Exact (Clopper–Pearson) 95% interval of the false-alarm rate.
    #[serde(default)]
    pub false_alarm_interval: Option<Interval>,
    /// The rates a detector keeping its promise gives 95% of the time on as many normal
    /// executions (exact binomial): the promise holds when the realised rate is inside.
    #[serde(default)]
    pub target_interval: Option<Interval>,
    /// Each held-out person's false alarms: (participant, normal executions, flagged).
    #[serde(default)]
    pub per_person: Vec<(u32, usize, usize)>,
    /// After re-centring c on each person's first k normal executions (k = 0 unadapted),
    /// those k left out of the person's test statistics.
    #[serde(default)]
    pub adapted: Vec<AdaptedCheck>,
}

impl CalibrationCheck {
    /// Whether the realised false-alarm rate lies inside the target's binomial interval.
    pub fn keeps_promise(&self) -> Option<bool> {
        self.target_interval.map(|i| self.false_alarm_rate >= i.lo - 1e-12 && self.false_alarm_rate <= i.hi + 1e-12)
    }
}

/// Rates at c re-centred on each person after k of their normal executions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptedCheck {
    /// Normal executions of each person the adaptation used.
    pub k: usize,
    /// Share of the remaining normal test executions flagged.
    pub false_alarm_rate: f64,
    /// Its exact 95% interval.
    pub false_alarm_interval: Interval,
    /// Share of the anomalous test executions flagged.
    pub detection_rate: f64,
    /// Normal executions counted (each person's first k left out), and anomalous.
    pub counts: (usize, usize),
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
    /// Exact AUC over all test executions of all folds.
    #[serde(with = "crate::json_f64")]
    pub auc: f64,
    /// Its bootstrap interval over participants.
    pub auc_interval: Interval,
    /// AUC of each anomaly type's executions against all normal ones.
    #[serde(with = "crate::json_f64::map")]
    pub auc_per_type: BTreeMap<String, f64>,
    /// Their intervals.
    pub auc_per_type_interval: BTreeMap<String, Interval>,
    /// True-positive rate at `tpr_at_fpr` false positives.
    pub tpr_at_low_fpr: f64,
    /// Median delay from onset to alarm of the true positives at `delay_at_fpr`, s.
    pub delay_median_s: Option<f64>,
    /// 90th percentile of those delays, s.
    pub delay_p90_s: Option<f64>,
    /// The constant c of the operating point at `delay_at_fpr` (where delays and
    /// failures are reported).
    pub operating_c: Option<f64>,
    /// At the c chosen for each fold across people (or an external detector's own).
    pub calibration: Option<CalibrationCheck>,
    /// At the c the method chose itself on its training people (the LSTM-VAE).
    #[serde(default)]
    pub calibration_within: Option<CalibrationCheck>,
    /// The pooled ROC curve.
    pub roc: Vec<RocPoint>,
    /// Normal and anomalous test executions.
    pub counts: (usize, usize),
    /// Every test execution's statistic: what the numbers above derive from, and what
    /// paired comparisons resample.
    pub statistics: Vec<Scored>,
}

fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    Some(sorted[i])
}

/// The constant c at the highest true-positive rate with at most `fpr` false positives:
/// flagging exactly the executions whose statistic is at least some value v means c is
/// the next lower distinct statistic (or -inf). `None` when no execution can be flagged.
fn operating_c(scored: &[Scored], fpr: f64) -> Option<f64> {
    let mut values: Vec<f64> = scored.iter().map(|s| s.statistic).filter(|v| !v.is_nan() && *v > f64::NEG_INFINITY).collect();
    values.sort_by(|a, b| b.total_cmp(a));
    values.dedup();
    let negatives = scored.iter().filter(|s| s.anomaly_type.is_none()).count().max(1) as f64;
    // NaN is never at or above a value.
    let mut normal: Vec<f64> = scored.iter().filter(|s| s.anomaly_type.is_none() && !s.statistic.is_nan()).map(|s| s.statistic).collect();
    normal.sort_by(|a, b| b.total_cmp(a));
    let mut best = None;
    for (i, v) in values.iter().enumerate() {
        // Normals at or above v, counted in the descending list.
        let fp = normal.partition_point(|s| s >= v) as f64;
        if fp / negatives > fpr + 1e-12 {
            break;
        }
        best = Some(values.get(i + 1).copied().unwrap_or(f64::NEG_INFINITY));
    }
    best
}

/// The rates at the c `chosen` picks for each outcome, with intervals, per person, and
/// after each adaptation `k` of `adapt` (an outcome's executions are in the order they
/// were run: a person's first normal ones adapt).
fn calibration_check(
    outcomes: &[Outcome],
    scored: &[Scored],
    chosen: fn(&Outcome) -> Option<CalibratedC>,
    adapt: &[usize],
) -> Option<CalibrationCheck> {
    let target = chosen(outcomes.first()?)?.target_false_alarm_rate;
    let cs: Vec<CalibratedC> = outcomes.iter().map(chosen).collect::<Option<_>>()?;
    let flagged_at = |pick: &dyn Fn(usize) -> Option<f64>| {
        let (mut flagged, mut total) = ([0usize; 2], [0usize; 2]);
        for (i, s) in scored.iter().enumerate() {
            let Some(c) = pick(i) else { continue };
            let k = usize::from(s.anomaly_type.is_some());
            total[k] += 1;
            flagged[k] += usize::from(s.statistic > c);
        }
        (flagged, total)
    };
    let rate = |f: usize, t: usize| f as f64 / t.max(1) as f64;
    let exact = |f: usize, t: usize| {
        let (lo, hi) = crate::calibration::clopper_pearson(f, t, 0.95);
        Interval { lo, hi }
    };
    let (flagged, total) = flagged_at(&|i| Some(cs[i].c));
    let mut people: Vec<u32> = scored.iter().map(|s| s.participant_id).collect();
    people.sort_unstable();
    people.dedup();
    let per_person = people
        .iter()
        .map(|&p| {
            let normal: Vec<usize> =
                (0..scored.len()).filter(|&i| scored[i].participant_id == p && scored[i].anomaly_type.is_none()).collect();
            (p, normal.len(), normal.iter().filter(|&&i| scored[i].statistic > cs[i].c).count())
        })
        .collect();
    let adapted = if cs.iter().all(|c| c.pool_median.is_some()) { adapted_checks(scored, &cs, &people, adapt) } else { Vec::new() };
    let (lo, hi) = crate::calibration::target_interval(total[0], target, 0.95);
    Some(CalibrationCheck {
        target_false_alarm_rate: target,
        false_alarm_rate: rate(flagged[0], total[0]),
        detection_rate: rate(flagged[1], total[1]),
        false_alarms: (total[0], flagged[0]),
        detections: (total[1], flagged[1]),
        false_alarm_interval: Some(exact(flagged[0], total[0])),
        target_interval: Some(Interval { lo, hi }),
        per_person,
        adapted,
    })
}

/// The rates after re-centring each person's c on their first k normal executions. Only
/// what comes after the k-th is scored with the re-centred c: an anomaly before it
/// happened before the adaptation could be made. "After" is in execution order, which a
/// dataset keeps in time order per person (the simulator numbers a person's executions
/// session by session, take by take).
fn adapted_checks(scored: &[Scored], cs: &[CalibratedC], people: &[u32], adapt: &[usize]) -> Vec<AdaptedCheck> {
    adapt
        .iter()
        .map(|&k| {
            let (mut flagged, mut total) = ([0usize; 2], [0usize; 2]);
            for &p in people {
                let mut mine: Vec<usize> = (0..scored.len()).filter(|&i| scored[i].participant_id == p).collect();
                mine.sort_by_key(|&i| scored[i].execution_id);
                let normal: Vec<usize> = mine.iter().copied().filter(|&i| scored[i].anomaly_type.is_none()).collect();
                let used = &normal[..k.min(normal.len())];
                let first: Vec<f64> = used.iter().map(|&i| scored[i].statistic).collect();
                let from = used.last().map_or(0, |&last| mine.iter().position(|&i| i == last).map_or(0, |at| at + 1));
                for &i in &mine[from..] {
                    let c = crate::calibration::adapted_c(cs[i].c, cs[i].pool_median.unwrap_or(0.0), &first);
                    let a = usize::from(scored[i].anomaly_type.is_some());
                    total[a] += 1;
                    flagged[a] += usize::from(scored[i].statistic > c);
                }
            }
            let (lo, hi) = crate::calibration::clopper_pearson(flagged[0], total[0], 0.95);
            AdaptedCheck {
                k,
                false_alarm_rate: flagged[0] as f64 / total[0].max(1) as f64,
                false_alarm_interval: Interval { lo, hi },
                detection_rate: flagged[1] as f64 / total[1].max(1) as f64,
                counts: (total[0], total[1]),
            }
        })
        .collect()
}

/// Evaluates pooled outcomes of all folds.
pub fn summarise(outcomes: &[Outcome], config: &EvaluationConfig) -> Summary {
    let k = config.min_alarm_steps;
    let statistics = Scored::of(outcomes, k);
    let (pos, neg) = split(statistics.iter(), Positives::All);
    let curve = roc(&pos, &neg);
    let mut types: Vec<String> = statistics.iter().filter_map(|s| s.anomaly_type.clone()).collect();
    types.sort();
    types.dedup();
    let auc_per_type = types.iter().map(|t| (t.clone(), auc(&statistics, Positives::OfType(t)))).collect();
    let auc_per_type_interval =
        types.iter().map(|t| (t.clone(), auc_interval(&statistics, Positives::OfType(t), &config.bootstrap))).collect();
    // The ROC curve's last point flags the executions no c can flag (-inf): leave it out
    // of the operating points.
    let tpr_at_low_fpr = curve.iter().filter(|p| p.fpr <= config.tpr_at_fpr + 1e-12).map(|p| p.tpr).fold(0.0, f64::max);
    let operating = operating_c(&statistics, config.delay_at_fpr);
    let mut delays: Vec<f64> = Vec::new();
    if let Some(c) = operating {
        delays.extend(outcomes.iter().filter(|o| o.anomaly_type.is_some()).filter_map(|o| o.delay_s(c, k)));
    }
    delays.sort_by(f64::total_cmp);
    Summary {
        auc: mann_whitney_auc(&pos, &neg),
        auc_interval: auc_interval(&statistics, Positives::All, &config.bootstrap),
        auc_per_type,
        auc_per_type_interval,
        tpr_at_low_fpr,
        delay_median_s: percentile(&delays, 0.5),
        delay_p90_s: percentile(&delays, 0.9),
        operating_c: operating.filter(|c| c.is_finite()),
        calibration: calibration_check(outcomes, &statistics, |o| o.calibrated, &config.calibration.adapt),
        calibration_within: calibration_check(outcomes, &statistics, |o| o.within, &[]),
        roc: curve,
        counts: (neg.len(), pos.len()),
        statistics,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::auc as trapezoid;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn outcome(id: u32, participant: u32, anomaly: Option<(&str, f64)>, margins: &[f64]) -> Outcome {
        Outcome {
            participant_id: participant,
            anomaly_type: anomaly.map(|(t, _)| t.to_string()),
            onset_s: anomaly.map(|(_, s)| s),
            margins: StepMargins { execution_id: id, time_s: (0..margins.len()).map(|i| i as f64).collect(), margin: margins.to_vec() },
            calibrated: None,
            within: None,
        }
    }

    fn config() -> EvaluationConfig {
        EvaluationConfig { bootstrap: BootstrapConfig { resamples: 200, ..BootstrapConfig::default() }, ..EvaluationConfig::default() }
    }

    #[test]
    fn an_adapted_c_scores_only_what_comes_after_the_executions_it_adapted_on() {
        // One person: an anomaly (statistic 9) before their first normal execution, then
        // normals and a later anomaly. Adapting on the first normal must leave the early
        // anomaly out: it happened before the adaptation was possible.
        let scored = |id: u32, anomalous: bool, statistic: f64| Scored {
            execution_id: id,
            participant_id: 0,
            anomaly_type: anomalous.then(|| "collision".to_string()),
            statistic,
        };
        let executions = [scored(0, true, 9.0), scored(1, false, 1.0), scored(2, false, 1.2), scored(3, true, 8.0), scored(4, false, 0.9)];
        let c = CalibratedC { c: 2.0, target_false_alarm_rate: 0.05, pool_median: Some(1.0), pool_executions: 10 };
        let checks = adapted_checks(&executions, &[c; 5], &[0], &[0, 1]);
        assert_eq!(checks[0].counts, (3, 2), "k = 0 scores everything");
        assert_eq!(checks[1].counts, (2, 1), "k = 1 scores the two later normals and the later anomaly only");
        // Renumbered in the same order, nothing changes.
        let renumbered: Vec<Scored> = executions.iter().map(|s| Scored { execution_id: 10 * s.execution_id + 7, ..s.clone() }).collect();
        assert_eq!(adapted_checks(&renumbered, &[c; 5], &[0], &[0, 1])[1].counts, (2, 1));
    }

    #[test]
    fn a_peak_before_the_onset_does_not_count() {
        // Normals n1 (statistic 5) > n2 (statistic 1); the anomaly peaks at 9 before its
        // onset at t = 2 and reaches 3 after it: it beats n2 and loses to n1.
        let outcomes = [
            outcome(0, 0, None, &[5.0, 5.0, 0.0, 0.0]),
            outcome(1, 1, None, &[1.0, 1.0, 0.0, 0.0]),
            outcome(2, 2, Some(("collision", 2.0)), &[9.0, 9.0, 3.0, 3.0]),
        ];
        let s = summarise(&outcomes, &config());
        assert_eq!(s.auc, 0.5);
        assert_eq!(s.auc_per_type["collision"], 0.5);
        assert!((trapezoid(&s.roc) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn ties_count_half_and_an_anomaly_with_no_step_after_its_onset_is_never_flagged() {
        let outcomes = [
            outcome(0, 0, None, &[2.0, 2.0, 0.0]),
            outcome(1, 1, Some(("a", 0.0)), &[2.0, 2.0, 0.0]), // tie with the normal
            outcome(2, 1, Some(("b", 3.0)), &[9.0, 9.0, 9.0]), // onset after the last step
        ];
        let s = summarise(&outcomes, &config());
        assert_eq!(s.auc_per_type["a"], 0.5);
        assert_eq!(s.auc_per_type["b"], 0.0);
        assert_eq!(s.auc, 0.25);
        assert_eq!(s.statistics[2].statistic, f64::NEG_INFINITY);
    }

    #[test]
    fn more_than_two_hundred_executions_keep_every_threshold() {
        // 300 normals and 300 anomalies interleaved one by one: every pair is resolved,
        // a capped sweep would merge them.
        let mut outcomes = Vec::new();
        for i in 0..600u32 {
            let v = f64::from(i);
            let anomaly = (i % 2 == 1).then_some(("x", 0.0));
            outcomes.push(outcome(i, i % 8, anomaly, &[v, v]));
        }
        let s = summarise(&outcomes, &config());
        // Positive 2j+1 beats normals 0..=j: sum_{j<300} (j+1) / 300^2.
        let expected = (1..=300).sum::<u32>() as f64 / 90000.0;
        assert!((s.auc - expected).abs() < 1e-12, "{} vs {expected}", s.auc);
        assert_eq!(s.roc.len(), 601);
    }

    #[test]
    fn the_auc_equals_the_brute_force_pair_count_and_the_roc_area() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for case in 0..50 {
            let n = rng.random_range(2..40);
            let outcomes: Vec<Outcome> = (0..n)
                .map(|i| {
                    let len = rng.random_range(1..6);
                    // Coarse values so ties happen.
                    let m: Vec<f64> = (0..len).map(|_| f64::from(rng.random_range(0..5))).collect();
                    let anomaly = rng.random_bool(0.5).then(|| ("t", f64::from(rng.random_range(0..4))));
                    outcome(i, i % 3, anomaly, &m)
                })
                .collect();
            let s = summarise(&outcomes, &config());
            let (pos, neg): (Vec<&Scored>, Vec<&Scored>) = s.statistics.iter().partition(|x| x.anomaly_type.is_some());
            if pos.is_empty() || neg.is_empty() {
                assert!(s.auc.is_nan());
                continue;
            }
            let mut wins = 0.0;
            for p in &pos {
                for q in &neg {
                    wins += if p.statistic > q.statistic {
                        1.0
                    } else if p.statistic == q.statistic {
                        0.5
                    } else {
                        0.0
                    };
                }
            }
            let brute = wins / (pos.len() * neg.len()) as f64;
            assert!((s.auc - brute).abs() < 1e-12, "case {case}: {} vs {brute}", s.auc);
            assert!((trapezoid(&s.roc) - brute).abs() < 1e-12, "case {case}: ROC area");
        }
    }

    #[test]
    fn the_statistic_decides_the_alarm() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..200 {
            let m: Vec<f64> = (0..6).map(|_| rng.random_range(-2.0..2.0)).collect();
            let o = outcome(0, 0, rng.random_bool(0.5).then(|| ("t", f64::from(rng.random_range(0..6)))), &m);
            let c = rng.random_range(-2.0..2.0);
            assert_eq!(o.alarm_time_s(c, 2).is_some(), o.statistic(2) > c);
        }
    }

    #[test]
    fn a_nan_margin_gives_a_nan_auc() {
        let outcomes = [outcome(0, 0, None, &[f64::NAN, 1.0]), outcome(1, 1, Some(("a", 0.0)), &[2.0, 2.0])];
        assert!(summarise(&outcomes, &config()).auc.is_nan());
    }

    #[test]
    fn delays_are_reported_at_the_operating_point() {
        // Normals 1 and 2; the anomaly reaches 3 from t = 1, its onset.
        let outcomes = [
            outcome(0, 0, None, &[1.0, 1.0, 0.0]),
            outcome(1, 1, None, &[2.0, 2.0, 0.0]),
            outcome(2, 2, Some(("a", 1.0)), &[0.0, 3.0, 3.0]),
        ];
        let s = summarise(&outcomes, &EvaluationConfig { delay_at_fpr: 0.1, ..config() });
        // At no false positive, c = 2 (the highest normal): the anomaly alarms at t = 2.
        assert_eq!(s.operating_c, Some(2.0));
        assert_eq!(s.delay_median_s, Some(1.0));
        assert_eq!(s.tpr_at_low_fpr, 1.0);
    }

    /// Standard normal CDF (Abramowitz & Stegun 7.1.26, error below 1.5e-7).
    fn phi(x: f64) -> f64 {
        let z = x.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.3275911 * z);
        let poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
        let erf = 1.0 - poly * (-z * z).exp();
        if x >= 0.0 { 0.5 * (1.0 + erf) } else { 0.5 * (1.0 - erf) }
    }

    #[test]
    fn the_bootstrap_interval_covers_the_true_auc_at_about_its_nominal_rate() {
        // 10 participants, 6 normal statistics ~ N(0, 1) and 6 anomalous ~ N(1, 1) each:
        // the true AUC is Phi(1 / sqrt 2).
        let truth = phi(1.0 / std::f64::consts::SQRT_2);
        let bootstrap = BootstrapConfig { resamples: 400, confidence: 0.95, seed: 5 };
        let mut rng = ChaCha8Rng::seed_from_u64(2018);
        let normal = |rng: &mut ChaCha8Rng| -> f64 {
            // Box–Muller.
            let (u, v): (f64, f64) = (rng.random_range(f64::EPSILON..1.0), rng.random());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let repeats = 200;
        let mut covered = 0;
        for _ in 0..repeats {
            let mut scored = Vec::new();
            for p in 0..10u32 {
                for k in 0..12u32 {
                    let anomalous = k % 2 == 1;
                    let statistic = normal(&mut rng) + if anomalous { 1.0 } else { 0.0 };
                    scored.push(Scored {
                        execution_id: p * 12 + k,
                        participant_id: p,
                        anomaly_type: anomalous.then(|| "a".into()),
                        statistic,
                    });
                }
            }
            covered += usize::from(auc_interval(&scored, Positives::All, &bootstrap).contains(truth));
        }
        let rate = covered as f64 / repeats as f64;
        assert!((0.90..=0.99).contains(&rate), "a 95% interval covered the true AUC {truth:.3} in {rate:.3} of {repeats} repeats");
    }

    #[test]
    fn a_paired_difference_of_a_method_with_itself_is_zero_and_a_real_gap_excludes_zero() {
        let bootstrap = BootstrapConfig { resamples: 300, ..BootstrapConfig::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let a: Vec<Scored> = (0..120u32)
            .map(|i| {
                let anomalous = i % 2 == 0;
                Scored {
                    execution_id: i,
                    participant_id: i % 8,
                    anomaly_type: anomalous.then(|| "a".into()),
                    statistic: rng.random::<f64>() + if anomalous { 0.8 } else { 0.0 },
                }
            })
            .collect();
        let same = paired_difference(&a, &a, Positives::All, &bootstrap);
        assert_eq!((same.difference, same.interval.lo, same.interval.hi), (0.0, 0.0, 0.0));
        // The same executions with the anomalies' lead halved: worse on every resample.
        let b: Vec<Scored> = a
            .iter()
            .map(|s| Scored { statistic: if s.anomaly_type.is_some() { s.statistic - 0.4 } else { s.statistic }, ..s.clone() })
            .collect();
        let gap = paired_difference(&b, &a, Positives::All, &bootstrap);
        assert!(gap.difference < 0.0 && gap.interval.hi < 0.0, "{gap:?}");
    }
}
