//! `feedlab train`: dataset (simulated or imported) → fitted LSTM-VAE checkpoint.

use crate::experiment::config::Experiment;
use crate::experiment::series_study::SavedModel;
use anyhow::{Context, Result};
use feedlab_dataset::Execution;
use feedlab_dataset::selection::Selection;
use feedlab_dataset::series::{SeriesDataset, TEST_SET, TRAIN_SET};
use feedlab_dataset::series_store;
use feedlab_dataset::store::{self, Kind, Reader};
use feedlab_detector::channels::{ChannelSet, RawWindow};
use feedlab_detector::drift::DriftingChannel;
use feedlab_detector::lstm_vae::{LstmVaeConfig, LstmVaeDetector};
use feedlab_detector::method::Method;
use feedlab_detector::window_source::NormalWindows;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

/// Which executions of a dataset a command uses.
/// Which executions of a dataset a command uses, read part by part (only they are held).
pub fn executions_of_set(dir: &Path, set: &str) -> Result<Vec<Execution>> {
    let reader = open_set(dir, set)?;
    reader.select(|e| in_set(e, set)).with_context(|| format!("reading the dataset {}", dir.display()))
}

fn in_set(e: &Execution, set: &str) -> bool {
    set == "all" || e.info.set == set
}

/// The dataset at `dir`, opened, if its manifest counts executions in `set`.
fn open_set(dir: &Path, set: &str) -> Result<Reader> {
    let reader = Reader::open(dir).with_context(|| format!("reading the dataset {}", dir.display()))?;
    let per_set = &reader.manifest.counts.per_set;
    if reader.manifest.counts.executions == 0 || (set != "all" && !per_set.contains_key(set)) {
        anyhow::bail!("{}: no execution in set `{set}` (sets: {:?})", dir.display(), per_set.keys().collect::<Vec<_>>());
    }
    Ok(reader)
}

/// Reads a detector configuration TOML (sections `[model]`, `[training]`, `[threshold]`),
/// and whether it names `[model] steps` (a series model's chunk length then; otherwise
/// the point-wise study's).
fn read_config(path: &Path) -> Result<(LstmVaeConfig, bool)> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let config = toml::from_str(&text).with_context(|| format!("{}: malformed detector config", path.display()))?;
    let names_steps = text.parse::<toml::Table>().ok().and_then(|t| t.get("model")?.get("steps").map(|_| ())).is_some();
    Ok((config, names_steps))
}

pub struct TrainArgs<'a> {
    pub data: &'a Path,
    pub set: &'a str,
    pub pretrain: Option<&'a Path>,
    pub pretrain_set: &'a str,
    pub channels: &'a str,
    pub config: Option<&'a Path>,
    pub out: &'a Path,
    pub force: bool,
}

/// What a detector is trained on.
struct Training {
    /// Normal training sequences.
    train: Vec<RawWindow>,
    /// The participant of each (feeding data; empty for series, which have no people).
    people: Vec<u32>,
    /// The pre-training executions, read part by part when the model pre-trains.
    pretrain: Selection,
    channels: ChannelSet,
}

/// The normal training (and pre-training) sequences of a simulated dataset, and their
/// channels: each normal execution's feeding window.
fn training_windows(args: &TrainArgs) -> Result<Training> {
    let channels = ChannelSet::parse(args.channels)?;
    // Part by part: what is kept is each normal training execution's feeding window.
    let reader = open_set(args.data, args.set)?;
    let (mut train, mut people) = (Vec::new(), Vec::new());
    for part in reader.parts() {
        for e in part.with_context(|| format!("reading the dataset {}", args.data.display()))? {
            if in_set(&e, args.set) && !e.label.is_anomalous() {
                train.push(channels.window(&e)?);
                people.push(e.info.participant_id);
            }
        }
    }
    let pretrain = match args.pretrain {
        Some(dir) => {
            let set = args.pretrain_set;
            Selection::of(open_set(dir, set)?, |e| in_set(e, set)).with_context(|| format!("reading the dataset {}", dir.display()))?
        }
        None => Selection::empty(),
    };
    Ok(Training { train, people, pretrain, channels })
}

pub fn run(args: &TrainArgs) -> Result<()> {
    let (config, names_steps) = match args.config {
        Some(path) => read_config(path)?,
        None => (LstmVaeConfig::default(), false),
    };
    let config = config.check()?;
    // Refused before any work: an existing folder is replaced only with --force, and
    // only when it is one of ours.
    feedlab_dataset::atomic::check_target(args.out, args.force, &feedlab_detector::lstm_vae::checkpoint::CHECKPOINT)?;
    // An unreadable folder takes the feeding path, whose errors name what is missing.
    if store::kind(args.data).is_ok_and(|k| k == Kind::Series) {
        return train_series(args, (*config).clone(), names_steps);
    }
    let Training { train, people, pretrain, channels } = training_windows(args)?;
    let bar = ProgressBar::new(config.training.max_epochs as u64).with_style(
        ProgressStyle::with_template("{spinner} {prefix} epoch {pos} (at most {len}), {msg}, {elapsed}")
            .context("progress bar template")?,
    );
    let mut stage = String::new();
    let mut on_epoch = |e: &feedlab_detector::lstm_vae::training::EpochReport| {
        if e.stage != stage {
            stage = e.stage.clone();
            bar.set_prefix(stage.clone());
        }
        bar.set_position(e.epoch as u64);
        bar.set_message(format!("loss {:.1} train / {:.1} valid, {:.2} s/epoch", e.train_loss, e.valid_loss, e.duration_secs));
    };
    let pretrain = NormalWindows { executions: &pretrain, channels: &channels };
    let mut detector = LstmVaeDetector::fit_windows(&train, &pretrain, &channels, (*config).clone(), &mut on_epoch)?;
    let mut distinct = people.clone();
    distinct.sort_unstable();
    distinct.dedup();
    let groups = config.threshold.cross_fit_groups;
    let mut not_across = None;
    if groups >= 2 && distinct.len() >= 2 {
        // Too little data for a model per group is no reason to refuse the checkpoint:
        // it keeps the within-people c and says so below.
        match detector.calibrate_across_people(&train, &people, &pretrain, groups, &mut on_epoch) {
            Err(feedlab_detector::error::DetectorError::NotEnoughData(why)) => not_across = Some(why),
            other => other?,
        }
    }
    bar.finish_and_clear();
    detector.save(args.out, args.force)?;

    let r = &detector.report;
    for s in &r.stages {
        println!(
            "{}: {} sequences ({} validation), {} epochs, best epoch {} (validation loss {:.2}){}",
            s.stage,
            s.train_sequences,
            s.valid_sequences,
            s.epochs.len(),
            s.best_epoch,
            s.best_valid_loss,
            if s.stopped_early { ", stopped early" } else { ", reached max_epochs" }
        );
    }
    let (weights, early, svr, calibration) = r.split;
    println!(
        "normal training sequences: {weights} for the weights, {early} for early stopping, {svr} for the SVR, {calibration} for c (disjoint)"
    );
    let (fitted, available) = r.svr_points;
    if fitted < available {
        println!("state-based threshold: SVR fitted on {fitted} of {available} held-out steps (subsampled; threshold.svr_max_points)");
    } else {
        println!("state-based threshold: SVR fitted on {fitted} held-out steps");
    }
    let c = &detector.calibration;
    match &c.across_people {
        Some(a) => println!(
            "calibrated c: {:.3} (state-based), {:.3} (fixed), for at most {:.0}% false alarms on a new person: chosen on {} executions of {} people in {} groups, each scored by a model fitted without it (within-people c was {:.3}, {:.3})",
            c.c_state_based,
            c.c_fixed,
            c.target_false_alarm_rate * 100.0,
            c.executions,
            a.people,
            a.groups,
            a.within.0,
            a.within.1
        ),
        None => println!(
            "calibrated c: {:.3} (state-based), {:.3} (fixed), for at most {:.0}% false alarms on {} held-out calibration sequences of the training people{}",
            c.c_state_based,
            c.c_fixed,
            c.target_false_alarm_rate * 100.0,
            c.executions,
            match &not_across {
                Some(why) => format!(" (not chosen across people, so a new person may see more: {why})"),
                None if !distinct.is_empty() && groups == 0 => " (threshold.cross_fit_groups = 0: a new person may see more)".to_string(),
                None => String::new(),
            }
        ),
    }
    println!(
        "model: {} ({} channels: {}, backend {}, {:.1} s)",
        args.out.display(),
        channels.len(),
        channels.label,
        r.backend,
        r.duration_secs
    );
    Ok(())
}

/// `train` on an imported series dataset: the LSTM-VAE a point-wise study fits (one model
/// on every training series, c on their later held-out chunks, the default scales and
/// drift rule), saved with the study's pipeline, so `detect` and `score` on it alarm per
/// step as the study measured. The chunk length is the config's `[model] steps` when it
/// names one, else the study's default.
fn train_series(args: &TrainArgs, config: LstmVaeConfig, names_steps: bool) -> Result<()> {
    if args.pretrain.is_some() {
        anyhow::bail!("--pretrain: pre-training reads simulated feeding datasets; {} is an imported series dataset", args.data.display());
    }
    if args.set != "all" && args.set != TRAIN_SET {
        anyhow::bail!(
            "--set {}: a series model learns from the dataset's training series (set `{TRAIN_SET}`, the default) and chooses c on their later rows",
            args.set
        );
    }
    // The feeding default `raw17` means "every channel" on imported data.
    let spec = if args.channels == "raw17" { "all" } else { args.channels };
    let mut exp = Experiment::for_dataset(args.data, vec![Method::LstmVae, Method::LstmVaeFixed], vec![spec.to_string()])?;
    if names_steps {
        exp.file.pointwise.steps = config.model.steps;
        exp.file.pointwise.check().context("[model] steps as the chunk length")?;
    }
    exp.file.lstm_vae = config;
    let dataset = series_store::read(args.data).with_context(|| format!("reading the dataset {}", args.data.display()))?;
    let (saved, drifting) = fit_series(&exp, &dataset)?;
    let p = &exp.file.pointwise;
    let saved = saved.into_iter().next().context("the point-wise fit saved no model")?;
    saved.detector.save(args.out, args.force)?;
    for d in &drifting {
        println!(
            "left out of `all`: {} (its training rows drift by {:.2} standard deviations; --channels names channels to keep them)",
            d.channel, d.rise_sd
        );
    }
    let pipeline = saved.detector.pipeline.as_ref().context("the point-wise fit saved no pipeline")?;
    println!(
        "model: {} ({} channels: {}; the point-wise pipeline: margins at time scales {:?}, `feedlab detect --model {}` streams {})",
        args.out.display(),
        saved.detector.channels().len(),
        saved.detector.channels().joined(),
        p.scales(),
        args.out.display(),
        how_a_run_begins(pipeline)
    );
    Ok(())
}

/// The point-wise fit of `exp` on `dataset`, its c per threshold printed: the study's
/// (which also scores the test series) when there are test series, else the fit alone
/// (recordings of normal operation only).
fn fit_series(exp: &Experiment, dataset: &SeriesDataset) -> Result<(Vec<SavedModel>, Vec<DriftingChannel>)> {
    let p = &exp.file.pointwise;
    let c_line = |title: &str, c: f64, (fitted, held_out): (usize, usize)| {
        format!(
            "{title}: c {c:.3} chosen on {held_out} later held-out chunks of {} samples ({fitted} fitted on), for at most {:.1}% false alarms per step",
            p.steps,
            100.0 * (1.0 - p.threshold_quantile)
        )
    };
    // With test series the fit is the point-wise study's, which also scores them; a
    // dataset of recordings of normal operation only is fitted without that.
    Ok(if dataset.of_set(TEST_SET).next().is_some() {
        let (results, _, models) = crate::experiment::series_study::run(exp, dataset, 1, &[])?;
        for row in &results.rows {
            let s = &row.summary;
            println!(
                "{}; on the {} test series: point-wise F1 {:.3}, false-alarm rate {:.3}, ROC-AUC {:.3}",
                c_line(row.method.title(), s.threshold_c, row.chunks),
                results.dataset.series.1,
                s.f1,
                s.false_alarm_rate,
                s.roc_auc
            );
        }
        (models, results.drifting)
    } else {
        let (models, thresholds, drifting) = crate::experiment::series_study::fit_models(exp, dataset)?;
        for t in &thresholds {
            println!("{} (no test series to score)", c_line(t.method.title(), t.c, t.chunks));
        }
        (models, drifting)
    })
}

/// What a stream of `pipeline` expects at a run's start, in words.
fn how_a_run_begins(pipeline: &feedlab_detector::series_pipeline::SeriesPipeline) -> String {
    match (pipeline.per_run, pipeline.training_rows) {
        (true, Some(n)) => format!("a run whose first {n} rows are its training rows (each run standardised by its own)"),
        (true, None) => "a run whose first N rows are its training rows (--baseline-rows N; each run standardised by its own)".to_string(),
        (false, Some(n)) if n > 0 => format!("a run whose first {n} rows are its training rows"),
        (false, _) => "a run from its first row".to_string(),
    }
}
