//! `feedlab train`: dataset → fitted LSTM-VAE checkpoint.

use anyhow::{Context, Result};
use feedlab_dataset::Execution;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::lstm_vae::{LstmVaeConfig, LstmVaeDetector};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

/// Which executions of a dataset a command uses.
pub fn executions_of_set(dir: &Path, set: &str) -> Result<Vec<Execution>> {
    let dataset = feedlab_dataset::store::read(dir).with_context(|| format!("reading the dataset {}", dir.display()))?;
    let chosen: Vec<Execution> = dataset.executions.into_iter().filter(|e| set == "all" || e.info.set == set).collect();
    if chosen.is_empty() {
        anyhow::bail!("{}: no execution in set `{set}` (sets: {:?})", dir.display(), dataset.manifest.counts.per_set.keys().collect::<Vec<_>>());
    }
    Ok(chosen)
}

/// Reads a detector configuration TOML (sections `[model]`, `[training]`, `[threshold]`).
fn read_config(path: &Path) -> Result<LstmVaeConfig> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("{}: malformed detector config", path.display()))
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

pub fn run(args: &TrainArgs) -> Result<()> {
    let channels = ChannelSet::parse(args.channels)?;
    let config = match args.config {
        Some(path) => read_config(path)?,
        None => LstmVaeConfig::default(),
    };
    let config = config.check()?;
    if args.out.exists() && !args.force {
        anyhow::bail!("{} already exists (pass --force to replace it)", args.out.display());
    }
    let train = executions_of_set(args.data, args.set)?;
    let pretrain = match args.pretrain {
        Some(dir) => executions_of_set(dir, args.pretrain_set)?,
        None => Vec::new(),
    };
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
    let detector = LstmVaeDetector::fit(&train, &pretrain, &channels, (*config).clone(), &mut on_epoch)?;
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
    let (fitted, available) = r.svr_points;
    if fitted < available {
        println!("state-based threshold: SVR fitted on {fitted} of {available} validation steps (subsampled; threshold.svr_max_points)");
    } else {
        println!("state-based threshold: SVR fitted on {fitted} validation steps");
    }
    let c = &detector.calibration;
    println!(
        "calibrated c: {:.3} (state-based), {:.3} (fixed), for at most {:.0}% false alarms on {} validation executions",
        c.c_state_based,
        c.c_fixed,
        c.target_false_alarm_rate * 100.0,
        c.executions
    );
    println!("model: {} ({} channels: {}, backend {}, {:.1} s)", args.out.display(), channels.len(), channels.label, r.backend, r.duration_secs);
    Ok(())
}
