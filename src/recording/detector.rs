//! What the detector saw in one execution, as Rerun series beside its signals: the
//! anomaly score, the state-based and the fixed thresholds, the latent state, and the
//! alarm as an event and a state.

use super::execution::{TIMELINE, prefix};
use anyhow::Result;
use feedlab_detector::lstm_vae::{ExecutionScores, LstmVaeDetector};
use feedlab_detector::threshold::ThresholdKind;
use rerun::RecordingStream;

/// Logs `scores` of one execution under `executions/ID/detector`.
pub fn log(stream: &RecordingStream, detector: &LstmVaeDetector, scores: &ExecutionScores) -> Result<()> {
    let root = format!("{}/detector", prefix(scores.execution_id));
    let c_state = detector.calibration.c(ThresholdKind::StateBased);
    let c_fixed = detector.calibration.c(ThresholdKind::Fixed);
    let min_steps = detector.config.threshold.min_alarm_steps;
    stream.log_static(format!("{root}/score/score"), &rerun::SeriesLines::new().with_names(["score (-log likelihood)"]))?;
    stream.log_static(
        format!("{root}/score/threshold"),
        &rerun::SeriesLines::new().with_names([format!("state-based threshold (c {c_state:.2})")]),
    )?;
    stream.log_static(
        format!("{root}/score/fixed_threshold"),
        &rerun::SeriesLines::new().with_names([format!("fixed threshold (c {c_fixed:.2})")]),
    )?;
    let alarm = scores.alarm_step(ThresholdKind::StateBased, c_state, min_steps);
    for (k, t) in scores.time_s.iter().enumerate() {
        stream.set_duration_secs(TIMELINE, *t);
        stream.log(format!("{root}/score/score"), &rerun::Scalars::new([scores.score[k]]))?;
        stream.log(format!("{root}/score/threshold"), &rerun::Scalars::new([scores.expected[k] + c_state]))?;
        stream.log(format!("{root}/score/fixed_threshold"), &rerun::Scalars::new([c_fixed]))?;
        for (d, z) in scores.z[k].iter().enumerate() {
            stream.log(format!("{root}/latent/z_{d}"), &rerun::Scalars::new([f64::from(*z)]))?;
        }
        if k == 0 {
            stream.log(format!("{root}/alarm"), &rerun::StateChange::single("quiet"))?;
        }
        if alarm == Some(k) {
            stream.log(format!("{root}/alarm"), &rerun::StateChange::single("ALARM"))?;
            stream.log(
                format!("{}/labels/alarm", prefix(scores.execution_id)),
                &rerun::TextLog::new(format!("alarm: score {:.1} over threshold {:.1}", scores.score[k], scores.expected[k] + c_state))
                    .with_level(rerun::TextLogLevel::ERROR),
            )?;
        }
    }
    Ok(())
}
