//! Leave-one-person-out folds: each (input, method, held-out participant) is one job,
//! run in parallel and cached on disk, so an interrupted experiment resumes.

use anyhow::{Context, Result};
use feedlab_dataset::Execution;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::evaluation::Outcome;
use feedlab_detector::method::{self, Fitted, Method, MethodSettings};
use feedlab_detector::threshold::ThresholdKind;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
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
fn method_groups(methods: &[Method]) -> Vec<Vec<Method>> {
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
    let bar = ProgressBar::new(work.len() as u64).with_style(
        ProgressStyle::with_template("{spinner} folds [{bar:30}] {pos}/{len}, {elapsed} elapsed, ETA {eta}: {msg}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, FoldResult)>> = Mutex::new(Vec::new());
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let running: Mutex<BTreeMap<usize, String>> = Mutex::new(BTreeMap::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1).min(work.len()) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= work.len() || failure.lock().map(|f| f.is_some()).unwrap_or(true) {
                    break;
                }
                let job = &work[i];
                let name = job.name();
                if let Ok(mut r) = running.lock() {
                    r.insert(i, name.clone());
                    bar.set_message(r.values().cloned().collect::<Vec<_>>().join(", "));
                }
                let result = fold(job, &name, study, &settings_json, cache);
                if let Ok(mut r) = running.lock() {
                    r.remove(&i);
                    bar.set_message(r.values().cloned().collect::<Vec<_>>().join(", "));
                }
                match result {
                    Ok(r) => {
                        if let Ok(mut all) = results.lock() {
                            all.push((i, r));
                        }
                        bar.inc(1);
                    }
                    Err(e) => {
                        if let Ok(mut f) = failure.lock() {
                            *f = Some(e.context(format!("fold {name}")));
                        }
                    }
                }
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let mut done = results.into_inner().map_err(|_| anyhow::anyhow!("a fold thread panicked"))?;
    done.sort_by_key(|(i, _)| *i);
    let mut pooled = Pooled::new();
    for (i, r) in done {
        let job = &work[i];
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
