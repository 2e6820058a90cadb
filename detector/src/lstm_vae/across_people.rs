//! c chosen across people for a deployed checkpoint: the same cross-fitting a study
//! does in each fold, so that `detect` keeps the false-alarm promise on a new person.

use serde::{Deserialize, Serialize};

use super::detector::LstmVaeDetector;
use super::training::EpochReport;
use crate::calibration::{median, person_groups};
use crate::channels::RawWindow;
use crate::error::DetectorError;
use crate::threshold::{ThresholdKind, c_for_false_alarm_rate};
use crate::window_source::WindowSource;

/// How the checkpoint's c was chosen across people, and what it replaced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AcrossPeople {
    /// Groups of training people, each scored by a model fitted without it.
    pub groups: usize,
    /// Training people.
    pub people: usize,
    /// Median statistic of the pooled out-of-group executions, state-based threshold
    /// (what an adaptation to a new person re-centres against).
    pub pool_median_state_based: f64,
    /// The same, fixed threshold.
    pub pool_median_fixed: f64,
    /// The c chosen on held-out executions of the training people themselves (state-based,
    /// fixed): what a new person would have been held to without cross-fitting.
    pub within: (f64, f64),
}

impl AcrossPeople {
    /// The pool median of threshold `kind`.
    pub fn pool_median(&self, kind: ThresholdKind) -> f64 {
        match kind {
            ThresholdKind::StateBased => self.pool_median_state_based,
            ThresholdKind::Fixed => self.pool_median_fixed,
        }
    }
}

impl LstmVaeDetector {
    /// Re-chooses c across people: the training people (`people[i]` fed `train[i]`) are
    /// split into `groups` groups, each group's windows are scored by a detector fitted
    /// (with the same settings and pre-training) without it, and c is chosen on the
    /// pooled statistics. Costs one fit per group. Refused with fewer than 2 people.
    pub fn calibrate_across_people(
        &mut self,
        train: &[RawWindow],
        people: &[u32],
        pretrain: &dyn WindowSource,
        groups: usize,
        on_epoch: &mut dyn FnMut(&EpochReport),
    ) -> Result<(), DetectorError> {
        if people.len() != train.len() {
            return Err(DetectorError::param("people", format!("{} participant ids for {} training windows", people.len(), train.len())));
        }
        let mut ids: Vec<u32> = people.to_vec();
        ids.sort_unstable();
        ids.dedup();
        if ids.len() < 2 {
            return Err(DetectorError::NotEnoughData(format!(
                "choosing c across people needs at least 2 training participants, found {}",
                ids.len()
            )));
        }
        let min_steps = self.config.threshold.min_alarm_steps;
        let mut pools: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        let split = person_groups(&ids, groups);
        for group in &split {
            let (inside, outside): (Vec<usize>, Vec<usize>) = (0..train.len()).partition(|&i| group.contains(&people[i]));
            let pick = |idx: &[usize]| -> Vec<RawWindow> { idx.iter().map(|&i| train[i].clone()).collect() };
            let model = LstmVaeDetector::fit_windows(&pick(&outside), pretrain, self.channels(), (*self.config).clone(), on_epoch)?;
            for s in model.score_windows(&pick(&inside))? {
                pools[0].push(s.statistic(ThresholdKind::StateBased, min_steps, None));
                pools[1].push(s.statistic(ThresholdKind::Fixed, min_steps, None));
            }
        }
        let rate = self.calibration.target_false_alarm_rate;
        self.set_c_across_people([&pools[0], &pools[1]], rate, split.len(), ids.len());
        Ok(())
    }

    /// Sets c of both thresholds (state-based, fixed) from the pooled statistics of
    /// normal executions, each scored by a model fitted without its group of people
    /// (`groups` groups of `people` people), for false-alarm rate `rate`; the within-people
    /// c it replaces is kept beside it. What `feedlab train` and a study's fold both do.
    pub fn set_c_across_people(&mut self, pools: [&[f64]; 2], rate: f64, groups: usize, people: usize) {
        let within = (self.calibration.c_state_based, self.calibration.c_fixed);
        self.calibration.c_state_based = c_for_false_alarm_rate(pools[0], rate);
        self.calibration.c_fixed = c_for_false_alarm_rate(pools[1], rate);
        self.calibration.executions = pools[0].len();
        self.calibration.target_false_alarm_rate = rate;
        self.calibration.across_people = Some(AcrossPeople {
            groups,
            people,
            pool_median_state_based: median(pools[0]).unwrap_or(0.0),
            pool_median_fixed: median(pools[1]).unwrap_or(0.0),
            within,
        });
    }
}
