//! `feedlab experiment`: generate or reuse the dataset, run every fold of every method on
//! every input, and write the report.

use super::evaluate::External;
use crate::experiment::ablation;
use crate::experiment::config::Experiment;
use crate::experiment::results::{Ablation, Comparison, DatasetInfo, MethodId, Results, Row, TransferDifference};
use crate::experiment::{folds, report, series_report, series_study};
use crate::recording::RecordArgs;
use anyhow::{Context, Result};
use feedlab_dataset::Execution;
use feedlab_dataset::selection::Selection;
use feedlab_dataset::shards::Shard;
use feedlab_dataset::store::Kind;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::difficulty::assess;
use feedlab_detector::difficulty::severity::terciles;
use feedlab_detector::evaluation::{EvaluationConfig, PROTOCOL_VERSION, Positives, paired_difference, summarise};
use feedlab_detector::method::{Method, MethodSettings};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs the experiment at `path` into `out` (default `out/experiments/NAME`); returns the
/// results.
pub fn run(path: &Path, out: Option<&Path>, jobs: usize, record: &RecordArgs) -> Result<(Results, PathBuf)> {
    let exp = Experiment::load(path)?;
    let out = exp.out_dir(out);
    if exp.kind == Kind::Series {
        anyhow::bail!(
            "{} is an imported series dataset: its results are point-wise, and the regression gate reads feeding studies",
            exp.dataset.display()
        );
    }
    run_feeding(&exp, &out, jobs, record, &[])
}

/// The point-wise study of an imported series dataset; returns the results folder.
pub(crate) fn run_series(exp: &Experiment, out: &Path, jobs: usize, record: &RecordArgs, external: &[External]) -> Result<()> {
    let dataset = feedlab_dataset::series_store::read(&exp.dataset).with_context(|| format!("reading {}", exp.dataset.display()))?;
    let (results, scores, models) = series_study::run(exp, &dataset, jobs, external)?;
    series_report::write(out, &results, &scores)?;
    for model in &models {
        let dir = series_report::model_dir(out, &model.input);
        if let Some(parent) = dir.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
        }
        model.detector.save(&dir, true)?;
        println!(
            "model: {} (the LSTM-VAE of input `{}` with the study's pipeline and c: `feedlab detect --model` streams it as the study scored)",
            dir.display(),
            model.input
        );
    }
    if let Some(recording) = record.open(crate::recording::series::blueprint(dataset.of_set(feedlab_dataset::series::TEST_SET)))? {
        crate::recording::series::log(&recording.stream, &dataset, &scores)?;
        recording.finish()?;
        if let Some(path) = &record.save {
            println!("recording: {} (test series, margins, c and alarms per method)", path.display());
        }
    }
    feedlab_dataset::atomic::write_file(&out.join("experiment.toml"), exp.toml()?.as_bytes())?;
    print!("{}", series_report::markdown(&results));
    println!("\nresults: {} (table.md, results.csv, results.json, scores.parquet, roc_*.png, pr_*.png, false_alarms_*.png)", out.display());
    Ok(())
}

/// What a feeding study runs on, read and checked once.
pub(crate) struct Prepared {
    manifest: feedlab_dataset::Manifest,
    /// The evaluated set, held: every fold tests some of it and trains on the rest.
    set: Vec<Execution>,
    /// The pre-training set, read part by part by each fit that pre-trains on it.
    pretrain: Selection,
    settings: MethodSettings,
    calibrating: folds::Calibrating,
    dataset_key: String,
}

/// One (training data, tested data) pair of a study, its inputs labelled for its rows.
struct Pair<'p> {
    inputs: Vec<ChannelSet>,
    train: &'p Prepared,
    test: &'p Prepared,
    key: String,
    methods: &'p [Method],
}

impl<'p> Pair<'p> {
    fn study<'a>(&'a self, exp: &'a Experiment) -> folds::Study<'a> {
        folds::Study {
            inputs: &self.inputs,
            tested: &self.test.set,
            dataset_key: &self.key,
            methods: self.methods,
            ..self.train.study(exp)
        }
    }
}

/// The study's pairs: the dataset with itself, or for a cross-robot study every
/// (training robot, test robot) pair, rows labelled `INPUT_TRAIN_to_TEST`.
fn pairs<'p>(exp: &'p Experiment, main: &'p Prepared, other: Option<&'p Prepared>) -> Vec<Pair<'p>> {
    let (Some(t), Some(other)) = (&exp.transfer, other) else {
        return vec![Pair {
            inputs: exp.inputs.clone(),
            train: main,
            test: main,
            key: main.dataset_key.clone(),
            methods: &exp.file.methods,
        }];
    };
    let (a, b) = (t.name.as_str(), t.other.as_str());
    // Within each robot, then across.
    let list = [(a, main, a, main), (a, main, b, other), (b, other, b, other), (b, other, a, main)];
    let mut pairs = Vec::new();
    for (a, train, b, test) in list {
        let inputs = exp.inputs.iter().map(|i| ChannelSet { label: format!("{}_{a}_to_{b}", i.label), ..i.clone() }).collect();
        pairs.push(Pair { inputs, train, test, key: format!("{}|{}", train.dataset_key, test.dataset_key), methods: &exp.file.methods });
    }
    pairs
}

impl Prepared {
    /// Reads the study's dataset (generating it first when it is missing and `generate`
    /// allows) and selects its sets.
    pub(crate) fn read(exp: &Experiment, jobs: usize, generate: bool) -> Result<Prepared> {
        let scenario = exp.scenario.as_deref().context("a simulated dataset needs its scenario")?;
        Prepared::read_from(exp, scenario, &exp.dataset, jobs, generate, None)
    }

    /// [`Prepared::read`] of the dataset `dir` made from `scenario` (or from `text`
    /// anchored at it: an ablation's derived scenario).
    fn read_from(exp: &Experiment, scenario: &Path, dir: &Path, jobs: usize, generate: bool, text: Option<&str>) -> Result<Prepared> {
        if !dir.join(feedlab_dataset::store::MANIFEST_FILE).is_file() {
            if !generate {
                anyhow::bail!(
                    "{} does not exist: a shard of a study reads the dataset but does not generate it (several shards would race); generate it first (`feedlab generate --scenario {} --out {}`)",
                    dir.display(),
                    scenario.display(),
                    dir.display()
                );
            }
            println!("generating {} from {}", dir.display(), scenario.display());
            let record = RecordArgs::default();
            super::generate::run(&super::generate::GenerateArgs {
                scenario_text: text,
                ..super::generate::GenerateArgs::whole(scenario, dir, jobs, &record)
            })?;
        }
        let reader = feedlab_dataset::store::Reader::open(dir).with_context(|| format!("reading {}", dir.display()))?;
        let manifest = reader.manifest.clone();
        let scenario_text = match text {
            Some(text) => text.to_string(),
            None => std::fs::read_to_string(scenario).with_context(|| format!("reading {}", scenario.display()))?,
        };
        if manifest.source.scenario_toml != scenario_text {
            anyhow::bail!(
                "{} was generated from another version of {} (delete the dataset to regenerate it)",
                dir.display(),
                scenario.display()
            );
        }
        if exp.file.set == exp.file.pretrain_set {
            anyhow::bail!(
                "the evaluated set and the pre-training set are both `{}`: a fold would pre-train on its own test executions (name another pretrain_set)",
                exp.file.set
            );
        }
        // One pass: the evaluated set is kept, the pre-training set only located.
        let mut set = Vec::new();
        let pretrain = Selection::of(reader, |e| {
            if e.info.set == exp.file.set {
                set.push(e.clone());
            }
            e.info.set == exp.file.pretrain_set
        })
        .with_context(|| format!("reading {}", dir.display()))?;
        if set.is_empty() {
            anyhow::bail!("{}: the dataset has no execution in set `{}`", dir.display(), exp.file.set);
        }
        let k = exp.file.evaluation.min_alarm_steps;
        let mut settings = MethodSettings { lstm_vae: exp.file.lstm_vae.clone(), baselines: exp.file.baselines.clone() };
        settings.baselines.min_alarm_steps = k;
        settings.lstm_vae.threshold.min_alarm_steps = k;
        let calibration = &exp.file.evaluation.calibration;
        // One target: the LSTM-VAE's own c (reported beside the cross-fitted one) aims at the study's.
        settings.lstm_vae.threshold.target_false_alarm_rate = calibration.target_false_alarm_rate;
        let calibrating = folds::Calibrating {
            groups: calibration.groups,
            target_false_alarm_rate: calibration.target_false_alarm_rate,
            min_alarm_steps: k,
        };
        let dataset_key = serde_json::to_string(&manifest.content_sha256)?;
        Ok(Prepared { manifest, set, pretrain, settings, dataset_key, calibrating })
    }

    pub(crate) fn study<'a>(&'a self, exp: &'a Experiment) -> folds::Study<'a> {
        folds::Study {
            inputs: &exp.inputs,
            pretrain_inputs: &exp.file.pretrain_inputs,
            methods: &exp.file.methods,
            set: &self.set,
            tested: &self.set,
            pretrain: &self.pretrain,
            pretrain_set: &exp.file.pretrain_set,
            settings: &self.settings,
            dataset_key: &self.dataset_key,
            calibrating: &self.calibrating,
        }
    }
}

/// Shard `shard` of a feeding study's folds, into the fold cache of `out`.
fn run_feeding_shard(exp: &Experiment, out: &Path, jobs: usize, shard: Shard) -> Result<()> {
    if exp.transfer.is_some() {
        anyhow::bail!("--shard does not split a cross-robot study yet: run it in one process");
    }
    let prepared = Prepared::read(exp, jobs, false)?;
    let (ran, total) = folds::run_shard(&prepared.study(exp), &out.join("folds"), jobs, shard)?;
    println!(
        "shard {shard}: {ran} of the study's {total} fold jobs are in {} (once every shard has run, `feedlab experiment` without --shard writes the report from them)",
        out.join("folds").display()
    );
    Ok(())
}

/// The leave-one-person-out study of a simulated feeding dataset, with the `external`
/// detectors' scores beside our methods (`feedlab evaluate`).
pub(crate) fn run_feeding(
    exp: &Experiment,
    out: &Path,
    jobs: usize,
    record: &RecordArgs,
    external: &[External],
) -> Result<(Results, PathBuf)> {
    let started = Instant::now();
    let prepared = Prepared::read(exp, jobs, true)?;
    let other = match &exp.transfer {
        Some(t) => {
            if !external.is_empty() || record.requested() {
                anyhow::bail!("a cross-robot study takes neither external scores nor a Rerun recording yet: run it without them");
            }
            Some(Prepared::read_from(exp, &t.scenario, &t.dataset, jobs, true, None)?)
        }
        None => None,
    };
    let Prepared { manifest, set, .. } = &prepared;
    // External scores are checked before any fold runs: a bad file fails in seconds.
    let theirs = super::evaluate::pooled(external, &prepared.study(exp))?;
    let pairs = pairs(exp, &prepared, other.as_ref());
    let mut pooled = folds::Pooled::new();
    for pair in &pairs {
        pooled.extend(folds::run_all(&pair.study(exp), &out.join("folds"), jobs)?);
    }
    pooled.extend(theirs);
    let mut rows = Vec::new();
    for pair in &pairs {
        rows.extend(rows_of(exp, pair, &pooled, |input| {
            let ours = exp.file.methods.iter().map(|&m| MethodId::Ours(m));
            let theirs = external.iter().filter(|x| x.input == input).map(|x| MethodId::External(x.name.clone()));
            ours.chain(theirs).collect()
        }));
    }
    let difficulty = Some(assess(set, &exp.file.evaluation.bootstrap));
    let ablation = ablate(exp, &rows, jobs, out)?;
    let mut participants: Vec<u32> = set.iter().map(|e| e.info.participant_id).collect();
    participants.sort_unstable();
    participants.dedup();
    let comparisons = comparisons(&rows, &exp.file.evaluation);
    let transfer = transfer_differences(&rows, &pairs, exp);
    let versions = BTreeMap::from([
        ("feedlab".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("code".to_string(), crate::experiment::code::identity()?.to_string()),
        ("burn".to_string(), "0.22.1".to_string()),
        ("burn_backend".to_string(), feedlab_detector::backend::name().to_string()),
        ("linfa-svm".to_string(), "0.8.1".to_string()),
        ("dataset_generator".to_string(), manifest.source.generator.clone()),
        ("mujoco".to_string(), manifest.source.mujoco_version.clone()),
    ]);
    let results = Results {
        protocol_version: PROTOCOL_VERSION,
        experiment: exp.file.name.clone(),
        versions,
        dataset: DatasetInfo {
            path: exp.dataset.display().to_string(),
            scenario: manifest.source.scenario.clone(),
            seed: manifest.source.seed,
            executions: set.len(),
            anomalous: set.iter().filter(|e| e.label.is_anomalous()).count(),
            participants: participants.len(),
            content_sha256: manifest.content_sha256.clone(),
        },
        config: exp.file.clone(),
        rows,
        comparisons,
        transfer,
        difficulty,
        ablation,
        duration_secs: started.elapsed().as_secs_f64(),
    };
    report::write(out, &results)?;
    let inputs: Vec<String> = exp.inputs.iter().map(|i| i.label.clone()).collect();
    if let Some(recording) = record.open(crate::recording::results::blueprint(&inputs))? {
        crate::recording::results::log(&recording.stream, &results, &pooled, set)?;
        recording.finish()?;
        if let Some(path) = &record.save {
            println!("recording: {}", path.display());
        }
    }
    feedlab_dataset::atomic::write_file(&out.join("experiment.toml"), exp.toml()?.as_bytes())?;
    Ok((results, out.to_path_buf()))
}

/// The rows of `pair`: for each input, each of `methods(input)` that ran.
fn rows_of(exp: &Experiment, pair: &Pair, pooled: &folds::Pooled, methods: impl Fn(&str) -> Vec<MethodId>) -> Vec<Row> {
    let k = exp.file.evaluation.min_alarm_steps;
    let severity: BTreeMap<u32, f64> = pair.test.set.iter().filter_map(|e| e.label.severity().map(|s| (e.info.execution_id, s))).collect();
    let mut rows = Vec::new();
    for input in &pair.inputs {
        for m in methods(&input.label) {
            if let Some((outcomes, secs)) = pooled.get(&(input.label.clone(), m.clone())) {
                let summary = summarise(outcomes, &exp.file.evaluation);
                let by_severity = terciles(outcomes, &summary, &severity, k);
                rows.push(Row { input: input.label.clone(), method: m, summary, duration_secs: *secs, by_severity });
            }
        }
    }
    rows
}

/// The `[difficulty] ablate` parts, each on the dataset regenerated with it ideal.
fn ablate(exp: &Experiment, real: &[Row], jobs: usize, out: &Path) -> Result<Vec<Ablation>> {
    let Some(scenario) = exp.scenario.as_deref().filter(|_| !exp.file.difficulty.ablate.is_empty()) else { return Ok(Vec::new()) };
    let original = std::fs::read_to_string(scenario).with_context(|| format!("reading {}", scenario.display()))?;
    let mut entries = Vec::new();
    for &part in &exp.file.difficulty.ablate {
        let text = ablation::scenario_text(&original, part)?;
        let dir = ablation::dataset_dir(exp, part);
        println!("ablation: {} ideal, on {}", part.name(), dir.display());
        let prepared = Prepared::read_from(exp, scenario, &dir, jobs, true, Some(&text))?;
        let pair = Pair {
            inputs: exp.inputs.clone(),
            train: &prepared,
            test: &prepared,
            key: prepared.dataset_key.clone(),
            methods: &ablation::METHODS,
        };
        // Its folds have the realistic study's names: they are cached in a folder of their own.
        let cache = out.join("folds").join(format!("ideal-{}", part.name()));
        let pooled = folds::run_all(&pair.study(exp), &cache, jobs)?;
        let rows = rows_of(exp, &pair, &pooled, |_| ablation::method_ids().collect());
        let difficulty = assess(&prepared.set, &exp.file.evaluation.bootstrap);
        let sha = &prepared.manifest.content_sha256;
        entries.push(ablation::entry(part, sha, rows, real, &difficulty, &exp.file.evaluation));
    }
    Ok(entries)
}

/// Every pair of methods on each input: the AUC difference with its paired bootstrap
/// interval over participants.
fn comparisons(rows: &[Row], evaluation: &EvaluationConfig) -> Vec<Comparison> {
    let mut out = Vec::new();
    for (i, a) in rows.iter().enumerate() {
        for b in rows[i + 1..].iter().filter(|b| b.input == a.input) {
            let d = paired_difference(&a.summary.statistics, &b.summary.statistics, Positives::All, &evaluation.bootstrap);
            out.push(Comparison { input: a.input.clone(), first: a.method.clone(), second: b.method.clone(), difference: d });
        }
    }
    out
}

/// For each pair tested on another robot, every method's AUC there minus its AUC on the
/// training robot (the pair with the same training data, tested on itself).
fn transfer_differences(rows: &[Row], pairs: &[Pair], exp: &Experiment) -> Vec<TransferDifference> {
    let mut out = Vec::new();
    let row = |input: &str, m: &MethodId| rows.iter().find(|r| r.input == input && &r.method == m);
    for across in pairs.iter().filter(|p| !std::ptr::eq(p.train, p.test)) {
        let Some(within) = pairs.iter().find(|p| std::ptr::eq(p.train, across.train) && std::ptr::eq(p.test, p.train)) else { continue };
        for (a, w) in across.inputs.iter().zip(&within.inputs) {
            for m in exp.file.methods.iter().map(|&m| MethodId::Ours(m)) {
                if let (Some(ra), Some(rw)) = (row(&a.label, &m), row(&w.label, &m)) {
                    let difference =
                        paired_difference(&ra.summary.statistics, &rw.summary.statistics, Positives::All, &exp.file.evaluation.bootstrap);
                    out.push(TransferDifference { across: a.label.clone(), within: w.label.clone(), method: m, difference });
                }
            }
        }
    }
    out
}

/// What `feedlab experiment` was asked to run.
pub enum Target<'a> {
    /// An experiment file.
    File(&'a Path),
    /// An existing dataset with these methods on every channel (`all`) or `inputs`.
    Dataset { dir: &'a Path, methods: Vec<Method>, inputs: Vec<String> },
}

pub fn command(target: Target, out: Option<&Path>, jobs: usize, shard: Option<Shard>, record: &RecordArgs) -> Result<()> {
    let exp = match target {
        Target::File(path) => Experiment::load(path)?,
        Target::Dataset { dir, methods, inputs } => Experiment::for_dataset(dir, methods, inputs)?,
    };
    let out = exp.out_dir(out);
    match (exp.kind, shard) {
        (Kind::Series, Some(_)) => {
            anyhow::bail!("--shard splits a feeding study's folds; a point-wise study of imported series runs in one process")
        }
        (Kind::Series, None) => return run_series(&exp, &out, jobs, record, &[]),
        (Kind::Feeding, Some(shard)) => return run_feeding_shard(&exp, &out, jobs, shard),
        (Kind::Feeding, None) => {}
    }
    let (results, out) = run_feeding(&exp, &out, jobs, record, &[])?;
    print!("{}", report::markdown(&results));
    println!("\nresults: {} (table.md, results.csv, results.json, roc_*.png, thresholds_*.png)", out.display());
    Ok(())
}
