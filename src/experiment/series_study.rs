//! The point-wise study of an imported series dataset: every method fitted on the
//! anomaly-free training chunks, its alarm constant chosen on held-out training chunks,
//! then every test step scored and counted.

use super::config::Experiment;
use super::results::MethodId;
use crate::commands::evaluate::External;
use anyhow::{Context, Result};
use feedlab_dataset::external_scores::Expected;
use feedlab_dataset::folds_file::{FoldRow, Role};
use feedlab_dataset::series::{Series, SeriesDataset, TEST_SET, TRAIN_SET};
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::drift::{Drifting, DriftingChannel, drift_of_columns};
use feedlab_detector::lstm_vae::LstmVaeDetector;
use feedlab_detector::lstm_vae::Trained;
use feedlab_detector::method::{self, Fitted, Method, MethodSettings, StepMargins};
use feedlab_detector::normalise::{NormalisationReport, RunTransform, normalise, whiten};
use feedlab_detector::pointwise::{Fit, PointwiseSummary, ScoredSeries, quantile, relative, smooth, summarise};
use feedlab_detector::scales::{self, Scale};
use feedlab_detector::series::{ChunkPlace, fitting_and_held_out, own_pasts, scoring_chunks, stitch, stream_chunks, warmup};
use feedlab_detector::series_pipeline::{PipelineThreshold, SeriesPipeline};
use feedlab_detector::small_data::{self, FitPlan};
use feedlab_detector::threshold::ThresholdKind;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;

/// One method on one input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    /// Input label (`all`, or the channel list).
    pub input: String,
    /// Method.
    pub method: MethodId,
    /// Point-wise metrics on the test set.
    pub summary: PointwiseSummary,
    /// Normal training chunks fitted on, and held out to choose c.
    pub chunks: (usize, usize),
    /// How each model was fitted (one per file with `fit = "per-series"`): the study's
    /// settings or their small-data adaptation.
    #[serde(default)]
    pub plans: Vec<FitPlan>,
    /// How each LSTM-VAE fit's training ended, in the order of `plans` (empty for the
    /// baselines).
    #[serde(default)]
    pub trained: Vec<Trained>,
    /// Wall time of fitting and scoring, s.
    pub duration_secs: f64,
}

/// What the dataset was.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesDatasetInfo {
    /// Folder.
    pub path: String,
    /// Channels.
    pub channels: Vec<String>,
    /// Sampling rate, Hz.
    pub sample_rate_hz: f64,
    /// Training and test series.
    pub series: (usize, usize),
    /// Training and test samples.
    pub samples: (usize, usize),
    /// Anomalous test samples and segments.
    pub anomalous_samples: usize,
    /// Labelled segments in the test set.
    pub segments: usize,
    /// SHA-256 of the dataset's table.
    pub content_sha256: BTreeMap<String, String>,
}

/// The results of a point-wise study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesResults {
    /// Experiment name.
    pub experiment: String,
    /// Versions of feedlab and its detector stack.
    pub versions: BTreeMap<String, String>,
    /// The dataset.
    pub dataset: SeriesDatasetInfo,
    /// The experiment's settings.
    pub config: super::config::ExperimentFile,
    /// How the series were standardised before any method saw them.
    #[serde(default)]
    pub normalisation: NormalisationReport,
    /// Channels the `all` input left out because their training rows drift.
    #[serde(default)]
    pub drifting: Vec<DriftingChannel>,
    /// One row per (input, method).
    pub rows: Vec<SeriesRow>,
    /// Wall time of the whole run, s.
    pub duration_secs: f64,
}

/// Per-step margins and alarms of one method on one input, for the scores table.
pub struct StepScores {
    /// Input label.
    pub input: String,
    /// Method.
    pub method: MethodId,
    /// Its alarm constant.
    pub c: f64,
    /// Every test series.
    pub series: Vec<ScoredSeries>,
}

/// A study's LSTM-VAE with the pipeline it was scored by, for `feedlab detect`.
pub struct SavedModel {
    /// Input label.
    pub input: String,
    /// The model, its `pipeline` set.
    pub detector: Box<LstmVaeDetector>,
}

/// The pipeline `exp` scored `input` by, with the c's it chose: what a stream needs to
/// do the same.
fn pipeline_of(
    exp: &Experiment,
    dataset: &SeriesDataset,
    input: &ChannelSet,
    normalisation: &NormalisationReport,
    alarms: (Option<PipelineThreshold>, Option<PipelineThreshold>),
) -> SeriesPipeline {
    let p = &exp.file.pointwise;
    let per_run = normalisation.applied == "per-series";
    let train: Vec<&Series> = dataset.of_set(TRAIN_SET).collect();
    let pooled = (!per_run).then(|| {
        let rows: Vec<Vec<f64>> = train.iter().flat_map(|s| s.values.iter().map(|r| input.read_columns(r))).collect();
        RunTransform::fit(&rows, p.whiten)
    });
    // The training rows each test run began with (0 for a test file without any).
    let mut per_file: BTreeMap<&str, usize> = dataset.of_set(TEST_SET).map(|s| (s.file.as_str(), 0)).collect();
    for s in &train {
        if let Some(n) = per_file.get_mut(s.file.as_str()) {
            *n += s.len();
        }
    }
    let mut counts: Vec<usize> = per_file.into_values().collect();
    counts.sort_unstable();
    counts.dedup();
    SeriesPipeline {
        per_run,
        pooled: pooled.flatten(),
        whiten: p.whiten,
        steps: p.steps,
        held_out: p.held_out,
        calibration_fraction: p.calibration_fraction,
        warmup: warmup(p.steps, p.warmup_fraction),
        relative_steps: p.relative_steps,
        threshold_quantile: p.threshold_quantile,
        state_based: alarms.0,
        fixed: alarms.1,
        training_rows: (counts.len() == 1).then(|| counts[0]),
    }
}

/// The `all` input: every channel but those whose training rows drift more than the
/// limit (with `drifting = "exclude"`), and those left out. If every channel drifts,
/// none is left out (a detector needs channels), and the report says none was.
fn all_but_drifting(
    dataset: &SeriesDataset,
    names: &[String],
    p: &feedlab_detector::pointwise::PointwiseConfig,
) -> Result<(ChannelSet, Vec<DriftingChannel>)> {
    let every = ChannelSet::of_columns("all", names).context("inputs")?;
    if p.drifting == Drifting::Keep {
        return Ok((every, Vec::new()));
    }
    let train: Vec<&Series> = dataset.of_set(TRAIN_SET).collect();
    let drift = drift_of_columns(&train, &every.columns());
    let left_out: Vec<DriftingChannel> = names
        .iter()
        .zip(&drift)
        .filter(|(_, d)| **d > p.drift_limit)
        .map(|(n, d)| DriftingChannel { channel: n.clone(), rise_sd: *d })
        .collect();
    if left_out.is_empty() || left_out.len() == names.len() {
        return Ok((every, Vec::new()));
    }
    let kept: Vec<&str> = names.iter().filter(|n| !left_out.iter().any(|d| &d.channel == *n)).map(String::as_str).collect();
    let mut all = ChannelSet::of_columns(&kept.join(","), names).context("inputs")?;
    all.label = "all".into();
    Ok((all, left_out))
}

/// The training and the test series of one set.
fn split(all: &[Series]) -> (Vec<&Series>, Vec<&Series>) {
    (all.iter().filter(|s| s.set == TRAIN_SET).collect(), all.iter().filter(|s| s.set == TEST_SET).collect())
}

struct Job {
    input: ChannelSet,
    /// Index of the input's series (whitened per input when `whiten` is on).
    data: usize,
    methods: Vec<Method>,
    /// With `fit = "per-series"`: the file whose rows this job fits and tests on.
    file: Option<String>,
}

impl Job {
    fn name(&self) -> String {
        let methods: Vec<&str> = self.methods.iter().map(|m| m.name()).collect();
        let file = self.file.as_ref().map_or_else(String::new, |f| format!(" ({f})"));
        format!("{}-{}{file}", self.input.label, methods.join("+"))
    }
}

/// One method's margins on the test series of one job, and the c that goes with them.
struct Part {
    input: String,
    method: Method,
    c: f64,
    /// The margins' scales, fitted on the held-out chunks.
    scales: Vec<Scale>,
    scored: Vec<ScoredSeries>,
    chunks: (usize, usize),
    plan: FitPlan,
    trained: Option<Trained>,
    secs: f64,
    /// The fitted LSTM-VAE, kept with the first of its parts of a pooled fit (saved with
    /// the study's pipeline).
    model: Option<Box<LstmVaeDetector>>,
}

/// Margins of each method of a job (both LSTM-VAE thresholds come from one model).
fn margins_of(
    fitted: &Fitted,
    methods: &[Method],
    windows: &[feedlab_detector::channels::RawWindow],
) -> Result<Vec<(Method, Vec<StepMargins>)>> {
    Ok(match fitted {
        Fitted::LstmVae(detector, _) => {
            let scores = detector.score_windows(windows)?;
            methods
                .iter()
                .map(|&m| {
                    let kind = if m == Method::LstmVae { ThresholdKind::StateBased } else { ThresholdKind::Fixed };
                    (m, scores.iter().map(|s| s.step_margins(kind)).collect())
                })
                .collect()
        }
        Fitted::Baseline(_) => methods.iter().take(1).map(|&m| Ok((m, fitted.margins(windows)?))).collect::<Result<_>>()?,
    })
}

/// The series of `series` that `file` names (all of them without one).
fn of_file<'a>(series: &[&'a Series], file: Option<&String>) -> Vec<&'a Series> {
    series.iter().copied().filter(|s| file.is_none_or(|f| &s.file == f)).collect()
}

fn run_job(job: &Job, train: &[&Series], test: &[&Series], exp: &Experiment, settings: &MethodSettings) -> Result<Vec<Part>> {
    let started = Instant::now();
    let p = &exp.file.pointwise;
    let (train, test) = (of_file(train, job.file.as_ref()), of_file(test, job.file.as_ref()));
    let whose = job.file.as_ref().map_or_else(String::new, |f| format!(" of {f}"));
    // Small data: overlapping fitting chunks when the plain ones are few (the chunks held
    // out for c stay the same), then the LSTM-VAE's batch and patience for that many.
    let plain = fitting_and_held_out(&train, &job.input, p.steps, p.steps, p.held_out, p.calibration_fraction, p.seed)?;
    let stride = if p.adapt_small_data { small_data::stride(p.steps, p.train_stride, plain.fitting.len()) } else { p.stride() };
    let split = if stride == p.steps {
        plain
    } else {
        fitting_and_held_out(&train, &job.input, p.steps, stride, p.held_out, p.calibration_fraction, p.seed)?
    };
    let (fit_chunks, calibration) = (&split.fitting, &split.held_out);
    if fit_chunks.len() < 2 || calibration.is_empty() {
        anyhow::bail!(
            "{} anomaly-free training chunks{whose} of {} samples, {} held out: too few to fit and to choose c (import more training rows or lower pointwise.steps{})",
            fit_chunks.len() + calibration.len(),
            p.steps,
            calibration.len(),
            if p.held_out == feedlab_detector::series::HeldOut::Later {
                "; held_out = \"later\" holds out the end of each training series with two or more chunks, held_out = \"random\" draws from all"
            } else {
                ""
            }
        );
    }
    let training = &settings.lstm_vae.training;
    let plan = if p.adapt_small_data {
        small_data::plan(fit_chunks.len(), stride, p.steps, p.train_stride, training)
    } else {
        small_data::as_given(fit_chunks.len(), p.steps, p.train_stride, training)
    };
    let mut settings = settings.clone();
    settings.lstm_vae.training = plan.apply(&settings.lstm_vae.training);
    settings.baselines.batch_size = settings.baselines.batch_size.min(fit_chunks.len() * p.steps);
    let fitted = method::fit_windows(job.methods[0], fit_chunks, &[], &job.input, &settings)?;
    // Without warm-up, chunks one after the other as a stream reads them (`detect` gives
    // these margins); with it, overlapping chunks, the last aligned to the series' end.
    let (test_windows, places) = match warmup(p.steps, p.warmup_fraction) {
        0 => stream_chunks(&test, &job.input, p.steps, 1 << 20)?,
        w => scoring_chunks(&test, &job.input, p.steps, w, 1 << 20)?,
    };
    let calibration_margins = margins_of(&fitted, &job.methods, calibration)?;
    // A fit to deploy may have no test series: nothing to score then.
    let test_margins = if test_windows.is_empty() {
        calibration_margins.iter().map(|(m, _)| (*m, Vec::new())).collect()
    } else {
        margins_of(&fitted, &job.methods, &test_windows)?
    };
    let secs = started.elapsed().as_secs_f64() / job.methods.len() as f64;
    let trained = fitted.training();
    let mut model = match fitted {
        Fitted::LstmVae(detector, _) if p.fit == Fit::Pooled => Some(detector),
        _ => None,
    };
    let mut out = Vec::new();
    for ((method, calibration), (_, margins)) in calibration_margins.into_iter().zip(test_margins) {
        // c comes from normal training data the model was not fitted on, never from test
        // labels; held-out chunks and test series are scored at each scale (smoothed and
        // made relative) alike, and combined by the same maps.
        let stitched = stitch(&test, &places, &margins)?;
        let (normal, test_scales): (Vec<Vec<f64>>, Vec<Vec<Vec<f64>>>) = p
            .scales()
            .iter()
            .map(|&k| {
                let held_out = calibration.iter().map(|m| smooth(&m.margin, k)).collect();
                let smoothed = stitched.iter().map(|m| smooth(m, k)).collect();
                relative_to_own_past(&train, &test, &split.held_out_places, held_out, smoothed, p.relative_steps)
            })
            .unzip();
        let maps = scales::fit(&p.scales(), &normal, p.threshold_quantile);
        let c = quantile(&scales::combine_pool(&maps, &normal), p.threshold_quantile);
        let scored: Vec<ScoredSeries> =
            test.iter().zip(scales::combine_series(&maps, &test_scales)).map(|(s, margin)| ScoredSeries::of(s, margin)).collect();
        out.push(Part {
            input: job.input.label.clone(),
            method,
            c,
            scales: maps,
            scored,
            chunks: (fit_chunks.len(), calibration.len()),
            plan,
            trained,
            secs,
            model: model.take(),
        });
    }
    Ok(out)
}

/// The held-out margins (flattened, for c) and the test series' margins, each made
/// relative to its own series' past over `steps` margins ([`relative`]; 0: as they
/// are). A file's held-out chunks, in time order, are one history: their own windows
/// for c, and what comes before that file's test series.
fn relative_to_own_past(
    train: &[&Series],
    test: &[&Series],
    places: &[ChunkPlace],
    held_out: Vec<Vec<f64>>,
    test_margins: Vec<Vec<f64>>,
    steps: usize,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    if steps == 0 {
        return (held_out.into_iter().flatten().collect(), test_margins);
    }
    let history = own_pasts(train, places, &held_out);
    let normal = history.values().flat_map(|h| relative(h, &[], steps)).collect();
    let test_margins = test
        .iter()
        .zip(test_margins)
        .map(|(s, m)| relative(&m, history.get(s.file.as_str()).map_or(&[][..], Vec::as_slice), steps))
        .collect();
    (normal, test_margins)
}

/// The parts of one (input, method) as one row: a single pooled model's margins with
/// its c, or (one model per file) each file's margins less its own c, against c = 0.
fn assemble(parts: Vec<Part>, exp: &Experiment) -> (SeriesRow, StepScores) {
    let per_file = exp.file.pointwise.fit == Fit::PerSeries;
    let (input, method) = (parts[0].input.clone(), parts[0].method);
    let c = if per_file { 0.0 } else { parts[0].c };
    let mut chunks = (0, 0);
    let mut plans = Vec::new();
    let mut trained = Vec::new();
    let mut secs = 0.0;
    let mut series: Vec<ScoredSeries> = Vec::new();
    for part in parts {
        chunks = (chunks.0 + part.chunks.0, chunks.1 + part.chunks.1);
        plans.push(part.plan);
        trained.extend(part.trained);
        secs += part.secs;
        let shift = if per_file { part.c } else { 0.0 };
        series.extend(part.scored.into_iter().map(|mut s| {
            s.margin.iter_mut().for_each(|m| *m -= shift);
            s
        }));
    }
    series.sort_by_key(|s| s.series_id);
    let summary = summary(&series, c, exp);
    (
        SeriesRow { input: input.clone(), method: method.into(), summary, chunks, plans, trained, duration_secs: secs },
        StepScores { input, method: method.into(), c, series },
    )
}

/// The point-wise metrics of `series` at constant `c`, with the ROC-AUC's interval.
fn summary(series: &[ScoredSeries], c: f64, exp: &Experiment) -> PointwiseSummary {
    let mut summary = summarise(series, c, exp.file.evaluation.min_alarm_steps, exp.file.pointwise.steps);
    summary.roc_auc_interval = Some(feedlab_detector::pointwise::roc_auc_interval(series, &exp.file.evaluation.bootstrap));
    let (f1, false_alarms) = feedlab_detector::pointwise::f1_and_false_alarm_intervals(series, c, &exp.file.evaluation.bootstrap);
    (summary.f1_interval, summary.false_alarm_interval) = (Some(f1), Some(false_alarms));
    summary
}

/// The steps an external detector scores in a point-wise study: every step of every
/// test series (one fold, 0).
pub fn expected_steps(dataset: &SeriesDataset) -> Expected {
    Expected {
        folds: 1,
        executions: dataset.of_set(TEST_SET).map(|s| ((0, s.series_id), s.time_s.clone())).collect(),
        calibrates: BTreeMap::new(),
    }
}

/// The folds file of a point-wise study: one fold that trains on the training series
/// (anomaly-free by import's definition) and tests the test series.
pub fn fold_rows(dataset: &SeriesDataset) -> Vec<FoldRow> {
    let row = |role, s: &Series| FoldRow {
        fold: 0,
        held_out_participant: None,
        role,
        execution_id: s.series_id,
        participant_id: None,
        calibrates: None,
    };
    dataset.of_set(TRAIN_SET).map(|s| row(Role::Train, s)).chain(dataset.of_set(TEST_SET).map(|s| row(Role::Test, s))).collect()
}

/// The rows of the external methods: each detector alarms where its margin (less its own
/// threshold, when it gave one) is above 0, as a per-file fit of ours does.
fn external_rows(external: &[External], dataset: &SeriesDataset, exp: &Experiment) -> Result<Vec<(SeriesRow, StepScores)>> {
    let mut out = Vec::new();
    if external.is_empty() {
        return Ok(out);
    }
    let expected = expected_steps(dataset);
    for x in external {
        let scores = feedlab_dataset::external_scores::read(&x.path, &expected).with_context(|| format!("the scores of `{}`", x.name))?;
        let series: Vec<ScoredSeries> = dataset
            .of_set(TEST_SET)
            .filter_map(|s| scores.margins.get(&(0, s.series_id)).map(|m| ScoredSeries::of(s, m.clone())))
            .collect();
        let summary = summary(&series, 0.0, exp);
        let method = MethodId::External(x.name.clone());
        out.push((
            SeriesRow {
                input: x.input.clone(),
                method: method.clone(),
                summary,
                chunks: (0, 0),
                plans: Vec::new(),
                trained: Vec::new(),
                duration_secs: 0.0,
            },
            StepScores { input: x.input.clone(), method, c: 0.0, series },
        ));
    }
    Ok(out)
}

/// What every method of a study reads: the inputs, the series (standardised, and one
/// whitened copy per input when `whiten` is on) and the methods' settings.
struct Prepared {
    inputs: Vec<ChannelSet>,
    drifting: Vec<DriftingChannel>,
    normalisation: NormalisationReport,
    standardised: Vec<Series>,
    whitened: Vec<Vec<Series>>,
    settings: MethodSettings,
}

impl Prepared {
    fn new(exp: &Experiment, dataset: &SeriesDataset) -> Result<Prepared> {
        let names = dataset.manifest.channel_names();
        let (standardised, normalisation) = normalise(&dataset.series, exp.file.pointwise.normalise);
        let (all, drifting) = all_but_drifting(dataset, &names, &exp.file.pointwise)?;
        let mut inputs = Vec::new();
        for spec in &exp.file.inputs {
            let spec = spec.trim();
            inputs.push(if spec.is_empty() || spec == "all" {
                all.clone()
            } else {
                ChannelSet::of_columns(spec, &names).context("inputs")?
            });
        }
        // Whitening mixes the channels it is given, so each input gets its own.
        let whitened: Vec<Vec<Series>> = if exp.file.pointwise.whiten {
            inputs.iter().map(|input| whiten(&standardised, &input.columns(), &normalisation)).collect()
        } else {
            Vec::new()
        };
        let p = &exp.file.pointwise;
        let mut settings = MethodSettings { lstm_vae: exp.file.lstm_vae.clone(), baselines: exp.file.baselines.clone() };
        settings.lstm_vae.model.steps = p.steps;
        settings.baselines.steps = p.steps;
        settings.baselines.random_per_step = true;
        Ok(Prepared { inputs, drifting, normalisation, standardised, whitened, settings })
    }

    /// The training and test series of each input's data (one entry unless whitened).
    fn data(&self) -> Vec<(Vec<&Series>, Vec<&Series>)> {
        if self.whitened.is_empty() { vec![split(&self.standardised)] } else { self.whitened.iter().map(|w| split(w)).collect() }
    }
}

/// Each (input, method) with its parts.
type Grouped = Vec<((String, Method), Vec<Part>)>;

/// Every (input, method)'s parts, in the order of the work list: every method fitted on
/// every input (once per test file with `fit = "per-series"`), c chosen, test series
/// scored.
fn fit_all(prep: &Prepared, exp: &Experiment, jobs: usize) -> Result<Grouped> {
    let data = prep.data();
    let (train, test) = (&data[0].0, &data[0].1);
    if train.is_empty() {
        anyhow::bail!("{}: no training series to fit on", exp.dataset.display());
    }
    let files: Vec<Option<String>> = match exp.file.pointwise.fit {
        Fit::Pooled => vec![None],
        Fit::PerSeries => {
            let mut files: Vec<String> = test.iter().map(|s| s.file.clone()).collect();
            files.dedup();
            let without: Vec<&str> = files.iter().filter(|f| !train.iter().any(|s| &s.file == *f)).map(String::as_str).collect();
            if !without.is_empty() {
                anyhow::bail!(
                    "fit = \"per-series\" fits a model on each test file's own training rows, and {} of {} have none ({}): import with --train-rows N, or use fit = \"pooled\"",
                    without.len(),
                    files.len(),
                    without.join(", ")
                );
            }
            files.into_iter().map(Some).collect()
        }
    };
    let mut work = Vec::new();
    for (k, input) in prep.inputs.iter().enumerate() {
        for methods in super::folds::method_groups(&exp.file.methods) {
            for file in &files {
                work.push(Job {
                    input: input.clone(),
                    data: if prep.whitened.is_empty() { 0 } else { k },
                    methods: methods.clone(),
                    file: file.clone(),
                });
            }
        }
    }
    let done = super::pool::run_all(&work, jobs, "models", Job::name, |job, _| {
        run_job(job, &data[job.data].0, &data[job.data].1, exp, &prep.settings)
    })?;
    let mut grouped: Grouped = Vec::new();
    for part in done.into_iter().flatten() {
        let key = (part.input.clone(), part.method);
        match grouped.iter_mut().find(|(k, _)| *k == key) {
            Some((_, parts)) => parts.push(part),
            None => grouped.push((key, vec![part])),
        }
    }
    Ok(grouped)
}

/// The LSTM-VAE of each input (a pooled fit), taken from its parts and saved with the
/// pipeline and the c's both its thresholds got.
fn saved_models(
    grouped: &mut [((String, Method), Vec<Part>)],
    prep: &Prepared,
    exp: &Experiment,
    dataset: &SeriesDataset,
) -> Result<Vec<SavedModel>> {
    let fitted: Vec<(String, Box<LstmVaeDetector>)> = grouped
        .iter_mut()
        .flat_map(|((input, _), parts)| parts.iter_mut().filter_map(|p| p.model.take().map(|m| (input.clone(), m))))
        .collect();
    let c_of = |input: &str, method: Method| {
        grouped
            .iter()
            .find(|((i, m), _)| i == input && *m == method)
            .map(|(_, parts)| PipelineThreshold { c: parts[0].c, scales: parts[0].scales.clone() })
    };
    let mut models = Vec::new();
    for (label, mut detector) in fitted {
        let input = prep.inputs.iter().find(|i| i.label == label).context("a model of an input the study did not read")?;
        detector.pipeline = Some(pipeline_of(
            exp,
            dataset,
            input,
            &prep.normalisation,
            (c_of(&label, Method::LstmVae), c_of(&label, Method::LstmVaeFixed)),
        ));
        models.push(SavedModel { input: label, detector });
    }
    Ok(models)
}

/// One (input, method) of a fit without test series: its c and the chunks it came from.
pub struct FittedThreshold {
    pub method: Method,
    pub c: f64,
    /// Normal training chunks fitted on, and held out to choose c.
    pub chunks: (usize, usize),
}

/// The study's pooled models fitted on a dataset's training series, with their pipelines,
/// without scoring any test series (a dataset may have none): what `feedlab train`
/// deploys from recordings of normal operation only.
pub fn fit_models(exp: &Experiment, dataset: &SeriesDataset) -> Result<(Vec<SavedModel>, Vec<FittedThreshold>, Vec<DriftingChannel>)> {
    if exp.file.pointwise.fit != Fit::Pooled {
        anyhow::bail!("a deployed model is one pooled fit (fit = \"pooled\")");
    }
    let prep = Prepared::new(exp, dataset)?;
    let mut grouped = fit_all(&prep, exp, 1)?;
    let models = saved_models(&mut grouped, &prep, exp, dataset)?;
    let thresholds =
        grouped.iter().map(|((_, method), parts)| FittedThreshold { method: *method, c: parts[0].c, chunks: parts[0].chunks }).collect();
    Ok((models, thresholds, prep.drifting))
}

/// Runs every method on every input of `exp` over `dataset`, with the `external`
/// detectors' scores beside them.
pub fn run(
    exp: &Experiment,
    dataset: &SeriesDataset,
    jobs: usize,
    external: &[External],
) -> Result<(SeriesResults, Vec<StepScores>, Vec<SavedModel>)> {
    // External scores are checked before any model is fitted: a bad file fails at once.
    let theirs = external_rows(external, dataset, exp)?;
    let started = Instant::now();
    let prep = Prepared::new(exp, dataset)?;
    let (train, test) = split(&prep.standardised);
    if train.is_empty() || test.is_empty() {
        anyhow::bail!(
            "{}: a point-wise study needs both training and test series ({} and {}; import test files beside the --train-files, or use --train-rows N; `feedlab train` fits a model on training series alone)",
            dataset.dir.display(),
            train.len(),
            test.len()
        );
    }
    let mut grouped = fit_all(&prep, exp, jobs)?;
    let models = saved_models(&mut grouped, &prep, exp, dataset)?;
    let (rows, scores): (Vec<SeriesRow>, Vec<StepScores>) =
        grouped.into_iter().map(|(_, parts)| assemble(parts, exp)).chain(theirs).unzip();
    let versions = BTreeMap::from([
        ("feedlab".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("burn".to_string(), "0.22.1".to_string()),
        ("burn_backend".to_string(), feedlab_detector::backend::name().to_string()),
        ("linfa-svm".to_string(), "0.8.1".to_string()),
        ("dataset_generator".to_string(), dataset.manifest.generator.clone()),
    ]);
    let samples = |ss: &[&Series]| ss.iter().map(|s| s.len()).sum::<usize>();
    let results = SeriesResults {
        experiment: exp.file.name.clone(),
        versions,
        dataset: SeriesDatasetInfo {
            path: exp.dataset.display().to_string(),
            channels: dataset.manifest.channel_names(),
            sample_rate_hz: dataset.manifest.sample_rate_hz,
            series: (train.len(), test.len()),
            samples: (samples(&train), samples(&test)),
            anomalous_samples: test.iter().map(|s| s.anomalous.iter().filter(|&&a| a).count()).sum(),
            segments: test.iter().map(|s| s.segments().len()).sum(),
            content_sha256: dataset.manifest.content_sha256.clone(),
        },
        config: exp.file.clone(),
        normalisation: prep.normalisation,
        drifting: prep.drifting,
        rows,
        duration_secs: started.elapsed().as_secs_f64(),
    };
    Ok((results, scores, models))
}
