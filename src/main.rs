//! `feedlab`: generate simulated feeding datasets and inspect them.

mod canvas;
mod commands;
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
        #[command(flatten)]
        record: recording::RecordArgs,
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
        Command::View { dir, execution, scenario, record } => {
            commands::view::run(&dir, execution, scenario.as_deref(), &record)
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
