//! Simulating one shard of a generation part by part: executions stream from the
//! simulator's threads, each part is written as soon as its last execution is in, and
//! parts an interrupted run already finished are kept.

use super::generate::GenerateArgs;
use crate::recording::scene3d::SceneLogger;
use crate::recording::{Recording, execution as rec_execution};
use anyhow::Result;
use feedlab_dataset::manifest::Counts;
use feedlab_dataset::parts::{self, WrittenPart};
use feedlab_dataset::shards::{Generation, Shard, ShardRecord};
use feedlab_dataset::{Execution, ExecutionInfo};
use feedlab_sim::execution::Observer;
use feedlab_sim::population::{ExecutionSpec, Population};
use feedlab_sim::{Scenario, Scene, generate};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

/// What the shards are simulated with.
pub struct Producer<'a> {
    /// Every execution of the scenario.
    pub population: &'a Population<'a>,
    pub scene: &'a Scene,
    pub jobs: usize,
    pub recording: Option<&'a Recording>,
}

impl Producer<'_> {
    /// Writes `shard`'s parts into `dir` (keeping finished ones), then its record.
    pub fn shard(&self, dir: &Path, shard: Shard, generation: &Generation, summary: &mut Summary) -> Result<ShardRecord> {
        let mut written = Vec::new();
        let mut todo = Vec::new();
        for part in shard.parts(generation.parts()) {
            let ids = parts::executions_of(part, self.population.len());
            match parts::existing(dir, part, ids.clone()) {
                Some(done) => written.push(done),
                None => todo.push(part),
            }
        }
        if !written.is_empty() {
            println!("shard {shard}: kept {} part(s) an interrupted run had finished", written.len());
        }
        let ids: Vec<usize> = todo.iter().flat_map(|&p| parts::executions_of(p, self.population.len())).collect();
        written.extend(self.simulate(dir, &todo, &ids, summary)?);
        written.sort_by_key(|p| p.part);
        Ok(ShardRecord::write(dir, shard, generation, &written)?)
    }

    /// Simulates `ids` (the executions of `todo`'s parts, in order) and writes each part.
    fn simulate(&self, dir: &Path, todo: &[usize], ids: &[usize], summary: &mut Summary) -> Result<Vec<WrittenPart>> {
        let bar = ProgressBar::new(ids.len() as u64).with_style(
            ProgressStyle::with_template("{spinner} simulating [{bar:30}] {pos}/{len} executions, {elapsed} elapsed, ETA {eta}")?
                .progress_chars("=> "),
        );
        let observe = |spec: &ExecutionSpec| -> Option<Box<dyn Observer + Send>> {
            let r = self.recording?;
            Some(Box::new(SceneLogger::new(&r.stream, spec.execution_id)))
        };
        let mut written = Vec::new();
        let mut pending: Vec<Execution> = Vec::with_capacity(parts::EXECUTIONS_PER_PART);
        let mut parts_left = todo.iter();
        let mut current = parts_left.next().map(|&p| (p, parts::executions_of(p, self.population.len()).len()));
        let mut sink = |e: Execution| -> Result<()> {
            summary.add(&e);
            if let Some(recording) = self.recording {
                rec_execution::log(&recording.stream, &e)?;
            }
            pending.push(e);
            if let Some((part, len)) = current
                && pending.len() == len
            {
                written.push(parts::write(dir, part, &pending)?);
                pending.clear();
                current = parts_left.next().map(|&p| (p, parts::executions_of(p, self.population.len()).len()));
            }
            Ok(())
        };
        generate::stream(self.population, ids, self.scene, self.jobs, &|done| bar.set_position(done as u64), &observe, &mut sink)?;
        bar.finish_and_clear();
        Ok(written)
    }
}

/// What a run simulated, for its closing lines.
#[derive(Default)]
pub struct Summary {
    /// Counts of the shards this run wrote or found finished.
    pub counts: Counts,
    /// Executions simulated by this run.
    pub simulated: usize,
    feeding_min: Option<usize>,
    feeding_max: usize,
    normal: usize,
    worst_miss_m: f64,
    lips: usize,
}

impl Summary {
    fn add(&mut self, e: &Execution) {
        self.simulated += 1;
        let feeding = e.feeding_window().count();
        self.feeding_min = Some(self.feeding_min.map_or(feeding, |m| m.min(feeding)));
        self.feeding_max = self.feeding_max.max(feeding);
        if !e.label.is_anomalous() {
            let ExecutionInfo { min_tip_mouth_distance_m, lip_contact, .. } = e.info;
            self.normal += 1;
            self.worst_miss_m = self.worst_miss_m.max(min_tip_mouth_distance_m);
            self.lips += usize::from(lip_contact);
        }
    }

    pub fn print(&self, out: &Path, scenario: &Scenario, args: &GenerateArgs, elapsed_secs: f64) {
        let c = &self.counts;
        match args.shard {
            Some(shard) => {
                println!("shard {shard} of {}: written (once all shards are, run `feedlab merge {}`)", out.display(), out.display())
            }
            None => println!("dataset: {}", out.display()),
        }
        println!(
            "{} executions ({} anomalous), {} samples at 20 Hz, {} participants, seed {}; {} simulated in {elapsed_secs:.1} s on {} thread(s)",
            c.executions,
            c.anomalous,
            c.samples,
            c.per_participant.len(),
            scenario.file.seed,
            self.simulated,
            args.jobs
        );
        if self.simulated > 0 {
            println!(
                "feeding window {}-{} samples; in the {} normal executions simulated the spoon came within {:.1} mm of the mouth and the lips touched it in {}",
                self.feeding_min.unwrap_or(0),
                self.feeding_max,
                self.normal,
                self.worst_miss_m * 1000.0,
                self.lips
            );
        }
    }
}
