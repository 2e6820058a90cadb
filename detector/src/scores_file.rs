//! The per-step scores file that `feedlab score` writes: one row per resampled step of
//! every execution, with its labels and the time its alarm was raised (`detection_time_s`,
//! null when it was not), so pandas or the experiment code can read it as is.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array};
use arrow_schema::{DataType, Field};
use feedlab_dataset::Execution;
use feedlab_dataset::parquet_io::write_columns;

use crate::error::DetectorError;
use crate::lstm_vae::{ExecutionScores, LstmVaeDetector};
use crate::threshold::ThresholdKind;

/// Writes `scores` (of `executions`, same order) to `path` atomically.
pub fn write(path: &Path, detector: &LstmVaeDetector, executions: &[Execution], scores: &[ExecutionScores]) -> Result<(), DetectorError> {
    let min_steps = detector.config.threshold.min_alarm_steps;
    let c_state = detector.calibration.c(ThresholdKind::StateBased);
    let c_fixed = detector.calibration.c(ThresholdKind::Fixed);
    let latent = detector.config.model.latent;
    let rows: usize = scores.iter().map(|s| s.score.len()).sum();
    let mut ids = Vec::with_capacity(rows);
    let mut participants = Vec::with_capacity(rows);
    let mut sets = Vec::with_capacity(rows);
    let mut anomalous = Vec::with_capacity(rows);
    let mut types: Vec<Option<String>> = Vec::with_capacity(rows);
    let mut onsets = Vec::with_capacity(rows);
    let mut steps = Vec::with_capacity(rows);
    let mut times = Vec::with_capacity(rows);
    let mut score = Vec::with_capacity(rows);
    let mut expected = Vec::with_capacity(rows);
    let mut eta_state = Vec::with_capacity(rows);
    let mut alarm_state = Vec::with_capacity(rows);
    let mut detection_time = Vec::with_capacity(rows);
    let mut alarm_fixed = Vec::with_capacity(rows);
    let mut z: Vec<Vec<f64>> = (0..latent).map(|_| Vec::with_capacity(rows)).collect();
    for (e, s) in executions.iter().zip(scores) {
        let first_state = s.alarm_step(ThresholdKind::StateBased, c_state, min_steps);
        let first_fixed = s.alarm_step(ThresholdKind::Fixed, c_fixed, min_steps);
        for k in 0..s.score.len() {
            ids.push(e.info.execution_id);
            participants.push(e.info.participant_id);
            sets.push(e.info.set.clone());
            anomalous.push(e.label.is_anomalous());
            types.push(e.label.anomaly_type.clone());
            onsets.push(e.label.onset_s);
            steps.push(k as u32);
            times.push(s.time_s[k]);
            score.push(s.score[k]);
            expected.push(s.expected[k]);
            eta_state.push(s.expected[k] + c_state);
            alarm_state.push(first_state.is_some_and(|a| k >= a));
            detection_time.push(first_state.map(|a| s.time_s[a]));
            alarm_fixed.push(first_fixed.is_some_and(|a| k >= a));
            for (column, v) in z.iter_mut().zip(&s.z[k]) {
                column.push(*v as f64);
            }
        }
    }
    let f64s = |v: Vec<f64>| -> ArrayRef { Arc::new(Float64Array::from(v)) };
    let mut columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("execution_id", DataType::UInt32, false), Arc::new(UInt32Array::from(ids))),
        (Field::new("participant_id", DataType::UInt32, false), Arc::new(UInt32Array::from(participants))),
        (Field::new("set", DataType::Utf8, false), Arc::new(StringArray::from(sets))),
        (Field::new("anomalous", DataType::Boolean, false), Arc::new(BooleanArray::from(anomalous))),
        (Field::new("anomaly_type", DataType::Utf8, true), Arc::new(StringArray::from(types))),
        (Field::new("anomaly_onset_s", DataType::Float64, true), Arc::new(Float64Array::from(onsets))),
        (Field::new("step", DataType::UInt32, false), Arc::new(UInt32Array::from(steps))),
        (Field::new("time_s", DataType::Float64, false), f64s(times)),
        (Field::new("score", DataType::Float64, false), f64s(score)),
        (Field::new("expected_score", DataType::Float64, false), f64s(expected)),
        (Field::new("threshold", DataType::Float64, false), f64s(eta_state)),
        (Field::new("alarm", DataType::Boolean, false), Arc::new(BooleanArray::from(alarm_state))),
        (Field::new("detection_time_s", DataType::Float64, true), Arc::new(Float64Array::from(detection_time))),
        (Field::new("alarm_fixed_threshold", DataType::Boolean, false), Arc::new(BooleanArray::from(alarm_fixed))),
    ];
    for (d, values) in z.into_iter().enumerate() {
        columns.push((Field::new(format!("z_{d}"), DataType::Float64, false), f64s(values)));
    }
    Ok(write_columns(path, columns)?)
}
