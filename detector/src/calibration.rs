//! Thresholds that keep their promise on a person the detector has never seen.
//!
//! A study chooses each method's constant c by cross-fitting: the training people of a
//! fold are split into groups, each group is scored by a model fitted without it, and c
//! is the `1 − target` point of those pooled out-of-person statistics. Calibrating on
//! held-out executions of the training people instead (what the LSTM-VAE does on its own)
//! never sees how much a new person shifts the margins, and flags more than promised.
//!
//! The realised rate is checked with exact binomial arithmetic: the Clopper–Pearson
//! interval of the rate, and the range of counts the target itself would give 95% of the
//! time. An optional adaptation re-centres c on a new person's first k normal executions.

use serde::{Deserialize, Serialize};

use crate::error::DetectorError;

/// How a study chooses c (`[evaluation.calibration]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrationConfig {
    /// Groups the training people of a fold are split into for cross-fitting: a number
    /// (at least 2; 2 by default) or one per person (`"people"`).
    pub groups: CrossFitGroups,
    /// The false-alarm rate c is chosen for, on normal executions of new people.
    pub target_false_alarm_rate: f64,
    /// Numbers k of a new person's normal executions after which c is re-centred on
    /// that person, reported beside the unadapted k = 0.
    pub adapt: Vec<usize>,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig { groups: CrossFitGroups::Count(2), target_false_alarm_rate: 0.05, adapt: vec![0, 1, 3, 5] }
    }
}

impl CalibrationConfig {
    /// Checks every value once.
    pub fn check(&self) -> Result<(), DetectorError> {
        if let CrossFitGroups::Count(n) = self.groups
            && n < 2
        {
            return Err(DetectorError::param(
                "evaluation.calibration.groups",
                format!(
                    "must be at least 2 (each group is scored by a model fitted on the others) or \"people\" (one group per person), got {n}"
                ),
            ));
        }
        let rate = self.target_false_alarm_rate;
        if !(rate > 0.0 && rate < 1.0) {
            return Err(DetectorError::param("evaluation.calibration.target_false_alarm_rate", format!("must be in (0, 1), got {rate}")));
        }
        if self.adapt.first() != Some(&0) || self.adapt.windows(2).any(|w| w[0] >= w[1]) {
            return Err(DetectorError::param(
                "evaluation.calibration.adapt",
                format!("must start at 0 and increase, got {:?}", self.adapt),
            ));
        }
        Ok(())
    }
}

/// How a fold's training people are grouped for cross-fitting. Each group costs one fit
/// per fold (a study shares a fit between the folds whose left-out people coincide:
/// with one person per group each fit serves two folds). More groups fit each cross-fit
/// on more people, closer to the final model, so c is less conservative.
///
/// # Examples
/// ```
/// use feedlab_detector::calibration::CrossFitGroups;
/// let each: CrossFitGroups = serde_json::from_str("\"people\"").unwrap();
/// assert_eq!((each.for_people(7), CrossFitGroups::Count(2).for_people(7)), (7, 2));
/// assert!(serde_json::from_str::<CrossFitGroups>("\"half\"").is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "GroupsText", into = "GroupsText")]
pub enum CrossFitGroups {
    /// One group per training person: each cross-fit learns from every training person
    /// but one (`"people"`).
    EachPerson,
    /// This many groups, dealt in turn over the sorted ids.
    Count(usize),
}

impl CrossFitGroups {
    /// The number of groups for `people` training people.
    pub fn for_people(self, people: usize) -> usize {
        match self {
            CrossFitGroups::EachPerson => people,
            CrossFitGroups::Count(n) => n.min(people),
        }
    }
}

/// `groups` as written: a number or `"people"`.
#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum GroupsText {
    Count(usize),
    Word(String),
}

impl TryFrom<GroupsText> for CrossFitGroups {
    type Error = String;
    fn try_from(text: GroupsText) -> Result<Self, String> {
        match text {
            GroupsText::Count(n) => Ok(CrossFitGroups::Count(n)),
            GroupsText::Word(w) if w == "people" => Ok(CrossFitGroups::EachPerson),
            GroupsText::Word(w) => Err(format!("groups must be a number of groups or \"people\" (one group per person), got \"{w}\"")),
        }
    }
}

impl From<CrossFitGroups> for GroupsText {
    fn from(g: CrossFitGroups) -> Self {
        match g {
            CrossFitGroups::EachPerson => GroupsText::Word("people".into()),
            CrossFitGroups::Count(n) => GroupsText::Count(n),
        }
    }
}

/// Splits `people` (sorted, deduplicated) into `groups` groups, dealt in turn: the same
/// people give the same groups on every machine. Fewer groups when there are fewer people.
///
/// # Examples
/// ```
/// use feedlab_detector::calibration::person_groups;
/// assert_eq!(person_groups(&[1, 2, 3, 5, 8], 2), vec![vec![1, 3, 8], vec![2, 5]]);
/// assert_eq!(person_groups(&[4], 3), vec![vec![4]]);
/// ```
pub fn person_groups(people: &[u32], groups: usize) -> Vec<Vec<u32>> {
    let n = groups.min(people.len()).max(1);
    let mut out = vec![Vec::new(); n];
    for (i, &p) in people.iter().enumerate() {
        out[i % n].push(p);
    }
    out.retain(|g| !g.is_empty());
    out
}

/// The median of `values` (NaN and infinite values left out); `None` when none is left.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 { v[m] } else { 0.5 * (v[m - 1] + v[m]) })
}

/// c re-centred on a new person: shifted by how far the median statistic of the person's
/// first normal executions lies from the median of the calibration pool. A person whose
/// margins sit higher than the pool's gets a higher c, so the same share of their
/// executions is flagged. With no execution (or no finite statistic) c is unchanged.
///
/// # Examples
/// ```
/// use feedlab_detector::calibration::adapted_c;
/// assert_eq!(adapted_c(2.0, 1.0, &[]), 2.0);
/// assert_eq!(adapted_c(2.0, 1.0, &[1.5, 3.0, 2.0]), 3.0);
/// ```
pub fn adapted_c(c: f64, pool_median: f64, first: &[f64]) -> f64 {
    match median(first) {
        Some(m) => c + (m - pool_median),
        None => c,
    }
}

/// P(X ≤ k) for X ~ Binomial(n, p), summed in log space (exact to float rounding).
pub fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
    if k >= n {
        return 1.0;
    }
    if p <= 0.0 {
        return 1.0;
    }
    if p >= 1.0 {
        return 0.0;
    }
    let (lp, lq) = (p.ln(), (-p).ln_1p());
    // log C(n, i) built up term by term: C(n, i+1) = C(n, i)·(n−i)/(i+1).
    let mut log_choose = 0.0;
    let mut sum = 0.0;
    for i in 0..=k {
        if i > 0 {
            log_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        sum += (log_choose + i as f64 * lp + (n - i) as f64 * lq).exp();
    }
    sum.min(1.0)
}

/// The exact (Clopper–Pearson) interval of a rate seen as `k` of `n`, at `confidence`.
///
/// # Examples
/// ```
/// use feedlab_detector::calibration::clopper_pearson;
/// let (lo, hi) = clopper_pearson(0, 10, 0.95);
/// assert_eq!(lo, 0.0);
/// assert!((hi - 0.3085).abs() < 1e-3);
/// ```
pub fn clopper_pearson(k: usize, n: usize, confidence: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let tail = (1.0 - confidence) / 2.0;
    // The CDF falls as p rises: bisect for the p where it crosses the tail.
    let solve = |f: &dyn Fn(f64) -> f64| {
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    // Lower: P(X ≥ k | p) = tail, i.e. 1 − P(X ≤ k−1) = tail.
    let lo = if k == 0 { 0.0 } else { solve(&|p| tail - (1.0 - binomial_cdf(k - 1, n, p))) };
    // Upper: P(X ≤ k | p) = tail.
    let hi = if k >= n { 1.0 } else { solve(&|p| binomial_cdf(k, n, p) - tail) };
    (lo, hi)
}

/// The counts of false alarms among `n` normal executions a detector keeping its promise
/// `rate` gives with probability at least `confidence`: (lo, hi) with P(X < lo) and
/// P(X > hi) each at most (1 − confidence)/2, as rates k/n.
///
/// # Examples
/// ```
/// use feedlab_detector::calibration::target_interval;
/// let (lo, hi) = target_interval(200, 0.05, 0.95);
/// assert!(lo > 0.01 && lo < 0.05 && hi > 0.05 && hi < 0.09);
/// ```
pub fn target_interval(n: usize, rate: f64, confidence: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let tail = (1.0 - confidence) / 2.0;
    // Smallest lo with P(X ≤ lo − 1) ≤ tail, smallest hi with P(X > hi) ≤ tail.
    let lo = (0..=n).take_while(|&k| k == 0 || binomial_cdf(k - 1, n, rate) <= tail).last().unwrap_or(0);
    let hi = (0..=n).find(|&k| 1.0 - binomial_cdf(k, n, rate) <= tail).unwrap_or(n);
    (lo as f64 / n as f64, hi as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_binomial_cdf_matches_a_direct_sum() {
        // n = 5, p = 0.3: P(X ≤ 2) = 0.16807 + 0.36015 + 0.3087 = 0.83692.
        assert!((binomial_cdf(2, 5, 0.3) - 0.83692).abs() < 1e-9);
        assert_eq!(binomial_cdf(5, 5, 0.3), 1.0);
    }

    #[test]
    fn clopper_pearson_contains_the_rate_and_matches_a_published_value() {
        // 5 of 100 at 95%: (0.01643, 0.11284) (e.g. R's binom.test).
        let (lo, hi) = clopper_pearson(5, 100, 0.95);
        assert!((lo - 0.01643).abs() < 1e-4 && (hi - 0.11284).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = clopper_pearson(10, 10, 0.95);
        assert!((lo - 0.69150).abs() < 1e-4 && hi == 1.0, "{lo} {hi}");
    }

    #[test]
    fn the_target_interval_holds_95_percent_of_a_calibrated_detectors_counts() {
        let (n, rate) = (192, 0.05);
        let (lo, hi) = target_interval(n, rate, 0.95);
        let (klo, khi) = ((lo * n as f64).round() as usize, (hi * n as f64).round() as usize);
        let inside = binomial_cdf(khi, n, rate) - if klo == 0 { 0.0 } else { binomial_cdf(klo - 1, n, rate) };
        assert!(inside >= 0.95, "{klo}..={khi} holds {inside}");
        // And it is the tightest such range on each side.
        assert!(binomial_cdf(khi - 1, n, rate) < 0.975);
        assert!(binomial_cdf(klo, n, rate) > 0.025);
    }

    #[test]
    fn person_groups_cover_every_person_once() {
        let people: Vec<u32> = (0..7).collect();
        let groups = person_groups(&people, 3);
        let mut all: Vec<u32> = groups.concat();
        all.sort_unstable();
        assert_eq!(all, people);
        assert_eq!(groups.iter().map(Vec::len).collect::<Vec<_>>(), vec![3, 2, 2]);
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        for bad in [
            CalibrationConfig { groups: CrossFitGroups::Count(1), ..Default::default() },
            CalibrationConfig { target_false_alarm_rate: 0.0, ..Default::default() },
            CalibrationConfig { adapt: vec![1, 3], ..Default::default() },
            CalibrationConfig { adapt: vec![0, 3, 3], ..Default::default() },
        ] {
            let err = bad.check().expect_err("refused").to_string();
            assert!(err.contains("evaluation.calibration."), "{err}");
        }
        assert!(CalibrationConfig::default().check().is_ok());
    }
}
