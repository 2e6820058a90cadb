//! `feedlab generate`: scenario → simulated executions → dataset folder.

use crate::recording::scene3d::SceneLogger;
use crate::recording::{RecordArgs, execution as rec_execution};
use anyhow::{Context, Result};
use feedlab_sim::execution::Observer;
use feedlab_sim::{Scenario, Scene, generate};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;
use std::time::Instant;

pub fn run(scenario_path: &Path, out: &Path, seed: Option<u64>, jobs: usize, force: bool, record: &RecordArgs) -> Result<()> {
    let mut scenario = Scenario::load(scenario_path)?;
    if let Some(seed) = seed {
        scenario.file.seed = seed;
    }
    // Refused before any work: an existing folder is replaced only with --force, and
    // only when it is one of ours.
    feedlab_dataset::atomic::check_target(out, force, &feedlab_dataset::store::FEEDING_DATASET)?;
    let scene = Scene::for_scenario(&scenario)?;
    let total = scenario.execution_count();
    let bar = ProgressBar::new(total as u64).with_style(
        ProgressStyle::with_template("{spinner} simulating [{bar:30}] {pos}/{len} executions, {elapsed} elapsed, ETA {eta}")
            .context("progress bar template")?
            .progress_chars("=> "),
    );
    let started = Instant::now();
    // The layout opens on the first execution; the others are in the same recording.
    let recording = record.open(rec_execution::blueprint(0, false))?;
    let observe = |spec: &feedlab_sim::population::ExecutionSpec| -> Option<Box<dyn Observer + Send>> {
        let r = recording.as_ref()?;
        Some(Box::new(SceneLogger::new(&r.stream, spec.execution_id)))
    };
    let executions = generate::run_observed(&scenario, &scene, jobs, &|done| bar.set_position(done as u64), &observe)?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let manifest = feedlab_dataset::store::write(out, generate::manifest(&scenario, &executions), &executions, force)
        .with_context(|| format!("writing the dataset to {}", out.display()))?;

    if let Some(recording) = recording {
        for e in &executions {
            rec_execution::log(&recording.stream, e)?;
        }
        recording.finish()?;
        if let Some(path) = &record.save {
            println!("recording: {}", path.display());
        }
    }
    let c = &manifest.counts;
    println!("dataset: {}", out.display());
    println!(
        "{} executions ({} anomalous), {} samples at 20 Hz, {} participants, seed {}, in {elapsed:.1} s on {jobs} thread(s)",
        c.executions,
        c.anomalous,
        c.samples,
        c.per_participant.len(),
        scenario.file.seed
    );
    let feeding: Vec<usize> = executions.iter().map(|e| e.feeding_window().count()).collect();
    let normal: Vec<_> = executions.iter().filter(|e| !e.label.is_anomalous()).collect();
    let worst_miss = normal.iter().map(|e| e.info.min_tip_mouth_distance_m).fold(0.0, f64::max);
    let lips = normal.iter().filter(|e| e.info.lip_contact).count();
    println!(
        "feeding window {}-{} samples; in the {} normal executions the spoon came within {:.1} mm of the mouth and the lips touched it in {lips}",
        feeding.iter().min().copied().unwrap_or(0),
        feeding.iter().max().copied().unwrap_or(0),
        normal.len(),
        worst_miss * 1000.0,
    );
    Ok(())
}
