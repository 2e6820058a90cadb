//! An execution's signals, features, phases and labels as Rerun time series and events,
//! on a `time` timeline in seconds from the start of the execution.

use anyhow::Result;
use feedlab_dataset::channels::{FEATURES, SIGNALS};
use feedlab_dataset::{Execution, Phase};
use rerun::RecordingStream;

/// Timeline of every recording: seconds since the start of the execution.
pub const TIMELINE: &str = "time";

/// Entity path prefix of one execution.
pub fn prefix(execution_id: u32) -> String {
    format!("executions/{execution_id:04}")
}

/// The modality a signal belongs to, for grouping plots.
pub fn modality(signal: usize) -> &'static str {
    match signal {
        0 => "sound",
        1..=3 => "force",
        4..=10 => "joint_torque",
        11..=13 => "spoon_position",
        _ => "mouth_position",
    }
}

/// Logs `execution`'s signals and labels.
pub fn log(stream: &RecordingStream, execution: &Execution) -> Result<()> {
    let root = prefix(execution.info.execution_id);
    for (i, c) in SIGNALS.iter().enumerate() {
        stream.log_static(
            format!("{root}/signals/{}/{}", modality(i), c.name),
            &rerun::SeriesLines::new().with_names([format!("{} [{}]", c.name, c.unit)]),
        )?;
    }
    for c in &FEATURES {
        stream.log_static(
            format!("{root}/features/{}", c.name),
            &rerun::SeriesLines::new().with_names([format!("{} [{}]", c.name, c.unit)]),
        )?;
    }
    let label = match &execution.label.anomaly_type {
        Some(t) => format!(
            "anomalous: {t}\nonset {:.2} s, end {:.2} s\nparameters: {:?}",
            execution.label.onset_s.unwrap_or(f64::NAN),
            execution.label.end_s.unwrap_or(f64::NAN),
            execution.label.params
        ),
        None => "non-anomalous".to_string(),
    };
    let info = &execution.info;
    stream.log_static(
        format!("{root}/summary"),
        &rerun::TextDocument::new(format!(
            "execution {} — participant {}, set {}, {} with a {}\n{label}\nclosest approach to the mouth {:.1} mm, peak utensil contact {:.1} N, lip contact {}",
            info.execution_id,
            info.participant_id,
            info.set,
            info.food,
            info.utensil,
            info.min_tip_mouth_distance_m * 1000.0,
            info.max_contact_force_n,
            info.lip_contact
        )),
    )?;

    let mut last_phase: Option<Phase> = None;
    for s in &execution.samples {
        stream.set_duration_secs(TIMELINE, s.time_s);
        for (i, c) in SIGNALS.iter().enumerate() {
            stream.log(format!("{root}/signals/{}/{}", modality(i), c.name), &rerun::Scalars::new([s.signals[i]]))?;
        }
        if let Some(f) = s.features {
            for (c, v) in FEATURES.iter().zip(f) {
                stream.log(format!("{root}/features/{}", c.name), &rerun::Scalars::new([v]))?;
            }
        }
        if last_phase != Some(s.phase) {
            stream.log(format!("{root}/labels/phase"), &rerun::StateChange::single(s.phase.as_str()))?;
            last_phase = Some(s.phase);
        }
    }
    if let (Some(t), Some(onset), Some(end)) = (&execution.label.anomaly_type, execution.label.onset_s, execution.label.end_s) {
        stream.set_duration_secs(TIMELINE, onset);
        stream.log(
            format!("{root}/labels/anomaly"),
            &rerun::TextLog::new(format!("anomaly onset: {t}")).with_level(rerun::TextLogLevel::WARN),
        )?;
        stream.set_duration_secs(TIMELINE, end);
        stream.log(format!("{root}/labels/anomaly"), &rerun::TextLog::new(format!("anomaly end: {t}")))?;
    }
    Ok(())
}

/// A layout for one execution: the 3D scene beside signal plots grouped by modality,
/// the features, and the labels; with `detector`, a first tab with the score against
/// its thresholds and the latent state.
pub fn blueprint(execution_id: u32, detector: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Blueprint, Horizontal, Spatial3DView, Tabs, TextDocumentView, TextLogView, TimeSeriesView, Vertical};
    let root = prefix(execution_id);
    let plots: Vec<rerun::blueprint::ContainerLike> = ["sound", "force", "joint_torque", "spoon_position", "mouth_position"]
        .into_iter()
        .map(|m| TimeSeriesView::new(m).with_origin(format!("{root}/signals/{m}")).into())
        .collect();
    Blueprint::new(Horizontal::new([
        Vertical::new([
            Spatial3DView::new("scene").with_origin(format!("{root}/world")).into(),
            TextDocumentView::new("execution").with_origin(format!("{root}/summary")).into(),
            TextLogView::new("labels").with_origin(format!("{root}/labels")).into(),
        ])
        .into(),
        {
            let mut tabs: Vec<rerun::blueprint::ContainerLike> = Vec::new();
            if detector {
                tabs.push(
                    Vertical::new([
                        TimeSeriesView::new("anomaly score").with_origin(format!("{root}/detector/score")).into(),
                        TimeSeriesView::new("latent state").with_origin(format!("{root}/detector/latent")).into(),
                    ])
                    .with_name("detector")
                    .into(),
                );
            }
            tabs.push(Vertical::new(plots).with_name("17 signals").into());
            tabs.push(TimeSeriesView::new("4 features").with_origin(format!("{root}/features")).into());
            Tabs::new(tabs).into()
        },
    ]))
}
