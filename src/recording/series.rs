//! A point-wise study in Rerun: every test series' channels and labelled segments, and
//! each method's per-step margin against its constant c with its alarms, on the `time`
//! timeline, so a missed segment or a false alarm can be looked at.

use super::execution::TIMELINE;
use crate::experiment::series_study::StepScores;
use anyhow::Result;
use feedlab_dataset::series::{Series, SeriesDataset, TEST_SET};
use rerun::RecordingStream;

/// Entity path of one series.
pub fn prefix(series_id: u32) -> String {
    format!("series/{series_id:04}")
}

/// A tab per series: its signals above, the methods' margins below.
pub fn blueprint<'a>(series: impl Iterator<Item = &'a Series>) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Blueprint, Tabs, TimeSeriesView, Vertical};
    let tabs: Vec<rerun::blueprint::ContainerLike> = series
        .map(|s| {
            let p = prefix(s.series_id);
            Vertical::new([
                TimeSeriesView::new(format!("{} signals", s.file)).with_origin(format!("{p}/signals")).into(),
                TimeSeriesView::new("label").with_origin(format!("{p}/label")).into(),
                TimeSeriesView::new("margins").with_origin(format!("{p}/methods")).into(),
            ])
            .into()
        })
        .collect();
    Blueprint::new(Tabs::new(tabs))
}

/// Logs one series' signals, label and segment starts.
pub fn log_series(stream: &RecordingStream, s: &Series, channels: &[String]) -> Result<()> {
    let p = prefix(s.series_id);
    for name in channels {
        stream.log_static(format!("{p}/signals/{name}"), &rerun::SeriesLines::new().with_names([name.as_str()]))?;
    }
    stream.log_static(format!("{p}/label"), &rerun::SeriesLines::new().with_names(["labelled anomalous (0/1)"]))?;
    let starts: Vec<usize> = s.segments().iter().map(|r| r.start).collect();
    for k in 0..s.len() {
        stream.set_duration_secs(TIMELINE, s.time_s[k]);
        for (name, v) in channels.iter().zip(&s.values[k]) {
            stream.log(format!("{p}/signals/{name}"), &rerun::Scalars::new([*v]))?;
        }
        stream.log(format!("{p}/label"), &rerun::Scalars::new([f64::from(u8::from(s.anomalous[k]))]))?;
        if starts.contains(&k) {
            stream.log(format!("{p}/events"), &rerun::TextLog::new("labelled anomaly starts").with_level(rerun::TextLogLevel::WARN))?;
        }
    }
    Ok(())
}

/// Logs the test series of `dataset` and every method's margins, c and alarms.
pub fn log(stream: &RecordingStream, dataset: &SeriesDataset, scores: &[StepScores]) -> Result<()> {
    let channels = dataset.manifest.channel_names();
    for s in dataset.of_set(TEST_SET) {
        log_series(stream, s, &channels)?;
    }
    for m in scores {
        log_margins(stream, m)?;
    }
    Ok(())
}

/// Logs one method's margins, c and alarms on each of its series.
pub fn log_margins(stream: &RecordingStream, m: &StepScores) -> Result<()> {
    for scored in &m.series {
        let root = format!("{}/methods/{}/{}", prefix(scored.series_id), m.input, m.method.name());
        stream.log_static(format!("{root}/margin"), &rerun::SeriesLines::new().with_names([format!("{} margin", m.method.title())]))?;
        stream.log_static(format!("{root}/c"), &rerun::SeriesLines::new().with_names([format!("c {:.3}", m.c)]))?;
        stream.log_static(format!("{root}/alarm"), &rerun::SeriesPoints::new().with_names([format!("{} alarm", m.method.title())]))?;
        let alarms = scored.alarms(m.c);
        for (k, t) in scored.time_s.iter().enumerate() {
            stream.set_duration_secs(TIMELINE, *t);
            // Margins of -inf (nothing to say at this step) would break the plot's scale.
            if scored.margin[k].is_finite() {
                stream.log(format!("{root}/margin"), &rerun::Scalars::new([scored.margin[k]]))?;
            }
            stream.log(format!("{root}/c"), &rerun::Scalars::new([m.c]))?;
            if alarms[k] {
                stream.log(format!("{root}/alarm"), &rerun::Scalars::new([scored.margin[k]]))?;
            }
        }
    }
    Ok(())
}
