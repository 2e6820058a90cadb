//! Leave-one-person-out folds: each (input, method, held-out participant) is one job,
//! run in parallel and cached on disk, so an interrupted experiment resumes.

use anyhow::{Context, Result};
use feedlab_dataset::Execution;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::evaluation::Outcome;
use feedlab_detector::method::{self, Fitted, Method, MethodSettings};
use feedlab_detector::threshold::ThresholdKind;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One fold's result for one method.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FoldResult {
    /// What the cache entry was computed from.
    pub key: String,
    /// Held-out participant.
    pub participant_id: u32,
    /// Wall time of fitting and scoring, s.
    pub duration_secs: f64,
    /// Test executions' outcomes, per method the job produced.
    pub outcomes: BTreeMap<Method, Vec<Outcome>>,
}

/// A unit of work: methods fitted together (the LSTM-VAE's two thresholds share one
/// model) on one input with one participant held out.
struct Job<'a> {
    input: &'a ChannelSet,
    pretrain: bool,
    methods: Vec<Method>,
    participant_id: u32,
}

impl Job<'_> {
    fn name(&self) -> String {
        let methods: Vec<&str> = self.methods.iter().map(|m| m.name()).collect();
        format!("{}-{}-p{}", self.input.label, methods.join("+"), self.participant_id)
    }
}

/// Groups methods into jobs: both LSTM-VAE variants come from one fit.
pub(crate) fn method_groups(methods: &[Method]) -> Vec<Vec<Method>> {
    let mut groups: Vec<Vec<Method>> = Vec::new();
    let vae: Vec<Method> = methods.iter().copied().filter(|m| matches!(m, Method::LstmVae | Method::LstmVaeFixed)).collect();
    for &m in methods {
        match m {
            Method::LstmVae | Method::LstmVaeFixed => {
                if !groups.iter().any(|g| g.contains(&m)) {
                    groups.push(vae.clone());
                }
            }
            other => groups.push(vec![other]),
        }
    }
    groups
}

fn outcomes(executions: &[Execution], margins: Vec<feedlab_detector::method::StepMargins>) -> Vec<Outcome> {
    executions
        .iter()
        .zip(margins)
        .map(|(e, m)| Outcome { participant_id: e.info.participant_id, anomaly_type: e.label.anomaly_type.clone(), onset_s: e.label.onset_s, margins: m })
        .collect()
}

fn run_job(job: &Job, train: &[Execution], test: &[Execution], pretrain: &[Execution], settings: &MethodSettings) -> Result<BTreeMap<Method, Vec<Outcome>>> {
    let pretrain = if job.pretrain { pretrain } else { &[] };
    let fitted = method::fit(job.methods[0], train, pretrain, job.input, settings)?;
    let mut out = BTreeMap::new();
    match &fitted {
        Fitted::LstmVae(detector, _) => {
            let scores = detector.score(test)?;
            for &m in &job.methods {
                let kind = if m == Method::LstmVae { ThresholdKind::StateBased } else { ThresholdKind::Fixed };
                out.insert(m, outcomes(test, scores.iter().map(|s| s.step_margins(kind)).collect()));
            }
        }
        Fitted::Baseline(_) => {
            out.insert(job.methods[0], outcomes(test, fitted.margins_of(test, job.input)?));
        }
    }
    Ok(out)
}

/// What a study runs on.
pub struct Study<'a> {
    /// Inputs (channel sets).
    pub inputs: &'a [ChannelSet],
    /// Labels of the inputs that pre-train.
    pub pretrain_inputs: &'a [String],
    /// Methods.
    pub methods: &'a [Method],
    /// The evaluated set (its participants are the folds).
    pub set: &'a [Execution],
    /// The pre-training set.
    pub pretrain: &'a [Execution],
    /// Method settings.
    pub settings: &'a MethodSettings,
    /// Identifies the dataset's content, for the cache.
    pub dataset_key: &'a str,
}

/// Pooled outcomes and summed fold wall time, s, per (input label, method).
pub type Pooled = BTreeMap<(String, Method), (Vec<Outcome>, f64)>;

/// Runs (or reads from `cache`) every fold of every method on every input.
pub fn run_all(study: &Study, cache: &Path, jobs: usize) -> Result<Pooled> {
    let Study { inputs, pretrain_inputs, methods, set, settings, .. } = *study;
    let mut participants: Vec<u32> = set.iter().map(|e| e.info.participant_id).collect();
    participants.sort_unstable();
    participants.dedup();
    if participants.len() < 2 {
        anyhow::bail!("leave-one-person-out needs at least 2 participants in the set, found {}", participants.len());
    }
    let settings_json = serde_json::to_string(settings).context("settings")?;
    let mut work = Vec::new();
    for input in inputs {
        for group in method_groups(methods) {
            for &p in &participants {
                work.push(Job { input, pretrain: pretrain_inputs.contains(&input.label), methods: group.clone(), participant_id: p });
            }
        }
    }
    let done = super::pool::run_all(&work, jobs, "folds", Job::name, |job, name| fold(job, name, study, &settings_json, cache))?;
    let mut pooled = Pooled::new();
    for (job, r) in work.iter().zip(done) {
        let share = r.duration_secs / r.outcomes.len().max(1) as f64;
        for (m, o) in r.outcomes {
            let entry = pooled.entry((job.input.label.clone(), m)).or_default();
            entry.0.extend(o);
            entry.1 += share;
        }
    }
    Ok(pooled)
}

fn fold(job: &Job, name: &str, study: &Study, settings_json: &str, cache: &Path) -> Result<FoldResult> {
    let Study { set, pretrain, settings, dataset_key, .. } = *study;
    let key = {
        let mut h = Sha256::new();
        for part in [name, settings_json, dataset_key, &serde_json::to_string(&job.input.names)?, &job.pretrain.to_string()] {
            h.update(part.as_bytes());
            h.update([0]);
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect::<String>()
    };
    let path: PathBuf = cache.join(format!("{name}.json"));
    if let Ok(text) = std::fs::read_to_string(&path)
        && let Ok(cached) = serde_json::from_str::<FoldResult>(&text)
        && cached.key == key
    {
        return Ok(cached);
    }
    let started = Instant::now();
    let (test, train): (Vec<Execution>, Vec<Execution>) = set.iter().cloned().partition(|e| e.info.participant_id == job.participant_id);
    let outcomes = run_job(job, &train, &test, pretrain, settings)?;
    let result = FoldResult { key, participant_id: job.participant_id, duration_secs: started.elapsed().as_secs_f64(), outcomes };
    std::fs::create_dir_all(cache).with_context(|| format!("creating {}", cache.display()))?;
    feedlab_dataset::atomic::write_file(&path, &serde_json::to_vec(&result)?)?;
    Ok(result)
}
