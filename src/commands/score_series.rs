//! `feedlab score` on an imported series dataset: every sample scored (in chunks of the
//! model's sequence length, one after the other as `detect` streams them), per-step alarms at the checkpoint's constants, and the
//! point-wise metrics.

use anyhow::{Context, Result};
use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array};
use arrow_schema::{DataType, Field};
use feedlab_dataset::series::{Series, SeriesDataset, TEST_SET, TRAIN_SET};
use feedlab_dataset::series_store;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::lstm_vae::{ExecutionScores, LstmVaeDetector};
use feedlab_detector::method::StepMargins;
use feedlab_detector::pointwise::{ScoredSeries, summarise};
use feedlab_detector::series::{stitch, stream_chunks};
use feedlab_detector::series_pipeline::SeriesStream;
use feedlab_detector::threshold::{ThresholdKind, margins};
use std::path::Path;
use std::sync::Arc;

/// One row of the scores table: (series, step, score, expected score).
type Step<'a> = (&'a Series, usize, f64, f64);

/// One value per sample of each series.
pub type PerSample = Vec<Vec<f64>>;

/// Per-sample scores and expected scores (SVR(z)) of each of `series`, scored in chunks
/// of the model's sequence length; the model's channels are matched by name.
pub fn scores(detector: &LstmVaeDetector, dataset: &SeriesDataset, series: &[&Series]) -> Result<(PerSample, PerSample)> {
    let model_channels = detector.channels();
    if !model_channels.is_series() {
        anyhow::bail!(
            "the model reads feeding signals ({}); {} is an imported series dataset",
            model_channels.label,
            dataset.dir.display()
        );
    }
    // Column positions may differ from the training dataset's: match by name.
    let channels = ChannelSet::of_columns(&model_channels.joined(), &dataset.manifest.channel_names())
        .with_context(|| format!("{}: the model's channels", dataset.dir.display()))?;
    let steps = detector.preprocessor.steps;
    // One chunk after the other, the last one shorter: as `detect` streams a series.
    let (windows, places) = stream_chunks(series, &channels, steps, 0)?;
    let scored = detector.score_windows(&windows)?;
    let per_step = |f: &dyn Fn(&ExecutionScores) -> Vec<f64>| -> Result<PerSample> {
        let m: Vec<StepMargins> =
            scored.iter().map(|s| StepMargins { execution_id: s.execution_id, time_s: s.time_s.clone(), margin: f(s) }).collect();
        Ok(stitch(series, &places, &m)?)
    };
    Ok((per_step(&|s| s.score.clone())?, per_step(&|s| s.expected.clone())?))
}

pub fn run(detector: &LstmVaeDetector, data: &Path, set: &str, out: &Path) -> Result<()> {
    let dataset = series_store::read(data).with_context(|| format!("reading the dataset {}", data.display()))?;
    if detector.pipeline.is_some() {
        return run_pipeline(detector, &dataset, set, out);
    }
    let series: Vec<&Series> = dataset.series.iter().filter(|s| set == "all" || s.set == set).collect();
    if series.is_empty() {
        anyhow::bail!("{}: no series in set `{set}`", data.display());
    }
    let (score, expected) = scores(detector, &dataset, &series)?;
    let c_state = detector.calibration.c(ThresholdKind::StateBased);
    let c_fixed = detector.calibration.c(ThresholdKind::Fixed);
    // Alarms come from the margins the summaries count, so the table and the printout agree.
    let scored = |kind: ThresholdKind| -> Vec<ScoredSeries> {
        series.iter().zip(score.iter().zip(&expected)).map(|(s, (sc, ex))| ScoredSeries::of(s, margins(kind, sc, ex))).collect()
    };
    let (state, fixed) = (scored(ThresholdKind::StateBased), scored(ThresholdKind::Fixed));
    let flat = |v: Vec<Vec<bool>>| -> ArrayRef { Arc::new(v.into_iter().flatten().map(Some).collect::<BooleanArray>()) };

    let steps: Vec<Step> =
        series.iter().zip(score.iter().zip(&expected)).flat_map(|(s, (sc, ex))| (0..s.len()).map(move |k| (*s, k, sc[k], ex[k]))).collect();
    let f64s = |f: &dyn Fn(&Step) -> f64| -> ArrayRef { Arc::new(Float64Array::from_iter_values(steps.iter().map(f))) };
    let strs = |f: &dyn Fn(&Series) -> &str| -> ArrayRef { Arc::new(StringArray::from_iter_values(steps.iter().map(|r| f(r.0)))) };
    let columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("series_id", DataType::UInt32, false), Arc::new(UInt32Array::from_iter_values(steps.iter().map(|r| r.0.series_id)))),
        (Field::new("file", DataType::Utf8, false), strs(&|s| s.file.as_str())),
        (Field::new("set", DataType::Utf8, false), strs(&|s| s.set.as_str())),
        (Field::new("time_s", DataType::Float64, false), f64s(&|r| r.0.time_s[r.1])),
        (Field::new("anomalous", DataType::Boolean, false), flat(series.iter().map(|s| s.anomalous.clone()).collect())),
        (Field::new("score", DataType::Float64, false), f64s(&|r| r.2)),
        (Field::new("expected_score", DataType::Float64, false), f64s(&|r| r.3)),
        (Field::new("threshold_state_based", DataType::Float64, false), f64s(&|r| r.3 + c_state)),
        (Field::new("alarm_state_based", DataType::Boolean, false), flat(state.iter().map(|s| s.alarms(c_state)).collect())),
        (Field::new("alarm_fixed", DataType::Boolean, false), flat(fixed.iter().map(|s| s.alarms(c_fixed)).collect())),
    ];
    feedlab_dataset::parquet_io::write_columns(out, columns).with_context(|| format!("writing {}", out.display()))?;
    let samples: usize = series.iter().map(|s| s.len()).sum();
    println!("scores: {} ({} series, {samples} samples, per-step alarms)", out.display(), series.len());
    for (name, scored, c) in [("state-based", &state, c_state), ("fixed", &fixed, c_fixed)] {
        let r = summarise(scored, c, detector.config.threshold.min_alarm_steps, detector.preprocessor.steps);
        println!(
            "{name} threshold (c {c:.3}): point-wise precision {:.3}, recall {:.3}, F1 {:.3} (point-adjusted {:.3}), false-alarm rate {:.3}, ROC-AUC {:.3}, PR-AUC {:.3}, {}/{} segments found",
            r.precision, r.recall, r.f1, r.f1_point_adjusted, r.false_alarm_rate, r.roc_auc, r.pr_auc, r.segments_detected, r.segments
        );
    }
    Ok(())
}

/// The pipeline margins of one test series under `kind`: its file's training rows, then
/// its own rows, through the stream `feedlab detect` runs, so `score` and `detect` give
/// the study's margins alike.
pub fn pipeline_margins(detector: &LstmVaeDetector, kind: ThresholdKind, dataset: &SeriesDataset, test: &Series) -> Result<Vec<f64>> {
    let channels = ChannelSet::of_columns(&detector.channels().joined(), &dataset.manifest.channel_names())
        .with_context(|| format!("{}: the model's channels", dataset.dir.display()))?;
    let training: Vec<&Series> = dataset.of_set(TRAIN_SET).filter(|s| s.file == test.file).collect();
    let rows = training.iter().map(|s| s.len()).sum();
    let mut stream =
        SeriesStream::new(detector, kind, None, Some(rows)).with_context(|| format!("series {} ({})", test.series_id, test.file))?;
    let mut margins = Vec::with_capacity(test.len());
    for row in training.iter().flat_map(|s| s.values.iter()).chain(&test.values) {
        if let Some(step) =
            stream.push(&channels.read_columns(row)).with_context(|| format!("series {} ({})", test.series_id, test.file))?
        {
            margins.push(step.margin);
        }
    }
    Ok(margins)
}

/// `score` with a point-wise study's model: every test series scored by the study's
/// pipeline, each after its file's training rows; margins and alarms at the study's c
/// for each threshold it ran, and the point-wise metrics the study reported.
fn run_pipeline(detector: &LstmVaeDetector, dataset: &SeriesDataset, set: &str, out: &Path) -> Result<()> {
    let Some(pipeline) = &detector.pipeline else { anyhow::bail!("the model has no point-wise pipeline") };
    if set != TEST_SET && set != "all" {
        anyhow::bail!(
            "--set {set}: a point-wise study's model scores the test rows, each run's training rows being its baseline (--set test)"
        );
    }
    let test: Vec<&Series> = dataset.of_set(TEST_SET).collect();
    if test.is_empty() {
        anyhow::bail!("{}: no test series", dataset.dir.display());
    }
    let kinds: Vec<(ThresholdKind, &str, f64)> = [(ThresholdKind::StateBased, "state_based"), (ThresholdKind::Fixed, "fixed")]
        .into_iter()
        .filter_map(|(k, name)| pipeline.c(k).ok().map(|c| (k, name, c)))
        .collect();
    let mut columns: Vec<(Field, ArrayRef)> = vec![
        (
            Field::new("series_id", DataType::UInt32, false),
            Arc::new(UInt32Array::from(test.iter().flat_map(|s| std::iter::repeat_n(s.series_id, s.len())).collect::<Vec<_>>())),
        ),
        (
            Field::new("file", DataType::Utf8, false),
            Arc::new(StringArray::from(test.iter().flat_map(|s| std::iter::repeat_n(s.file.as_str(), s.len())).collect::<Vec<_>>())),
        ),
        (
            Field::new("time_s", DataType::Float64, false),
            Arc::new(Float64Array::from_iter_values(test.iter().flat_map(|s| s.time_s.iter().copied()))),
        ),
        (
            Field::new("anomalous", DataType::Boolean, false),
            Arc::new(test.iter().flat_map(|s| s.anomalous.iter().map(|&a| Some(a))).collect::<BooleanArray>()),
        ),
    ];
    let mut summaries = Vec::new();
    for &(kind, name, c) in &kinds {
        let scored: Vec<ScoredSeries> =
            test.iter().map(|s| Ok(ScoredSeries::of(s, pipeline_margins(detector, kind, dataset, s)?))).collect::<Result<_>>()?;
        columns.push((
            Field::new(format!("margin_{name}"), DataType::Float64, false),
            Arc::new(Float64Array::from_iter_values(scored.iter().flat_map(|s| s.margin.iter().copied()))),
        ));
        columns.push((
            Field::new(format!("alarm_{name}"), DataType::Boolean, false),
            Arc::new(scored.iter().flat_map(|s| s.alarms(c)).map(Some).collect::<BooleanArray>()),
        ));
        summaries.push((name, c, summarise(&scored, c, detector.config.threshold.min_alarm_steps, detector.preprocessor.steps)));
    }
    feedlab_dataset::parquet_io::write_columns(out, columns).with_context(|| format!("writing {}", out.display()))?;
    let samples: usize = test.iter().map(|s| s.len()).sum();
    println!(
        "scores: {} ({} test series, {samples} samples, the study's pipeline: per-step margins and alarms)",
        out.display(),
        test.len()
    );
    for (name, c, r) in summaries {
        println!(
            "{name} threshold (c {c:.3}, the study's): point-wise precision {:.3}, recall {:.3}, F1 {:.3}, false-alarm rate {:.3}, ROC-AUC {:.3}, PR-AUC {:.3}, {}/{} segments found",
            r.precision, r.recall, r.f1, r.false_alarm_rate, r.roc_auc, r.pr_auc, r.segments_detected, r.segments
        );
    }
    Ok(())
}
