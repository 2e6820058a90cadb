//! `feedlab generate`: scenario → simulated executions → dataset folder, written part by
//! part as the executions finish (memory stays flat however many there are), in one
//! process or as shards of a generation split across processes and machines.

use super::generate_parts::{Producer, Summary};
use crate::recording::{RecordArgs, execution as rec_execution};
use anyhow::{Context, Result};
use feedlab_dataset::shards::{self, Generation, Shard, ShardRecord};
use feedlab_dataset::staging::WriteLock;
use feedlab_sim::{Scenario, Scene, generate, population};
use std::path::Path;
use std::time::Instant;

/// What `feedlab generate` was asked to do.
pub struct GenerateArgs<'a> {
    pub scenario: &'a Path,
    /// The scenario's text when it is not the file's (an ablation's derived scenario,
    /// anchored at `scenario` for its relative paths).
    pub scenario_text: Option<&'a str>,
    pub out: &'a Path,
    pub seed: Option<u64>,
    pub jobs: usize,
    /// Replace an existing dataset (whole generations only).
    pub force: bool,
    /// Keep what an interrupted run finished and skip finished shards.
    pub resume: bool,
    /// Only this shard, into `out` in place.
    pub shard: Option<Shard>,
    pub record: &'a RecordArgs,
}

impl GenerateArgs<'_> {
    /// The plain case: the whole scenario in one process, replacing nothing.
    pub fn whole<'a>(scenario: &'a Path, out: &'a Path, jobs: usize, record: &'a RecordArgs) -> GenerateArgs<'a> {
        GenerateArgs { scenario, scenario_text: None, out, seed: None, jobs, force: false, resume: false, shard: None, record }
    }
}

pub fn run(args: &GenerateArgs) -> Result<()> {
    let mut scenario = match args.scenario_text {
        Some(text) => Scenario::parse(args.scenario, text)?,
        None => Scenario::load(args.scenario)?,
    };
    if let Some(seed) = args.seed {
        scenario.file.seed = seed;
    }
    if args.force && (args.resume || args.shard.is_some()) {
        anyhow::bail!(
            "--force replaces a whole dataset: it does not go with --shard or --resume, which add to one (one shard must never delete another's work)"
        );
    }
    let out = args.out;
    let in_place = args.resume || args.shard.is_some();
    if !in_place {
        // Refused before any work: an existing folder is replaced only with --force, and
        // only when it is one of ours.
        feedlab_dataset::atomic::check_target(out, args.force, &feedlab_dataset::store::FEEDING_DATASET)?;
    }
    let scene = Scene::for_scenario(&scenario)?;
    let population = population::Population::new(&scenario);
    let program = crate::experiment::code::identity()?.to_string();
    let source = generate::source(&scenario);
    let recording = args.record.open(rec_execution::blueprint(0, false))?;
    let producer = Producer { population: &population, scene: &scene, jobs: args.jobs, recording: recording.as_ref() };
    let started = Instant::now();
    let summary = if in_place {
        prepare_in_place(out)?;
        // A resumed whole generation keeps the N it was started with.
        let count = match args.shard {
            Some(shard) => shard.count,
            None => Generation::read(out)?.map_or(1, |g| g.shards),
        };
        let generation = Generation::new(source, program, population.len(), count);
        let wanted: Vec<Shard> = args.shard.map_or_else(|| Shard::all(count).collect(), |s| vec![s]);
        let summary = run_shards(out, &generation, &wanted, args, &producer)?;
        if args.shard.is_none() {
            shards::merge(out).with_context(|| format!("merging {}", out.display()))?;
        }
        summary
    } else {
        let generation = Generation::new(source, program, population.len(), 1);
        let mut summary = Summary::default();
        feedlab_dataset::atomic::write_dir(out, args.force, &feedlab_dataset::store::FEEDING_DATASET, |staging| -> Result<()> {
            generation.claim(staging, "this run")?;
            let record = producer.shard(staging, Shard { index: 0, count: 1 }, &generation, &mut summary)?;
            summary.counts = record.counts;
            shards::merge(staging)?;
            Ok(())
        })
        .with_context(|| format!("writing the dataset to {}", out.display()))?;
        summary
    };
    let elapsed_secs = started.elapsed().as_secs_f64();
    if let Some(recording) = recording {
        recording.finish()?;
        if let Some(path) = &args.record.save {
            println!("recording: {}", path.display());
        }
    }
    summary.print(out, &scenario, args, elapsed_secs);
    Ok(())
}

/// Makes `out` ready to be written in place: absent (created), empty, or a generation
/// that feedlab started there. Anything else is not ours to add to.
fn prepare_in_place(out: &Path) -> Result<()> {
    // A run killed while it wrote the record leaves only its private copy: ours to remove.
    feedlab_dataset::staging::remove_stale_files(&out.join(shards::GENERATION_FILE));
    let ours = Generation::read(out).map(|g| g.is_some()).unwrap_or(false);
    let empty = std::fs::read_dir(out).map(|mut d| d.next().is_none()).unwrap_or(true);
    if out.exists() && !ours && !empty {
        return Err(feedlab_dataset::DatasetError::NotOurs {
            path: out.to_path_buf(),
            what: "a dataset being generated in shards (it has no generation.json)",
            found: format!(
                "{} is there already",
                if out.join(feedlab_dataset::store::MANIFEST_FILE).is_file() { "a dataset generated in one go" } else { "other content" }
            ),
        }
        .into());
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    Ok(())
}

/// Runs the `wanted` shards of `generation` in `out`, each under its own lock.
fn run_shards(out: &Path, generation: &Generation, wanted: &[Shard], args: &GenerateArgs, producer: &Producer) -> Result<Summary> {
    let mut summary = Summary::default();
    for &shard in wanted {
        let who = format!("shard {shard}");
        generation.claim(out, &who)?;
        std::fs::create_dir_all(out.join(shards::SHARDS_DIR))
            .with_context(|| format!("creating {}", out.join(shards::SHARDS_DIR).display()))?;
        let _lock = WriteLock::acquire(&shard.lock_path(out))?;
        if let Some(record) = ShardRecord::read(out, shard, generation)? {
            if !args.resume {
                anyhow::bail!(
                    "shard {shard} of {} is already written ({}); nothing was overwritten (pass --resume to skip finished shards)",
                    out.display(),
                    shard.record_path(out).display()
                );
            }
            println!("shard {shard}: already finished, skipped");
            summary.counts.add(&record.counts);
            continue;
        }
        let record = producer.shard(out, shard, generation, &mut summary)?;
        summary.counts.add(&record.counts);
    }
    Ok(summary)
}
