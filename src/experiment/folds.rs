//! Leave-one-person-out folds: each (input, method, held-out participant) is one job,
//! run in parallel and cached on disk, so an interrupted experiment resumes. A fold
//! never sees its held-out participant in any data it learns from ([`Fold`]), and a
//! cached fold is served only to the build that computed it ([`super::code`]).

use super::cross_fits::{CrossFitJob, CrossFitStore};
use super::results::MethodId;
use anyhow::{Context, Result};
use feedlab_dataset::Execution;
use feedlab_dataset::external_scores::Expected;
use feedlab_dataset::folds_file::{FoldRow, Role};
use feedlab_dataset::selection::Selection;
use feedlab_dataset::shards::Shard;
use feedlab_detector::calibration::CrossFitGroups;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::evaluation::{CalibratedC, Outcome};
use feedlab_detector::method::{self, Fitted, Method, MethodSettings, StepMargins};
use feedlab_detector::threshold::ThresholdKind;
use feedlab_detector::window_source::NormalWindows;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// One fold's result for one method.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FoldResult {
    /// What the cache entry was computed from (settings, data, code).
    pub key: String,
    /// The build that computed it.
    #[serde(default)]
    pub code: String,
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

/// The outcomes of `executions` with their `margins` (same order).
pub(crate) fn outcomes<'e>(
    executions: impl IntoIterator<Item = &'e Execution>,
    margins: Vec<feedlab_detector::method::StepMargins>,
) -> Vec<Outcome> {
    executions
        .into_iter()
        .zip(margins)
        .map(|(e, m)| Outcome {
            participant_id: e.info.participant_id,
            anomaly_type: e.label.anomaly_type.clone(),
            onset_s: e.label.onset_s,
            margins: m,
            calibrated: None,
            within: None,
        })
        .collect()
}

/// The executions one fold learns from and tests on. Built only by [`Fold::new`], which
/// removes the held-out participant from everything the methods fit on.
pub struct Fold {
    train: Vec<Execution>,
    test: Vec<Execution>,
    /// Read part by part when a method pre-trains (it can be far larger than memory).
    pretrain: Selection,
}

impl Fold {
    /// The fold holding out `participant_id` of `set`, tested on that participant's
    /// executions in `tested` (`set` itself, or another robot's executions of the same
    /// people), pre-training on `pretrain` (empty for methods that do not pre-train)
    /// without that participant. Refused when nothing of the pre-training set would be
    /// left, or when `tested` has nothing of the participant.
    pub fn new(set: &[Execution], tested: &[Execution], pretrain: &Selection, participant_id: u32, pretrain_set: &str) -> Result<Fold> {
        let pretrain = Fold::checked_pretrain(tested, pretrain, participant_id, pretrain_set)?;
        let train: Vec<Execution> = training_executions(set, participant_id).cloned().collect();
        let test: Vec<Execution> = tested.iter().filter(|e| e.info.participant_id == participant_id).cloned().collect();
        Ok(Fold { train, test, pretrain })
    }

    /// [`Fold::new`]'s refusals, without copying any execution: the pre-training set the
    /// fold keeps, or why the fold cannot be built.
    fn checked_pretrain(tested: &[Execution], pretrain: &Selection, participant_id: u32, pretrain_set: &str) -> Result<Selection> {
        if !tested.iter().any(|e| e.info.participant_id == participant_id) {
            anyhow::bail!("participant {participant_id} has no executions in the set the study tests on");
        }
        let kept = pretrain.filter(|m| m.participant_id != participant_id);
        if kept.is_empty() && !pretrain.is_empty() {
            anyhow::bail!(
                "the pre-training set `{pretrain_set}` holds only participant {participant_id}, who is held out in this fold: give it other participants"
            );
        }
        Ok(kept)
    }

    /// The executions methods fit on.
    pub fn train(&self) -> &[Execution] {
        &self.train
    }

    /// The executions of the held-out participant.
    pub fn test(&self) -> &[Execution] {
        &self.test
    }

    /// The pre-training executions, without the held-out participant.
    pub fn pretrain(&self) -> &Selection {
        &self.pretrain
    }

    /// The groups of the fold's training people its cross-fits score, without the
    /// executions: [`Fold::cross_fits`]'s `people`, in the same order.
    pub fn cross_fit_groups(&self, groups: CrossFitGroups) -> Vec<Vec<u32>> {
        cross_fit_groups_of(&self.train, groups)
    }

    /// The fold's cross-fits, one per group of its training people (`groups` groups,
    /// dealt in turn over the sorted ids): each learns from the fold's training and
    /// pre-training executions without its group, and is scored on the group's normal
    /// executions. Built from the fold, so the held-out participant is in none of them.
    pub fn cross_fits(&self, groups: CrossFitGroups) -> Vec<CrossFit> {
        self.cross_fit_groups(groups)
            .into_iter()
            .map(|group| {
                let outside = |e: &&Execution| !group.contains(&e.info.participant_id);
                let train = self.train.iter().filter(outside).cloned().collect();
                let calibration =
                    self.train.iter().filter(|e| group.contains(&e.info.participant_id) && !e.label.is_anomalous()).cloned().collect();
                let pretrain = self.pretrain.filter(|m| !group.contains(&m.participant_id));
                CrossFit { train, pretrain, calibration }
            })
            .collect()
    }
}

/// The executions of `set` that the fold holding out `participant_id` learns from.
fn training_executions(set: &[Execution], participant_id: u32) -> impl Iterator<Item = &Execution> {
    set.iter().filter(move |e| e.info.participant_id != participant_id)
}

/// The people of `train` in `groups` groups, dealt in turn over the sorted ids.
fn cross_fit_groups_of<'e>(train: impl IntoIterator<Item = &'e Execution>, groups: CrossFitGroups) -> Vec<Vec<u32>> {
    let mut people: Vec<u32> = train.into_iter().map(|e| e.info.participant_id).collect();
    people.sort_unstable();
    people.dedup();
    feedlab_detector::calibration::person_groups(&people, groups.for_people(people.len()))
}

/// One group of a fold's training people (its ids: [`Fold::cross_fit_groups`]) scored by
/// a model fitted without them: what c is chosen on, so that it reflects a person the
/// model never saw.
pub struct CrossFit {
    /// What the model learns from: the fold's training executions without the group.
    pub train: Vec<Execution>,
    /// The fold's pre-training executions without the group.
    pub pretrain: Selection,
    /// The group's normal executions, scored for c.
    pub calibration: Vec<Execution>,
}

/// The threshold kind of an LSTM-VAE method.
fn kind_of(m: Method) -> ThresholdKind {
    if m == Method::LstmVae { ThresholdKind::StateBased } else { ThresholdKind::Fixed }
}

/// The margins of `executions` under `fitted`, for each of the job's `methods` (both
/// LSTM-VAE thresholds come from one scoring).
pub(crate) fn margins_per_method(
    fitted: &Fitted,
    methods: &[Method],
    executions: &[Execution],
    input: &ChannelSet,
) -> Result<Vec<(Method, Vec<StepMargins>)>> {
    Ok(match fitted {
        Fitted::LstmVae(detector, _) => {
            let scores = detector.score(executions)?;
            methods.iter().map(|&m| (m, scores.iter().map(|s| s.step_margins(kind_of(m))).collect())).collect()
        }
        Fitted::Baseline(_) => vec![(methods[0], fitted.margins_of(executions, input)?)],
    })
}

/// How the study chooses c: cross-fitting over `groups` groups, for a target rate, on
/// the protocol's execution statistic.
pub struct Calibrating {
    /// Groups of training people per fold.
    pub groups: CrossFitGroups,
    /// The false-alarm rate aimed at.
    pub target_false_alarm_rate: f64,
    /// Over-threshold steps that flag an execution.
    pub min_alarm_steps: usize,
}

/// The cross-fits fold `job` chooses c on, one per group of its training people
/// (`groups`, as [`Fold::cross_fit_groups`] gives them and the folds file lists them),
/// each with the group.
fn cross_fit_jobs<'a>(job: &Job<'a>, groups: Vec<Vec<u32>>) -> Vec<(Vec<u32>, CrossFitJob<'a>)> {
    groups
        .into_iter()
        .map(|group| {
            let mut left_out = group.clone();
            left_out.push(job.participant_id);
            left_out.sort_unstable();
            (group, CrossFitJob { input: job.input, pretrain: job.pretrain, methods: job.methods.clone(), left_out })
        })
        .collect()
}

/// Each method's pooled out-of-group statistics of the fold's cross-fits, and the fold's
/// share of their wall time, s (a cross-fit `users` folds read is split between them).
fn cross_fitted_pools(job: &Job, fold: &Fold, run: &Run) -> Result<(BTreeMap<Method, Vec<f64>>, f64)> {
    let mut pools: BTreeMap<Method, Vec<f64>> = BTreeMap::new();
    let mut duration_secs = 0.0;
    for (group, cf) in cross_fit_jobs(job, fold.cross_fit_groups(run.study.calibrating.groups)) {
        let fitted = run.cross_fits.get(&cf)?;
        duration_secs += fitted.duration_secs / run.users.get(&cf.name()).copied().unwrap_or(1).max(1) as f64;
        for &m in fitted.statistics.keys() {
            pools.entry(m).or_default().extend(fitted.of_group(m, &group));
        }
    }
    if let Some((m, _)) = pools.iter().find(|(_, p)| p.is_empty()) {
        anyhow::bail!("cross-fitting c for {}: the training people have no normal executions to choose c on", m.name());
    }
    Ok((pools, duration_secs))
}

/// Fits and scores one job's fold; an LSTM-VAE's fold model is saved at `model_dir` with
/// the cross-fitted c, so that `feedlab detect --model` runs what the study measured.
fn run_job(job: &Job, fold: &Fold, run: &Run, model_dir: &Path) -> Result<(BTreeMap<Method, Vec<Outcome>>, f64)> {
    let (settings, calibrating) = (run.study.settings, run.study.calibrating);
    let test = fold.test();
    let mut fitted = method::fit(
        job.methods[0],
        fold.train(),
        &NormalWindows { executions: fold.pretrain(), channels: job.input },
        job.input,
        settings,
    )?;
    let (pools, cross_fit_secs) = cross_fitted_pools(job, fold, run)?;
    let within_c = match &fitted {
        Fitted::LstmVae(detector, _) => Some(detector.calibration.clone()),
        Fitted::Baseline(_) => None,
    };
    if let (Fitted::LstmVae(detector, _), Some(state), Some(fixed)) =
        (&mut fitted, pools.get(&Method::LstmVae), pools.get(&Method::LstmVaeFixed))
    {
        let people: Vec<u32> =
            fold.train().iter().map(|e| e.info.participant_id).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
        let groups = calibrating.groups.for_people(people.len());
        detector.set_c_across_people([state, fixed], calibrating.target_false_alarm_rate, groups, people.len());
        detector.save(model_dir, true).with_context(|| format!("saving the fold's model to {}", model_dir.display()))?;
    }
    let mut out = BTreeMap::new();
    for (m, margins) in margins_per_method(&fitted, &job.methods, test, job.input)? {
        let calibrated = pools.get(&m).map(|pool| CalibratedC::from_pool(pool, calibrating.target_false_alarm_rate));
        let within = within_c.as_ref().map(|own| CalibratedC {
            pool_executions: own.executions,
            ..CalibratedC::given(own.c(kind_of(m)), own.target_false_alarm_rate)
        });
        let mut o = outcomes(test, margins);
        o.iter_mut().for_each(|o| (o.calibrated, o.within) = (calibrated, within));
        out.insert(m, o);
    }
    Ok((out, cross_fit_secs))
}

/// What a study runs on.
pub struct Study<'a> {
    /// Inputs (channel sets).
    pub inputs: &'a [ChannelSet],
    /// Labels of the inputs that pre-train.
    pub pretrain_inputs: &'a [String],
    /// Methods.
    pub methods: &'a [Method],
    /// The evaluated set (its participants are the folds; methods fit on it).
    pub set: &'a [Execution],
    /// What each fold's held-out participant is tested on: `set`, or another robot's
    /// executions of the same people (a cross-robot study).
    pub tested: &'a [Execution],
    /// The pre-training set.
    pub pretrain: &'a Selection,
    /// Its name, for messages.
    pub pretrain_set: &'a str,
    /// Method settings.
    pub settings: &'a MethodSettings,
    /// Identifies the dataset's content, for the cache.
    pub dataset_key: &'a str,
    /// How c is chosen across people.
    pub calibrating: &'a Calibrating,
}

/// Pooled outcomes and summed fold wall time, s, per (input label, method).
pub type Pooled = BTreeMap<(String, MethodId), (Vec<Outcome>, f64)>;

/// The participants of `set` in fold order (fold `i` holds out the `i`-th); at least 2.
pub fn participants(set: &[Execution]) -> Result<Vec<u32>> {
    let mut participants: Vec<u32> = set.iter().map(|e| e.info.participant_id).collect();
    participants.sort_unstable();
    participants.dedup();
    if participants.len() < 2 {
        anyhow::bail!("leave-one-person-out needs at least 2 participants in the set, found {}", participants.len());
    }
    Ok(participants)
}

/// One fold as the folds file lists it: a fold of the study, or one of its cross-fits.
pub struct ListedFold<'a> {
    /// Its number in the folds file.
    pub id: u32,
    /// The participant the study fold holds out (a cross-fit's: that of the fold it
    /// calibrates, whom it never sees either).
    pub held_out_participant: u32,
    /// For a cross-fit, the study fold whose c it chooses.
    pub calibrates: Option<u32>,
    /// What it fits on (every execution; the folds file lists the normal ones).
    pub train: &'a [Execution],
    /// What it pre-trains on.
    pub pretrain: &'a Selection,
    /// What it scores: the held-out participant's executions, or the group's normal ones.
    pub test: &'a [Execution],
}

/// Calls `visit` with every fold the folds file lists: each study fold (ids 0 to P − 1, in
/// participant order), followed by its cross-fits over `groups` groups
/// ([`Fold::cross_fits`]), numbered on from P in that order. Each study fold is built
/// once and lent to `visit` with its cross-fits. The folds file and the steps an external
/// detector must score both come from here, so their numbers agree.
pub fn for_each_listed_fold(study: &Study, mut visit: impl FnMut(ListedFold) -> Result<()>) -> Result<()> {
    let participants = participants(study.set)?;
    let mut next = u32::try_from(participants.len())?;
    for (id, &p) in (0u32..).zip(&participants) {
        let fold = Fold::new(study.set, study.tested, study.pretrain, p, study.pretrain_set)?;
        visit(ListedFold {
            id,
            held_out_participant: p,
            calibrates: None,
            train: fold.train(),
            pretrain: fold.pretrain(),
            test: fold.test(),
        })?;
        for cf in fold.cross_fits(study.calibrating.groups) {
            visit(ListedFold {
                id: next,
                held_out_participant: p,
                calibrates: Some(id),
                train: &cf.train,
                pretrain: &cf.pretrain,
                test: &cf.calibration,
            })?;
            next += 1;
        }
    }
    Ok(())
}

/// Every fold of the study as the folds file lists it, cross-fits included: what each
/// trains on (the normal executions our methods fit on), pre-trains on and tests.
pub fn fold_rows(study: &Study) -> Result<Vec<FoldRow>> {
    let mut rows = Vec::new();
    for_each_listed_fold(study, |f| {
        let normal = |e: &&Execution| !e.label.is_anomalous();
        let member = |e: &Execution| (e.info.execution_id, e.info.participant_id);
        let pretrain = f.pretrain.members().iter().filter(|m| !m.anomalous).map(|m| (Role::Pretrain, (m.execution_id, m.participant_id)));
        let roles = f
            .train
            .iter()
            .filter(normal)
            .map(|e| (Role::Train, member(e)))
            .chain(pretrain)
            .chain(f.test.iter().map(|e| (Role::Test, member(e))));
        rows.extend(roles.map(|(role, (execution_id, participant_id))| FoldRow {
            fold: f.id,
            held_out_participant: Some(f.held_out_participant),
            role,
            execution_id,
            participant_id: Some(participant_id),
            calibrates: f.calibrates,
        }));
        Ok(())
    })?;
    // Listed fold by fold: the study's first, then the cross-fits.
    rows.sort_by_key(|r| r.fold);
    Ok(rows)
}

/// The steps an external detector scores: each test execution's feeding window in the
/// fold that holds its participant out, and each normal execution of a training person
/// in the cross-fit folds that test it.
pub fn expected_steps(study: &Study) -> Result<Expected> {
    let mut expected = Expected::default();
    for_each_listed_fold(study, |f| {
        expected.folds = expected.folds.max(f.id + 1);
        if let Some(of) = f.calibrates {
            expected.calibrates.insert(f.id, of);
        }
        for e in f.test {
            expected.executions.insert((f.id, e.info.execution_id), e.feeding_window().map(|s| s.time_s).collect());
        }
        Ok(())
    })?;
    Ok(expected)
}

/// The test executions of `set` in the order the study pools them (fold by fold, each in
/// set order): the order of an external method's outcomes.
pub fn test_order(set: &[Execution]) -> Result<Vec<&Execution>> {
    let participants = participants(set)?;
    Ok(participants.iter().flat_map(|p| set.iter().filter(move |e| e.info.participant_id == *p)).collect())
}

/// Every job of the study: (input, method group, held-out participant), in a fixed order.
fn jobs<'a>(study: &Study<'a>) -> Result<Vec<Job<'a>>> {
    let Study { inputs, pretrain_inputs, methods, set, .. } = *study;
    let participants = participants(set)?;
    let mut work = Vec::new();
    for input in inputs {
        for group in method_groups(methods) {
            for &p in &participants {
                work.push(Job { input, pretrain: pretrain_inputs.contains(&input.label), methods: group.clone(), participant_id: p });
            }
        }
    }
    Ok(work)
}

/// What the folds of one run share: the study, what identifies its results in the cache,
/// and the cross-fits the folds choose c on.
struct Run<'s, 'a> {
    study: &'s Study<'a>,
    settings_json: &'s str,
    code: &'s str,
    cache: &'s Path,
    cross_fits: CrossFitStore<'s, 'a>,
    /// How many of the run's folds read each cross-fit (by name): they share its time.
    users: BTreeMap<String, usize>,
    /// Cached folds another build had computed.
    stale: AtomicUsize,
}

/// Runs (or reads from `cache`) the jobs of `work`: first every cross-fit their folds
/// need and the cache lacks, each once however many folds read it, then the folds.
fn run_jobs(work: &[Job], study: &Study, cache: &Path, jobs: usize) -> Result<Vec<FoldResult>> {
    let settings_json = serde_json::to_string(study.settings).context("settings")?;
    let code = super::code::identity()?;
    let mut run = Run {
        study,
        settings_json: &settings_json,
        code,
        cache,
        cross_fits: CrossFitStore::new(study, &settings_json, code, cache),
        users: BTreeMap::new(),
        stale: AtomicUsize::new(0),
    };
    let mut needed: BTreeMap<String, CrossFitJob> = BTreeMap::new();
    for job in work {
        if run.is_cached(job, &job.name())? {
            continue;
        }
        // The fold's groups, without building it (that copies its executions): refused
        // here as the fold would be, before any cross-fit runs.
        run.check_fold(job)?;
        let groups = cross_fit_groups_of(training_executions(study.set, job.participant_id), study.calibrating.groups);
        for (_, cf) in cross_fit_jobs(job, groups) {
            *run.users.entry(cf.name()).or_default() += 1;
            needed.entry(cf.name()).or_insert(cf);
        }
    }
    let mut missing = Vec::new();
    for cf in needed.into_values() {
        if !run.cross_fits.has(&cf)? {
            missing.push(cf);
        }
    }
    super::pool::run_all(&missing, jobs, "cross-fits", CrossFitJob::name, |cf, _| run.cross_fits.get(cf).map(|_| ()))?;
    let done = super::pool::run_all(work, jobs, "folds", Job::name, |job, name| run.fold(job, name))?;
    let stale = run.stale.into_inner();
    if stale > 0 {
        println!("recomputed {stale} cached fold(s) that another build of feedlab had computed");
    }
    Ok(done)
}

/// Runs (or reads from `cache`) every fold of every method on every input.
pub fn run_all(study: &Study, cache: &Path, jobs: usize) -> Result<Pooled> {
    let work = self::jobs(study)?;
    let done = run_jobs(&work, study, cache, jobs)?;
    let mut pooled = Pooled::new();
    for (job, r) in work.iter().zip(done) {
        let share = r.duration_secs / r.outcomes.len().max(1) as f64;
        for (m, o) in r.outcomes {
            let entry = pooled.entry((job.input.label.clone(), MethodId::Ours(m))).or_default();
            entry.0.extend(o);
            entry.1 += share;
        }
    }
    Ok(pooled)
}

/// Runs (or finds in `cache`) shard `shard`'s share of the study's jobs: job `i` of the
/// fixed job order belongs to shard `i mod N`. Returns (this shard's jobs, all jobs).
pub fn run_shard(study: &Study, cache: &Path, jobs: usize, shard: Shard) -> Result<(usize, usize)> {
    let work = self::jobs(study)?;
    let total = work.len();
    let mine: Vec<Job> = work.into_iter().enumerate().filter(|(i, _)| shard.takes(*i)).map(|(_, job)| job).collect();
    run_jobs(&mine, study, cache, jobs)?;
    Ok((mine.len(), total))
}

impl Run<'_, '_> {
    /// What fold `name`'s cache entry is computed from (settings, data, code).
    fn key(&self, job: &Job, name: &str) -> Result<String> {
        let calibrating = self.study.calibrating;
        let calibrating_text = format!("{:?} {} {}", calibrating.groups, calibrating.target_false_alarm_rate, calibrating.min_alarm_steps);
        Ok(super::code::cache_key(&[
            name,
            self.settings_json,
            self.study.dataset_key,
            &serde_json::to_string(&job.input.names)?,
            &job.pretrain.to_string(),
            &calibrating_text,
            self.code,
        ]))
    }

    /// Fold `name`'s cache entry, whatever computed it.
    fn cache_entry(&self, name: &str) -> Option<FoldResult> {
        let text = std::fs::read_to_string(self.cache.join(format!("{name}.json"))).ok()?;
        serde_json::from_str::<FoldResult>(&text).ok()
    }

    /// Whether fold `name` is cached for these settings, data and build.
    fn is_cached(&self, job: &Job, name: &str) -> Result<bool> {
        let key = self.key(job, name)?;
        Ok(self.cache_entry(name).is_some_and(|c| c.key == key))
    }

    /// The pre-training executions `job`'s fold may use (none if it does not pre-train).
    fn pretrain_of(&self, job: &Job) -> Selection {
        if job.pretrain { self.study.pretrain.clone() } else { Selection::empty() }
    }

    /// The executions `job`'s fold learns from and tests on.
    fn fold_data(&self, job: &Job) -> Result<Fold> {
        let Study { set, tested, pretrain_set, .. } = *self.study;
        Fold::new(set, tested, &self.pretrain_of(job), job.participant_id, pretrain_set)
    }

    /// Whether `job`'s fold can be built (what [`Fold::new`] refuses), without building it.
    fn check_fold(&self, job: &Job) -> Result<()> {
        Fold::checked_pretrain(self.study.tested, &self.pretrain_of(job), job.participant_id, self.study.pretrain_set).map(|_| ())
    }

    /// Runs (or reads from the cache) one fold.
    fn fold(&self, job: &Job, name: &str) -> Result<FoldResult> {
        let key = self.key(job, name)?;
        if let Some(cached) = self.cache_entry(name) {
            if cached.key == key {
                return Ok(cached);
            }
            if cached.code != self.code {
                self.stale.fetch_add(1, Ordering::Relaxed);
            }
        }
        let started = Instant::now();
        let data = self.fold_data(job)?;
        std::fs::create_dir_all(self.cache).with_context(|| format!("creating {}", self.cache.display()))?;
        let (outcomes, cross_fit_secs) = run_job(job, &data, self, &self.cache.join(format!("{name}.model")))?;
        let duration_secs = started.elapsed().as_secs_f64() + cross_fit_secs;
        let result = FoldResult { key, code: self.code.to_string(), participant_id: job.participant_id, duration_secs, outcomes };
        feedlab_dataset::atomic::write_file(&self.cache.join(format!("{name}.json")), &serde_json::to_vec(&result)?)?;
        Ok(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use feedlab_dataset::record::{ExecutionInfo, Label};
    use feedlab_detector::threshold::alarm_statistic;

    fn execution(id: u32, participant: u32, set: &str) -> Execution {
        let info = ExecutionInfo {
            execution_id: id,
            participant_id: participant,
            set: set.into(),
            food: "yogurt".into(),
            utensil: "spoon".into(),
            min_tip_mouth_distance_m: 0.0,
            max_contact_force_n: 0.0,
            lip_contact: true,
            max_ik_residual_m: 0.0,
            mujoco_warnings: 0,
            behaviour: Default::default(),
        };
        Execution { info, label: Label::default(), samples: Vec::new() }
    }

    #[test]
    fn a_fold_never_learns_from_its_held_out_participant() {
        let set: Vec<Execution> = (0..12).map(|i| execution(i, i % 3, "train")).collect();
        // The pre-training set shares participants 1 and 2 with the evaluated set.
        let pretrain = Selection::in_memory((12..20).map(|i| execution(i, 1 + i % 3, "pretrain")).collect());
        for p in 0..3 {
            let fold = Fold::new(&set, &set, &pretrain, p, "pretrain").expect("fold");
            assert!(fold.test().iter().all(|e| e.info.participant_id == p));
            assert_eq!(fold.test().len(), 4);
            assert!(fold.train().iter().all(|e| e.info.participant_id != p), "fold {p} trains on its test participant");
            assert!(fold.pretrain().members().iter().all(|m| m.participant_id != p), "fold {p} pre-trains on its test participant");
            assert_eq!(fold.pretrain().len(), if p == 0 { 8 } else { 5 }, "fold {p} keeps the rest of the pre-training set");
            assert_eq!(fold.train().len() + fold.test().len(), set.len());
        }
    }

    #[test]
    fn a_pretraining_set_of_only_the_held_out_participant_is_refused() {
        let set: Vec<Execution> = (0..4).map(|i| execution(i, i % 2, "train")).collect();
        let pretrain = Selection::in_memory((4..6).map(|i| execution(i, 1, "pretrain")).collect());
        let err = Fold::new(&set, &set, &pretrain, 1, "pretrain").err().expect("refused").to_string();
        assert!(err.contains("`pretrain`") && err.contains("participant 1"), "{err}");
        assert!(Fold::new(&set, &set, &pretrain, 0, "pretrain").is_ok());
    }

    #[test]
    fn a_cross_robot_fold_trains_on_one_robot_and_tests_the_held_out_person_on_the_other() {
        // Robot A's executions 0..12 and robot B's 100..112 of the same three people.
        let a: Vec<Execution> = (0..12).map(|i| execution(i, i % 3, "train")).collect();
        let b: Vec<Execution> = (100..112).map(|i| execution(i, i % 3, "train")).collect();
        for p in 0..3 {
            let fold = Fold::new(&a, &b, &Selection::empty(), p, "pretrain").expect("fold");
            assert!(
                fold.train().iter().all(|e| e.info.execution_id < 100 && e.info.participant_id != p),
                "fold {p} trains on robot A without its person"
            );
            assert!(
                fold.test().iter().all(|e| e.info.execution_id >= 100 && e.info.participant_id == p),
                "fold {p} tests its person on robot B"
            );
            assert_eq!((fold.train().len(), fold.test().len()), (8, 4));
        }
        // A person robot B never fed is refused, not tested on nothing.
        let few: Vec<Execution> = b.iter().filter(|e| e.info.participant_id != 2).cloned().collect();
        let err = Fold::new(&a, &few, &Selection::empty(), 2, "pretrain").err().expect("refused").to_string();
        assert!(err.contains("participant 2 has no executions"), "{err}");
    }

    #[test]
    fn cross_fits_never_see_the_held_out_person_and_score_each_training_person_once() {
        let set: Vec<Execution> = (0..32).map(|i| execution(i, i % 8, "train")).collect();
        let pretrain = Selection::in_memory((32..40).map(|i| execution(i, i % 8, "pretrain")).collect());
        for p in 0..8 {
            let fold = Fold::new(&set, &set, &pretrain, p, "pretrain").expect("fold");
            let fits = fold.cross_fits(CrossFitGroups::Count(2));
            let groups = fold.cross_fit_groups(CrossFitGroups::Count(2));
            assert_eq!((fits.len(), groups.len()), (2, 2));
            let mut scored: Vec<u32> = Vec::new();
            for (people, cf) in groups.iter().zip(&fits) {
                let learns: Vec<u32> =
                    cf.train.iter().map(|e| e.info.participant_id).chain(cf.pretrain.members().iter().map(|m| m.participant_id)).collect();
                assert!(!learns.contains(&p), "fold {p}: a cross-fit learns from the held-out person");
                assert!(cf.calibration.iter().all(|e| e.info.participant_id != p && people.contains(&e.info.participant_id)));
                assert!(learns.iter().all(|q| !people.contains(q)), "fold {p}: group {people:?} is scored by a model that learnt from it");
                scored.extend(people);
            }
            scored.sort_unstable();
            assert_eq!(scored, (0..8).filter(|&q| q != p).collect::<Vec<u32>>(), "fold {p}: every training person in exactly one group");
        }
    }

    /// A study of the nominal band alone on `set`.
    fn nominal_band_study<'a>(
        input: &'a ChannelSet,
        set: &'a [Execution],
        pretrain: &'a Selection,
        settings: &'a MethodSettings,
        calibrating: &'a Calibrating,
    ) -> Study<'a> {
        Study {
            inputs: std::slice::from_ref(input),
            pretrain_inputs: &[],
            methods: &[Method::NominalBand],
            set,
            tested: set,
            pretrain,
            pretrain_set: "pretrain",
            settings,
            dataset_key: "nominal-band-test",
            calibrating,
        }
    }

    /// The folds file lists the study's folds and then their cross-fits, and the steps an
    /// external detector must score are exactly its `test` rows: the same numbers, no
    /// held-out person in the cross-fits of their fold, only normal executions there.
    #[test]
    fn the_folds_file_s_cross_fits_and_the_expected_steps_agree() {
        let mut set: Vec<Execution> = (0..24).map(|i| execution(i, i % 4, "train")).collect();
        set[5].label.anomaly_type = Some("system_freeze".into());
        let pretrain = Selection::in_memory((30..38).map(|i| execution(i, i % 4, "pretrain")).collect());
        let (input, settings) = (ChannelSet::raw17(), MethodSettings::default());
        let calibrating = Calibrating { groups: CrossFitGroups::Count(2), target_false_alarm_rate: 0.05, min_alarm_steps: 2 };
        let study = nominal_band_study(&input, &set, &pretrain, &settings, &calibrating);
        let rows = fold_rows(&study).expect("rows");
        let expected = expected_steps(&study).expect("expected");
        // 4 study folds, then 2 cross-fits of each.
        assert_eq!(expected.folds, 12);
        assert_eq!(expected.calibrates, (4..12).map(|f| (f, (f - 4) / 2)).collect::<BTreeMap<u32, u32>>());
        let tests: Vec<(u32, u32)> = rows.iter().filter(|r| r.role == Role::Test).map(|r| (r.fold, r.execution_id)).collect();
        assert_eq!(tests, expected.executions.keys().copied().collect::<Vec<_>>(), "the detector scores what the folds file lists");
        for r in &rows {
            assert_eq!(r.calibrates, expected.calibrates.get(&r.fold).copied());
            if let Some(of) = r.calibrates {
                assert_ne!(r.participant_id, Some(of), "cross-fit fold {}: the held-out person of fold {of} is in it", r.fold);
                assert_eq!(r.held_out_participant, Some(of));
                assert!(r.role != Role::Test || r.execution_id != 5, "an anomalous execution is scored for c");
            }
        }
    }

    /// Normal executions whose channel levels are shifted per person: what a new person
    /// does to margins that calibration on the training people never sees.
    fn shifted_people(people: u32, per_person: u32, seed: u64) -> Vec<Execution> {
        use feedlab_dataset::record::{Phase, Sample};
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // Box–Muller: one standard normal draw.
        let mut unit = move || (-2.0 * (1.0 - rng.random::<f64>()).ln()).sqrt() * (std::f64::consts::TAU * rng.random::<f64>()).cos();
        let mut out = Vec::new();
        for p in 0..people {
            let shift: Vec<f64> = (0..feedlab_dataset::channels::N_SIGNALS).map(|_| 0.6 * unit()).collect();
            for _ in 0..per_person {
                let mut e = execution(u32::try_from(out.len()).expect("id"), p, "train");
                let level = 0.6 * unit();
                e.samples = (0..40)
                    .map(|t| {
                        let signals = std::array::from_fn(|c| shift[c] + level + 0.3 * unit());
                        Sample { time_s: f64::from(t) * 0.05, phase: Phase::Approach, signals, features: None }
                    })
                    .collect();
                out.push(e);
            }
        }
        out
    }

    /// Each fold's c, and the cross-fits the study wrote, for `groups` groups of `people`.
    fn study_cs(set: &[Execution], groups: CrossFitGroups) -> (BTreeMap<u32, (f64, f64, usize)>, usize) {
        let input = ChannelSet::raw17();
        let settings = MethodSettings::default();
        let calibrating = Calibrating { groups, target_false_alarm_rate: 0.05, min_alarm_steps: 2 };
        let none = Selection::empty();
        let study = nominal_band_study(&input, set, &none, &settings, &calibrating);
        let cache = std::env::temp_dir().join(format!("feedlab-cross-fit-store-{}-{groups:?}", std::process::id()));
        let pooled = run_all(&study, &cache, 2).expect("study");
        let files = std::fs::read_dir(cache.join("cross-fits")).expect("cross-fits").count();
        std::fs::remove_dir_all(&cache).expect("clean up");
        let outcomes = &pooled[&(input.label.clone(), MethodId::Ours(Method::NominalBand))].0;
        let cs = outcomes.iter().map(|o| {
            let c = o.calibrated.expect("every fold calibrates");
            (o.participant_id, (c.c, c.pool_median.unwrap_or(f64::NAN), c.pool_executions))
        });
        (cs.collect(), files)
    }

    #[test]
    fn shared_cross_fits_choose_the_c_each_fold_s_own_cross_fits_would_and_fit_each_left_out_set_once() {
        let set = shifted_people(5, 6, 3);
        let input = ChannelSet::raw17();
        let settings = MethodSettings::default();
        for groups in [CrossFitGroups::Count(2), CrossFitGroups::EachPerson] {
            let (cs, files) = study_cs(&set, groups);
            for p in participants(&set).expect("people") {
                // What the fold's own cross-fits give, fitted one by one as the folds file
                // lists them: never the held-out person's statistics.
                let fold = Fold::new(&set, &set, &Selection::empty(), p, "pretrain").expect("fold");
                let mut pool = Vec::new();
                for cf in fold.cross_fits(groups) {
                    assert!(cf.calibration.iter().all(|e| e.info.participant_id != p));
                    let fitted = method::fit(Method::NominalBand, &cf.train, &[], &input, &settings).expect("fit");
                    pool.extend(fitted.margins_of(&cf.calibration, &input).expect("margins").iter().map(|m| alarm_statistic(&m.margin, 2)));
                }
                let own = CalibratedC::from_pool(&pool, 0.05);
                assert_eq!(cs[&p], (own.c, own.pool_median.unwrap_or(f64::NAN), pool.len()), "fold {p}, groups {groups:?}");
            }
            // 10 fold-and-group pairs either way. With 2 groups the 5 folds' left-out
            // sets come in pairs (fold 0 leaves out {0, 1, 3} and {0, 2, 4}, fold 1 {0, 1, 3}
            // and {1, 2, 4}, …): 5 fits. One person per group: a model for each pair of
            // people, serving both their folds: 10 fits, not 20.
            assert_eq!(files, if groups == CrossFitGroups::Count(2) { 5 } else { 10 }, "groups {groups:?}: one fit per left-out set");
        }
    }

    #[test]
    fn a_cross_fitted_c_keeps_its_promise_on_people_with_known_shifts_where_in_sample_calibration_breaks_it() {
        let set = shifted_people(12, 25, 7);
        let input = ChannelSet::raw17();
        let settings = MethodSettings::default();
        let calibrating = Calibrating { groups: CrossFitGroups::Count(3), target_false_alarm_rate: 0.05, min_alarm_steps: 2 };
        let no_pretraining = Selection::empty();
        let study = nominal_band_study(&input, &set, &no_pretraining, &settings, &calibrating);
        let cache = std::env::temp_dir().join(format!("feedlab-cross-fit-test-{}", std::process::id()));
        let pooled = run_all(&study, &cache, 1).expect("study");
        std::fs::remove_dir_all(&cache).expect("clean up");
        let outcomes = &pooled[&(input.label.clone(), MethodId::Ours(Method::NominalBand))].0;
        let (mut flagged, mut normal) = (0, 0);
        for o in outcomes {
            normal += 1;
            flagged += usize::from(o.statistic(2) > o.calibrated.expect("every fold calibrates").c);
        }
        let (lo, hi) = feedlab_detector::calibration::target_interval(normal, 0.05, 0.95);
        let rate = flagged as f64 / normal as f64;
        assert!(rate >= lo && rate <= hi, "cross-fitted: {flagged} of {normal} flagged, outside {lo}..{hi}");

        // Choosing c on the training people's own executions, scored by the model that
        // learnt from them, promises the same and flags far more of a new person.
        let (mut flagged, mut normal) = (0, 0);
        for p in participants(&set).expect("people") {
            let fold = Fold::new(&set, &set, &Selection::empty(), p, "pretrain").expect("fold");
            let fitted = method::fit(Method::NominalBand, fold.train(), &[], &input, &settings).expect("fit");
            let own: Vec<f64> =
                fitted.margins_of(fold.train(), &input).expect("margins").iter().map(|m| alarm_statistic(&m.margin, 2)).collect();
            let c = CalibratedC::from_pool(&own, 0.05).c;
            for m in fitted.margins_of(fold.test(), &input).expect("margins") {
                normal += 1;
                flagged += usize::from(alarm_statistic(&m.margin, 2) > c);
            }
        }
        let in_sample = flagged as f64 / normal as f64;
        assert!(in_sample > hi, "in-sample calibration flags {in_sample}: the shifts are not what a new person brings");
    }
}
