//! `feedlab import`: labelled CSV or Parquet time series → a series dataset folder.

use anyhow::{Context, Result};
use feedlab_dataset::import::{ImportParams, Split, import};
use feedlab_dataset::series_store;
use std::path::{Path, PathBuf};

/// `feedlab import`'s options, as parsed.
pub struct ImportArgs<'a> {
    pub inputs: &'a [PathBuf],
    pub out: &'a Path,
    pub delimiter: Option<char>,
    pub time_column: Option<&'a str>,
    pub signals: Option<&'a str>,
    pub label_column: &'a str,
    pub change_point_column: Option<&'a str>,
    pub rate_hz: Option<f64>,
    pub train_files: Option<&'a str>,
    pub train_rows: Option<usize>,
    pub force: bool,
}

pub fn run(args: &ImportArgs) -> Result<()> {
    let split = match (args.train_files, args.train_rows) {
        (Some(glob), None) => Split::TrainFiles(glob.to_string()),
        (None, Some(n)) => Split::TrainRows(n),
        _ => anyhow::bail!("say which rows are normal training data: --train-files GLOB or --train-rows N (one of them)"),
    };
    // Refused before any work: an existing folder is replaced only with --force, and
    // only when it is one of ours.
    feedlab_dataset::atomic::check_target(args.out, args.force, &feedlab_dataset::store::SERIES_DATASET)?;
    let params = ImportParams {
        inputs: args.inputs.to_vec(),
        delimiter: args.delimiter,
        time_column: args.time_column.map(str::to_string),
        signals: args.signals.map(|s| s.split(',').map(|n| n.trim().to_string()).filter(|n| !n.is_empty()).collect()),
        label_column: args.label_column.to_string(),
        change_point_column: args.change_point_column.map(str::to_string),
        rate_hz: args.rate_hz,
        split,
    };
    let dataset = import(&params.check()?)?;
    let manifest = series_store::write(args.out, &dataset, args.force).with_context(|| format!("writing {}", args.out.display()))?;
    let c = &manifest.counts;
    println!(
        "imported {} files into {}: {} series, {} samples at {} Hz ({} anomalous in {} segments), {} channels: {}",
        manifest.inputs.len(),
        args.out.display(),
        c.series,
        c.samples,
        manifest.sample_rate_hz,
        c.anomalous_samples,
        c.segments,
        manifest.channels.len(),
        manifest.channel_names().join(",")
    );
    for (set, n) in &c.samples_per_set {
        println!("  {set}: {n} samples");
    }
    Ok(())
}
