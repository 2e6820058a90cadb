//! `feedlab`: generate simulated feeding datasets, inspect them, and train and run
//! anomaly detectors on them.

mod canvas;
mod commands;
mod experiment;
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
        #[arg(long, default_value_t = default_jobs())]
        jobs: usize,
        /// Replace an existing output folder.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        record: recording::RecordArgs,
    },
    /// Replay one execution of a dataset into a Rerun recording (re-simulated for the 3D
    /// scene); opens a viewer unless --save or --connect says otherwise.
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
    /// Train the LSTM-VAE detector on a dataset's normal executions.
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
        /// Detector config TOML (sections [model], [training], [threshold]); defaults otherwise.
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
    /// line or `reset` starts a new execution), one line per step on stdout.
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
    },
    /// Run a study (e.g. the paper's Table I): every leave-one-person-out fold of every
    /// method on every input; writes tables, ROC pictures and results.json.
    Experiment {
        /// Experiment TOML file.
        file: PathBuf,
        /// Results folder (default out/experiments/NAME); finished folds there are reused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Folds run in parallel.
        #[arg(long, default_value_t = default_jobs())]
        jobs: usize,
        #[command(flatten)]
        record: recording::RecordArgs,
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
        #[arg(long, default_value_t = default_jobs())]
        jobs: usize,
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

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Generate { scenario, out, seed, jobs, force, record } => {
            commands::generate::run(&scenario, &out, seed, jobs, force, &record)
        }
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
        Command::Detect { model, fixed, c } => commands::detect::run(&model, fixed, c),
        Command::Experiment { file, out, jobs, record } => commands::experiment::command(&file, out.as_deref(), jobs, &record),
        Command::Regress { baseline, tolerance, experiment, results, out, jobs } => {
            commands::regress::run(&baseline, tolerance, experiment.as_deref(), results.as_deref(), out.as_deref(), jobs)
        }
        Command::Inspect { dir, plot, raw } => commands::inspect::run(&dir, plot.as_deref(), raw),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
