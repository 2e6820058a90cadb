//! The cross-fits that choose each fold's c, fitted once and shared between folds.
//!
//! Fold `f`'s cross-fit for its group `G` learns from every person but `f` and `G`. The
//! model is fixed by that set of left-out people alone, so a fold `g` in `G` whose group
//! is the rest of the set needs the very same model. With one person per group that is
//! always so: each model serves two folds, which halves the cross-fitting (with 2 groups
//! it happens for some sets). A cross-fit therefore fits once per left-out set and
//! scores the normal executions of everyone it left out; a fold pools those of its
//! group only, never its own held-out person's. Entries are cached on disk in the folds'
//! `cross-fits/`, under a key of the settings, data and build, and computed in parallel
//! before the folds that read them.

use anyhow::{Context, Result};
use feedlab_dataset::Execution;
use feedlab_dataset::selection::Selection;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::method::{self, Method};
use feedlab_detector::threshold::alarm_statistic;
use feedlab_detector::window_source::NormalWindows;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::folds::{Study, margins_per_method};

/// One model to fit: `methods` (fitted together) on `input` without the people `left_out`.
#[derive(Debug, Clone)]
pub(crate) struct CrossFitJob<'a> {
    pub input: &'a ChannelSet,
    pub pretrain: bool,
    pub methods: Vec<Method>,
    /// Sorted participant ids the model never sees.
    pub left_out: Vec<u32>,
}

impl CrossFitJob<'_> {
    /// The job's name, for the progress bar and messages.
    pub fn name(&self) -> String {
        let methods: Vec<&str> = self.methods.iter().map(|m| m.name()).collect();
        let people: Vec<String> = self.left_out.iter().map(u32::to_string).collect();
        format!("{}-{}-without-{}", self.input.label, methods.join("+"), people.join(","))
    }

    /// The methods whose statistics are pooled: both LSTM-VAE thresholds come from one
    /// scoring, whichever the study reports, so a fold's checkpoint carries both.
    fn pooled_methods(&self) -> Vec<Method> {
        if self.methods.iter().any(|m| matches!(m, Method::LstmVae | Method::LstmVaeFixed)) {
            vec![Method::LstmVae, Method::LstmVaeFixed]
        } else {
            self.methods.clone()
        }
    }

    /// What the cached entry depends on: the model's data, settings and build, and how
    /// statistics are counted.
    fn key(&self, study: &Study, settings_json: &str, code: &str) -> Result<String> {
        let left_out = serde_json::to_string(&self.left_out)?;
        let min_steps = study.calibrating.min_alarm_steps.to_string();
        Ok(super::code::cache_key(&[
            &self.name(),
            &left_out,
            settings_json,
            study.dataset_key,
            &serde_json::to_string(&self.input.names)?,
            &self.pretrain.to_string(),
            &min_steps,
            code,
        ]))
    }
}

/// One left-out person's normal execution, scored by a model that never saw them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct LeftOutStatistic {
    pub participant_id: u32,
    pub statistic: f64,
}

/// A fitted cross-fit's statistics, per pooled method, in the set's order.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct CrossFitResult {
    key: String,
    /// Wall time of the fit and scoring, s.
    pub duration_secs: f64,
    pub statistics: BTreeMap<Method, Vec<LeftOutStatistic>>,
}

impl CrossFitResult {
    /// The statistics of method `m` for the people of `group` only.
    pub fn of_group(&self, m: Method, group: &[u32]) -> impl Iterator<Item = f64> + '_ {
        let group: BTreeSet<u32> = group.iter().copied().collect();
        self.statistics.get(&m).into_iter().flatten().filter(move |s| group.contains(&s.participant_id)).map(|s| s.statistic)
    }
}

/// The cached entries of a study, read or computed.
pub(crate) struct CrossFitStore<'s, 'a> {
    study: &'s Study<'a>,
    settings_json: &'s str,
    code: &'s str,
    dir: PathBuf,
}

impl<'s, 'a> CrossFitStore<'s, 'a> {
    /// The store of a study whose folds are cached in `folds_cache`: its `cross-fits/`.
    pub fn new(study: &'s Study<'a>, settings_json: &'s str, code: &'s str, folds_cache: &Path) -> Self {
        CrossFitStore { study, settings_json, code, dir: folds_cache.join("cross-fits") }
    }

    fn path(&self, job: &CrossFitJob, key: &str) -> PathBuf {
        // The key, not the people, names the file: a list of left-out ids can be long.
        self.dir.join(format!("crossfit-{}-{}.json", job.input.label, &key[..16]))
    }

    /// Whether `job`'s entry is cached for this build.
    pub fn has(&self, job: &CrossFitJob) -> Result<bool> {
        let key = job.key(self.study, self.settings_json, self.code)?;
        Ok(self.read(job, &key).is_some())
    }

    fn read(&self, job: &CrossFitJob, key: &str) -> Option<CrossFitResult> {
        let text = std::fs::read_to_string(self.path(job, key)).ok()?;
        serde_json::from_str::<CrossFitResult>(&text).ok().filter(|r| r.key == key)
    }

    /// `job`'s statistics: the cached entry, or a fit, scored and cached.
    pub fn get(&self, job: &CrossFitJob) -> Result<CrossFitResult> {
        let key = job.key(self.study, self.settings_json, self.code)?;
        if let Some(cached) = self.read(job, &key) {
            return Ok(cached);
        }
        let started = Instant::now();
        let statistics =
            fit_and_score(job, self.study).with_context(|| format!("cross-fitting c: fitting without participants {:?}", job.left_out))?;
        let result = CrossFitResult { key, duration_secs: started.elapsed().as_secs_f64(), statistics };
        std::fs::create_dir_all(&self.dir).with_context(|| format!("creating {}", self.dir.display()))?;
        feedlab_dataset::atomic::write_file(&self.path(job, &result.key), &serde_json::to_vec(&result)?)?;
        Ok(result)
    }
}

/// Fits `job`'s methods on the study's set without the left-out people (and pre-trains
/// without them), and scores each left-out person's normal executions.
fn fit_and_score(job: &CrossFitJob, study: &Study) -> Result<BTreeMap<Method, Vec<LeftOutStatistic>>> {
    let left_out = |e: &Execution| job.left_out.binary_search(&e.info.participant_id).is_ok();
    let train: Vec<Execution> = study.set.iter().filter(|e| !left_out(e)).cloned().collect();
    let scored: Vec<Execution> = study.set.iter().filter(|e| left_out(e) && !e.label.is_anomalous()).cloned().collect();
    let pretrain =
        if job.pretrain { study.pretrain.filter(|m| job.left_out.binary_search(&m.participant_id).is_err()) } else { Selection::empty() };
    let model =
        method::fit(job.methods[0], &train, &NormalWindows { executions: &pretrain, channels: job.input }, job.input, study.settings)?;
    let mut out = BTreeMap::new();
    for (m, margins) in margins_per_method(&model, &job.pooled_methods(), &scored, job.input)? {
        let stats = scored.iter().zip(&margins).map(|(e, s)| LeftOutStatistic {
            participant_id: e.info.participant_id,
            statistic: alarm_statistic(&s.margin, study.calibrating.min_alarm_steps),
        });
        out.insert(m, stats.collect());
    }
    Ok(out)
}
