//! `feedlab score` on an imported series dataset: every sample scored (in chunks of the
//! model's sequence length), per-step alarms at the checkpoint's constants, and the
//! point-wise metrics.

use anyhow::{Context, Result};
use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array};
use arrow_schema::{DataType, Field};
use feedlab_dataset::series::Series;
use feedlab_dataset::series_store;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::lstm_vae::LstmVaeDetector;
use feedlab_detector::method::StepMargins;
use feedlab_detector::pointwise::{ScoredSeries, summarise};
use feedlab_detector::series::{chunks, stitch};
use feedlab_detector::threshold::ThresholdKind;
use std::path::Path;
use std::sync::Arc;

pub fn run(detector: &LstmVaeDetector, data: &Path, set: &str, out: &Path) -> Result<()> {
    let dataset = series_store::read(data).with_context(|| format!("reading the dataset {}", data.display()))?;
    let model_channels = detector.channels();
    if !model_channels.is_series() {
        anyhow::bail!("the model reads feeding signals ({}); {} is an imported series dataset", model_channels.label, data.display());
    }
    // Column positions may differ from the training dataset's: match by name.
    let channels = ChannelSet::of_columns(&model_channels.joined(), &dataset.manifest.channel_names())
        .with_context(|| format!("{}: the model's channels", data.display()))?;
    let series: Vec<&Series> = dataset.series.iter().filter(|s| set == "all" || s.set == set).collect();
    if series.is_empty() {
        anyhow::bail!("{}: no series in set `{set}`", data.display());
    }
    let (windows, places) = chunks(&series, &channels, detector.preprocessor.steps, 0)?;
    let scores = detector.score_windows(&windows)?;
    let per_step = |f: &dyn Fn(&feedlab_detector::lstm_vae::ExecutionScores) -> Vec<f64>| -> Result<Vec<Vec<f64>>> {
        let m: Vec<StepMargins> =
            scores.iter().map(|s| StepMargins { execution_id: s.execution_id, time_s: s.time_s.clone(), margin: f(s) }).collect();
        Ok(stitch(&series, &places, &m)?)
    };
    let score = per_step(&|s| s.score.clone())?;
    let expected = per_step(&|s| s.expected.clone())?;
    let c_state = detector.calibration.c(ThresholdKind::StateBased);
    let c_fixed = detector.calibration.c(ThresholdKind::Fixed);

    let mut cols: (Vec<u32>, Vec<String>, Vec<String>, Vec<f64>, Vec<bool>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<bool>, Vec<bool>) = Default::default();
    for ((s, sc), ex) in series.iter().zip(&score).zip(&expected) {
        for k in 0..s.len() {
            cols.0.push(s.series_id);
            cols.1.push(s.file.clone());
            cols.2.push(s.set.clone());
            cols.3.push(s.time_s[k]);
            cols.4.push(s.anomalous[k]);
            cols.5.push(sc[k]);
            cols.6.push(ex[k]);
            cols.7.push(ex[k] + c_state);
            cols.8.push(sc[k] > ex[k] + c_state);
            cols.9.push(sc[k] > c_fixed);
        }
    }
    let columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("series_id", DataType::UInt32, false), Arc::new(UInt32Array::from(cols.0))),
        (Field::new("file", DataType::Utf8, false), Arc::new(StringArray::from(cols.1))),
        (Field::new("set", DataType::Utf8, false), Arc::new(StringArray::from(cols.2))),
        (Field::new("time_s", DataType::Float64, false), Arc::new(Float64Array::from(cols.3))),
        (Field::new("anomalous", DataType::Boolean, false), Arc::new(BooleanArray::from(cols.4))),
        (Field::new("score", DataType::Float64, false), Arc::new(Float64Array::from(cols.5))),
        (Field::new("expected_score", DataType::Float64, false), Arc::new(Float64Array::from(cols.6))),
        (Field::new("threshold_state_based", DataType::Float64, false), Arc::new(Float64Array::from(cols.7))),
        (Field::new("alarm_state_based", DataType::Boolean, false), Arc::new(BooleanArray::from(cols.8))),
        (Field::new("alarm_fixed", DataType::Boolean, false), Arc::new(BooleanArray::from(cols.9))),
    ];
    feedlab_dataset::parquet_io::write_columns(out, columns).with_context(|| format!("writing {}", out.display()))?;
    let samples: usize = series.iter().map(|s| s.len()).sum();
    println!("scores: {} ({} series, {samples} samples, per-step alarms)", out.display(), series.len());
    for (name, kind, c) in [("state-based", ThresholdKind::StateBased, c_state), ("fixed", ThresholdKind::Fixed, c_fixed)] {
        let scored: Vec<ScoredSeries> = series
            .iter()
            .zip(score.iter().zip(&expected))
            .map(|(s, (sc, ex))| ScoredSeries {
                series_id: s.series_id,
                file: s.file.clone(),
                time_s: s.time_s.clone(),
                anomalous: s.anomalous.clone(),
                margin: feedlab_detector::threshold::margins(kind, sc, ex),
            })
            .collect();
        let r = summarise(&scored, c, detector.config.threshold.min_alarm_steps);
        println!(
            "{name} threshold (c {c:.3}): point-wise precision {:.3}, recall {:.3}, F1 {:.3} (point-adjusted {:.3}), false-alarm rate {:.3}, ROC-AUC {:.3}, PR-AUC {:.3}, {}/{} segments found",
            r.precision, r.recall, r.f1, r.f1_point_adjusted, r.false_alarm_rate, r.roc_auc, r.pr_auc, r.segments_detected, r.segments
        );
    }
    Ok(())
}
