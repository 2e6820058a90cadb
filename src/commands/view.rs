//! `feedlab view`: replay one execution of a stored dataset into a Rerun recording,
//! re-simulating it from its seed for the 3D scene, with a detector's view of it when
//! `--model` names one.

use crate::recording::{RecordArgs, execution as rec_execution, scene3d::SceneLogger};
use anyhow::{Context, Result, bail};
use feedlab_detector::lstm_vae::LstmVaeDetector;
use feedlab_dataset::store;
use feedlab_sim::execution::{self, TaskTiming};
use feedlab_sim::{Scenario, Scene, population};
use std::path::{Path, PathBuf};

pub fn run(dir: &Path, execution_id: u32, scenario_override: Option<&Path>, model: Option<&Path>, args: &RecordArgs) -> Result<()> {
    let dataset = store::read(dir)?;
    let detector = model.map(|m| LstmVaeDetector::load(m, None)).transpose()?;
    let stored = dataset
        .executions
        .iter()
        .find(|e| e.info.execution_id == execution_id)
        .with_context(|| format!("{}: no execution {execution_id} (it holds {})", dir.display(), dataset.executions.len()))?;
    let source = &dataset.manifest.source;
    let mut scenario = match scenario_override {
        Some(path) => Scenario::load(path)?,
        None => Scenario::parse(&PathBuf::from(&source.scenario_path), &source.scenario_toml)
            .context("re-reading the dataset's scenario (pass --scenario FILE if it moved)")?,
    };
    scenario.file.seed = source.seed;
    let spec = population::executions(&scenario)
        .into_iter()
        .find(|s| s.execution_id == execution_id)
        .with_context(|| format!("the scenario has no execution {execution_id}"))?;
    let scene = Scene::for_scenario(&scenario)?;

    // With no destination given, open a viewer, as `rerun::clap::RerunArgs` does.
    let args = if args.save.is_none() && args.connect.is_none() { RecordArgs { spawn: true, ..args.clone() } } else { args.clone() };
    let Some(recording) = args.open(rec_execution::blueprint(execution_id, detector.is_some()))? else {
        bail!("no recording destination");
    };
    let stream = &recording.stream;
    let mut logger = SceneLogger::new(stream, execution_id);
    let replayed = execution::simulate_with(&scene, &spec, &TaskTiming::default(), Some(&mut logger))?;
    if let Some(e) = logger.error.take() {
        return Err(e).context("logging the scene");
    }
    rec_execution::log(stream, stored)?;
    if let Some(detector) = &detector {
        let scores = detector.score(std::slice::from_ref(stored))?;
        crate::recording::detector::log(stream, detector, &scores[0])?;
    }
    if replayed.samples != stored.samples {
        eprintln!(
            "warning: the re-simulated execution differs from the stored one (another feedlab or MuJoCo build?); \
             the signals shown are the stored ones, the 3D scene is the re-simulation"
        );
    }
    recording.finish()?;
    if let Some(path) = &args.save {
        println!("recording: {} (execution {execution_id}; open it with the Rerun 0.36.3 viewer)", path.display());
    }
    Ok(())
}
