//! `feedlab`: generate simulated feeding datasets or import labelled time series,
//! inspect them, and train, run and compare anomaly detectors on them.

mod commands;
mod experiment;
mod plot;
mod recording;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// A workbench for anomaly detection in robot-assisted feeding.
#[derive(Debug, Parser)]
#[command(name = "feedlab", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate a scenario's feeding executions and write them as a dataset.
    Generate {
        /// Scenario TOML file.
        #[arg(long)]
        scenario: PathBuf,
        /// Output dataset folder (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// Seed; overrides the scenario's.
        #[arg(long)]
        seed: Option<u64>,
        /// Threads; the output is the same whatever the number.
        #[arg(long, default_value_t = default_jobs(), value_parser = parse_jobs)]
        jobs: usize,
        /// Replace an existing output folder.
        #[arg(long)]
        force: bool,
        /// Write in place, keeping the parts an interrupted run finished and skipping
        /// finished shards (a whole generation is merged at the end).
        #[arg(long)]
        resume: bool,
        /// Simulate only shard K of N (K from 0) into --out, in place; run every shard
        /// (any order, any machine, e.g. a Slurm array), then `feedlab merge`.
        #[arg(long, value_name = "K/N")]
        shard: Option<feedlab_dataset::shards::Shard>,
        #[command(flatten)]
        record: recording::RecordArgs,
    },
    /// Complete a dataset generated in shards: check that every shard is there, from the
    /// same scenario, seed and build, and write its manifest.
    Merge {
        /// Dataset folder the shards were written into.
        dir: PathBuf,
    },
    /// Replay one execution of a dataset into a Rerun recording (re-simulated for the 3D
    /// scene); opens a viewer unless --save, --connect or --web says otherwise.
    View {
        /// Dataset folder.
        dir: PathBuf,
        /// Execution id.
        #[arg(long)]
        execution: u32,
        /// The scenario, if it is no longer where the dataset's manifest says.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Also log this trained detector's score, thresholds, latent state and alarm.
        #[arg(long)]
        model: Option<PathBuf>,
        #[command(flatten)]
        record: recording::RecordArgs,
    },
    /// Train the LSTM-VAE detector on a dataset's normal executions (on an imported series
    /// dataset: as a point-wise study fits it, saved with the study's pipeline).
    Train {
        /// Dataset folder.
        #[arg(long)]
        data: PathBuf,
        /// The dataset's set to train on (`all` for every execution).
        #[arg(long, default_value = "train")]
        set: String,
        /// Pre-train on this dataset first (then fine-tune on --data).
        #[arg(long)]
        pretrain: Option<PathBuf>,
        /// The pre-training dataset's set.
        #[arg(long, default_value = "pretrain")]
        pretrain_set: String,
        /// Channels: raw17, features4, or comma-separated names.
        #[arg(long, default_value = "raw17")]
        channels: String,
        /// Detector config TOML (sections `[model]`, `[training]`, `[threshold]`); defaults otherwise.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output checkpoint folder (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing checkpoint.
        #[arg(long)]
        force: bool,
    },
    /// Score a dataset with a trained detector: per-step scores, thresholds, z and alarms.
    Score {
        /// Checkpoint folder.
        #[arg(long)]
        model: PathBuf,
        /// Dataset folder.
        #[arg(long)]
        data: PathBuf,
        /// The dataset's set to score (`all` for every execution).
        #[arg(long, default_value = "all")]
        set: String,
        /// Output Parquet file (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// Also draw the ROC curves and a few executions' scores into this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
        #[command(flatten)]
        record: recording::RecordArgs,
    },
    /// Online detection: CSV observations on stdin (header with channel names; a blank
    /// line or `reset` starts a new execution), one line per step on stdout. A model of
    /// imported series restarts its state every `steps` samples, where `score` cuts the
    /// series, so it never runs longer than the chunks it was trained on.
    Detect {
        /// Checkpoint folder.
        #[arg(long)]
        model: PathBuf,
        /// Use the fixed threshold (c alone) instead of the state-based one.
        #[arg(long)]
        fixed: bool,
        /// The constant c; the checkpoint's calibrated value otherwise.
        #[arg(long, allow_negative_numbers = true)]
        c: Option<f64>,
        /// Adapt c to the person being fed: after their first K executions (which must be
        /// normal; they are monitored at the checkpoint's c), c is re-centred by the
        /// median statistic of those K against the calibration pool's, as the study's
        /// "after k executions" rows measure.
        #[arg(long, value_name = "K")]
        adapt: Option<usize>,
        /// With a point-wise study's model (`OUT/models/INPUT-lstm_vae.model`): the first
        /// N rows of each run (after each `reset`) are its normal training rows, which fit
        /// the run's standardisation and give its relative margins' past, as the study's
        /// training rows of that file did; rows after them are scored. Defaults to the
        /// study's training rows per file when they were all the same.
        #[arg(long, value_name = "N")]
        baseline_rows: Option<usize>,
    },
    /// Run a study (e.g. the paper's Table I): every leave-one-person-out fold of every
    /// method on every input; writes tables, ROC pictures and results.json.
    ///
    /// On an imported series dataset the study is point-wise: every method is fitted on
    /// the training rows and every test step is scored.
    Experiment {
        /// Experiment TOML file.
        #[arg(required_unless_present = "dataset", conflicts_with = "dataset")]
        file: Option<PathBuf>,
        /// Run on this existing dataset instead (e.g. one `feedlab import` wrote), with
        /// default settings.
        #[arg(long, requires = "methods")]
        dataset: Option<PathBuf>,
        /// With --dataset: comma-separated methods (random, nominal_band, osvm, hmm_gp, ae,
        /// encdec_ad, lstm_vae, lstm_vae_fixed, hotelling_t2, pca_t2q).
        #[arg(long, value_delimiter = ',')]
        methods: Vec<String>,
        /// With --dataset: inputs (`all`, or channel lists separated by `;`).
        #[arg(long, value_delimiter = ';')]
        inputs: Vec<String>,
        /// Results folder (default out/experiments/NAME); finished folds there are reused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Folds run in parallel.
        #[arg(long, default_value_t = default_jobs(), value_parser = parse_jobs)]
        jobs: usize,
        /// Run only shard K of N (K from 0) of the folds into the results folder's fold
        /// cache (e.g. a Slurm array task); a later run without --shard finds them all
        /// and writes the report.
        #[arg(long, value_name = "K/N")]
        shard: Option<feedlab_dataset::shards::Shard>,
        #[command(flatten)]
        record: recording::RecordArgs,
    },
    /// Write a study's folds (which executions each fold trains on, pre-trains on and
    /// tests, then each fold's cross-fits, whose scores choose its c) as Parquet, for a
    /// detector outside feedlab; the data stays in the dataset.
    Folds {
        /// Experiment TOML file (a feeding study).
        file: PathBuf,
        /// Output Parquet file (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// Threads, if the dataset must be generated first.
        #[arg(long, default_value_t = default_jobs(), value_parser = parse_jobs)]
        jobs: usize,
    },
    /// Put external detectors' per-step margins through a study's protocol beside our
    /// methods: one report, one results.json (`feedlab regress --results` gates it).
    Evaluate {
        /// Experiment TOML file (a feeding study).
        file: PathBuf,
        /// NAME=SCORES.parquet, once per external method (columns fold, execution_id,
        /// time_s, margin, and optionally threshold).
        #[arg(long, required = true, value_name = "NAME=FILE")]
        scores: Vec<commands::evaluate::ScoresArg>,
        /// The input whose table the external methods join (default: the first).
        #[arg(long)]
        input: Option<String>,
        /// Results folder (default out/experiments/NAME); finished folds there are reused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Folds run in parallel.
        #[arg(long, default_value_t = default_jobs(), value_parser = parse_jobs)]
        jobs: usize,
        #[command(flatten)]
        record: recording::RecordArgs,
    },
    /// Re-draw a study's report (table.md, results.csv, pictures) from its results.json,
    /// e.g. after a newer feedlab improved the report; nothing is re-run.
    Report {
        /// The study's results.json.
        results: PathBuf,
        /// Folder to write into (default: the results file's folder).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Exit non-zero when any AUC of a results file fell below a baseline's.
    Regress {
        /// Baseline results.json.
        #[arg(long)]
        baseline: PathBuf,
        /// Allowed drop.
        #[arg(long, default_value_t = 0.01)]
        tolerance: f64,
        /// Re-run this experiment and compare its results.
        #[arg(long, conflicts_with = "results")]
        experiment: Option<PathBuf>,
        /// Compare this results.json instead of re-running.
        #[arg(long)]
        results: Option<PathBuf>,
        /// Results folder of the re-run.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Folds run in parallel.
        #[arg(long, default_value_t = default_jobs(), value_parser = parse_jobs)]
        jobs: usize,
    },
    /// Import labelled time series (CSV with any delimiter, or Parquet; one execution or
    /// one continuous series per file) as a dataset every detector command reads.
    Import {
        /// Input files (`.parquet`/`.pq` read as Parquet, anything else as CSV).
        #[arg(long, num_args = 1.., required = true)]
        input: Vec<PathBuf>,
        /// Output dataset folder (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// CSV delimiter (default: sniffed from the header line among , ; tab |).
        #[arg(long)]
        delimiter: Option<char>,
        /// Time column: seconds, or ISO 8601 datetimes (default: rows 1/rate apart).
        #[arg(long)]
        time_column: Option<String>,
        /// Signal columns, comma-separated (default: every numeric column other than
        /// time, label and change point).
        #[arg(long)]
        signals: Option<String>,
        /// Label column, 0/1 per row (anomaly-free training files may lack it).
        #[arg(long, default_value = "label")]
        label_column: String,
        /// Change-point column, 0/1 per row.
        #[arg(long)]
        change_point_column: Option<String>,
        /// Sampling rate, Hz (default: the first file's median rate; 1 Hz without a time
        /// column). Unevenly sampled files are resampled to it.
        #[arg(long)]
        rate_hz: Option<f64>,
        /// Glob of anomaly-free training files (matched against the path and the file
        /// name); the other files are test data. With no other file the dataset is
        /// training series only: `feedlab train` fits a model on it.
        #[arg(long, conflicts_with = "train_rows")]
        train_files: Option<String>,
        /// The first N rows of every file are training data, the rest test data.
        #[arg(long)]
        train_rows: Option<usize>,
        /// Replace an existing output folder.
        #[arg(long)]
        force: bool,
    },
    /// Print counts per participant and label, and per-channel ranges, of a dataset.
    Inspect {
        /// Dataset folder.
        dir: PathBuf,
        /// Also draw each anomaly type's example over the nominal band into this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Plot the 17 raw signals instead of the 4 features.
        #[arg(long, requires = "plot")]
        raw: bool,
    },
}

fn experiment_target<'a>(
    file: Option<&'a std::path::Path>,
    dataset: Option<&'a std::path::Path>,
    methods: &[String],
    inputs: Vec<String>,
) -> anyhow::Result<commands::experiment::Target<'a>> {
    match (file, dataset) {
        (Some(f), _) => Ok(commands::experiment::Target::File(f)),
        (None, Some(dir)) => {
            let methods = methods.iter().map(|m| m.trim().parse()).collect::<Result<Vec<_>, _>>()?;
            Ok(commands::experiment::Target::Dataset { dir, methods, inputs })
        }
        (None, None) => anyhow::bail!("give an experiment file or --dataset"),
    }
}

/// `--jobs`: a whole number of threads, at least 1.
fn parse_jobs(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("not a whole number of threads ({e})")),
    }
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn main() -> ExitCode {
    feedlab_detector::backend::keep_freed_memory();
    let cli = Cli::parse();
    // On SIGINT or SIGTERM destructors do not run: remove what this run was staging, so
    // an interrupted run leaves nothing half-written behind.
    // The handler writes with `writeln!`, not `eprintln!`: standard error may be a pipe
    // nobody reads any more, and a panic here would leave the process running.
    if let Err(e) = ctrlc::set_handler(|| {
        use std::io::Write;
        if recording::web::stop() {
            let _ = writeln!(std::io::stderr(), "stopped the web viewer");
            std::process::exit(0);
        }
        let removed = feedlab_dataset::staging::remove_active();
        let _ = writeln!(std::io::stderr(), "interrupted: removed {removed} half-written output(s)");
        std::process::exit(130);
    }) {
        eprintln!("warning: no signal handler ({e}); an interrupted run may leave a staging folder, which the next run removes");
    }
    let result = match cli.command {
        Command::Generate { scenario, out, seed, jobs, force, resume, shard, record } => {
            commands::generate::run(&commands::generate::GenerateArgs {
                scenario: &scenario,
                scenario_text: None,
                out: &out,
                seed,
                jobs,
                force,
                resume,
                shard,
                record: &record,
            })
        }
        Command::Merge { dir } => commands::merge::run(&dir),
        Command::View { dir, execution, scenario, model, record } => {
            commands::view::run(&dir, execution, scenario.as_deref(), model.as_deref(), &record)
        }
        Command::Train { data, set, pretrain, pretrain_set, channels, config, out, force } => {
            commands::train::run(&commands::train::TrainArgs {
                data: &data,
                set: &set,
                pretrain: pretrain.as_deref(),
                pretrain_set: &pretrain_set,
                channels: &channels,
                config: config.as_deref(),
                out: &out,
                force,
            })
        }
        Command::Score { model, data, set, out, plot, record } => commands::score::run(&model, &data, &set, &out, plot.as_deref(), &record),
        Command::Detect { model, fixed, c, adapt, baseline_rows } => commands::detect::run(&model, fixed, c, adapt, baseline_rows),
        Command::Experiment { file, dataset, methods, inputs, out, jobs, shard, record } => {
            experiment_target(file.as_deref(), dataset.as_deref(), &methods, inputs)
                .and_then(|target| commands::experiment::command(target, out.as_deref(), jobs, shard, &record))
        }
        Command::Folds { file, out, jobs } => commands::folds::run(&file, &out, jobs),
        Command::Evaluate { file, scores, input, out, jobs, record } => {
            commands::evaluate::run(&file, &scores, input.as_deref(), out.as_deref(), jobs, &record)
        }
        Command::Report { results, out } => commands::report::run(&results, out.as_deref()),
        Command::Regress { baseline, tolerance, experiment, results, out, jobs } => {
            commands::regress::run(&baseline, tolerance, experiment.as_deref(), results.as_deref(), out.as_deref(), jobs)
        }
        Command::Import {
            input,
            out,
            delimiter,
            time_column,
            signals,
            label_column,
            change_point_column,
            rate_hz,
            train_files,
            train_rows,
            force,
        } => commands::import::run(&commands::import::ImportArgs {
            inputs: &input,
            out: &out,
            delimiter,
            time_column: time_column.as_deref(),
            signals: signals.as_deref(),
            label_column: &label_column,
            change_point_column: change_point_column.as_deref(),
            rate_hz,
            train_files: train_files.as_deref(),
            train_rows,
            force,
        }),
        Command::Inspect { dir, plot, raw } => commands::inspect::run(&dir, plot.as_deref(), raw),
    };
    // With --web the recording is served once the work is done, until Ctrl-C.
    let result = result.and_then(|()| recording::web::serve_until_stopped());
    recording::web::stop();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
