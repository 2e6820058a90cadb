//! `feedlab view`: replay one execution of a stored dataset into a Rerun recording,
//! re-simulating it from its seed for the 3D scene, with a detector's view of it when
//! `--model` names one. On an imported series dataset, `--execution` names a series.

use crate::experiment::series_study::StepScores;
use crate::recording::{RecordArgs, execution as rec_execution, scene3d::SceneLogger};
use anyhow::{Context, Result, bail};
use feedlab_dataset::store;
use feedlab_detector::lstm_vae::LstmVaeDetector;
use feedlab_detector::method::Method;
use feedlab_detector::pointwise::ScoredSeries;
use feedlab_detector::threshold::{ThresholdKind, margins};
use feedlab_sim::{Scenario, Scene, generate, population};
use std::path::{Path, PathBuf};

/// With no destination given, open a viewer, as `rerun::clap::RerunArgs` does.
fn destination(args: &RecordArgs) -> RecordArgs {
    if args.save.is_none() && args.connect.is_none() && !args.web { RecordArgs { spawn: true, ..args.clone() } } else { args.clone() }
}

/// One series of an imported dataset: its signals and label, and the detector's margin
/// against its calibrated c when `--model` names one (no 3D scene: nothing to re-simulate).
fn run_series(dir: &Path, series_id: u32, model: Option<&Path>, args: &RecordArgs) -> Result<()> {
    let dataset = feedlab_dataset::series_store::read(dir)?;
    let detector = model.map(|m| LstmVaeDetector::load(m, None)).transpose()?;
    let series = dataset
        .series
        .iter()
        .find(|s| s.series_id == series_id)
        .with_context(|| format!("{}: no series {series_id} (it holds {})", dir.display(), dataset.series.len()))?;
    let args = destination(args);
    let Some(recording) = args.open(crate::recording::series::blueprint(std::iter::once(series)))? else {
        bail!("no recording destination");
    };
    crate::recording::series::log_series(&recording.stream, series, &dataset.manifest.channel_names())?;
    if let Some(detector) = &detector {
        // A point-wise study's model: the study's margin and c (test series only, each
        // after its file's training rows); otherwise the model's own.
        let (c, margin) = match &detector.pipeline {
            Some(pipeline) if series.set == feedlab_dataset::series::TEST_SET => {
                let kind = ThresholdKind::StateBased;
                (pipeline.c(kind)?, super::score_series::pipeline_margins(detector, kind, &dataset, series)?)
            }
            _ => {
                let (score, expected) = super::score_series::scores(detector, &dataset, &[series])?;
                (detector.calibration.c(ThresholdKind::StateBased), margins(ThresholdKind::StateBased, &score[0], &expected[0]))
            }
        };
        let scored = ScoredSeries::of(series, margin);
        let m = StepScores { input: detector.channels().label.clone(), method: Method::LstmVae.into(), c, series: vec![scored] };
        crate::recording::series::log_margins(&recording.stream, &m)?;
    }
    recording.finish()?;
    if let Some(path) = &args.save {
        println!("recording: {} (series {series_id}; open it with the Rerun 0.36.3 viewer)", path.display());
    }
    Ok(())
}

pub fn run(dir: &Path, execution_id: u32, scenario_override: Option<&Path>, model: Option<&Path>, args: &RecordArgs) -> Result<()> {
    if store::kind(dir).is_ok_and(|k| k == store::Kind::Series) {
        return run_series(dir, execution_id, model, args);
    }
    let reader = store::Reader::open(dir)?;
    let detector = model.map(|m| LstmVaeDetector::load(m, None)).transpose()?;
    let held = reader.manifest.counts.executions;
    let stored = reader
        .select(|e| e.info.execution_id == execution_id)?
        .pop()
        .with_context(|| format!("{}: no execution {execution_id} (it holds {held})", dir.display()))?;
    let stored = &stored;
    let source = &reader.manifest.source;
    let mut scenario = match scenario_override {
        Some(path) => Scenario::load(path)?,
        None => Scenario::parse(&PathBuf::from(&source.scenario_path), &source.scenario_toml)
            .context("re-reading the dataset's scenario (pass --scenario FILE if it moved)")?,
    };
    scenario.file.seed = source.seed;
    let population = population::Population::new(&scenario);
    let id = execution_id as usize;
    if id >= population.len() {
        bail!("the scenario has no execution {execution_id} (it has {})", population.len());
    }
    let scene = Scene::for_scenario(&scenario)?;

    let args = destination(args);
    let Some(recording) = args.open(rec_execution::blueprint(execution_id, detector.is_some()))? else {
        bail!("no recording destination");
    };
    let stream = &recording.stream;
    // The stored signals and the detector's view first: a viewer that takes the recording
    // in slowly (the web viewer on a software renderer) shows them before the 3D scene.
    rec_execution::log(stream, stored)?;
    if let Some(detector) = &detector {
        let scores = detector.score(std::slice::from_ref(stored))?;
        crate::recording::detector::log(stream, detector, &scores[0])?;
    }
    let mut logger = SceneLogger::new(stream, execution_id);
    let replayed = generate::simulate_one(&population, id, &scene, Some(&mut logger))?;
    if let Some(e) = logger.error.take() {
        return Err(e).context("logging the scene");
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
