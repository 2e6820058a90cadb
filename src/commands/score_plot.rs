//! The picture `feedlab score --plot` draws: the execution-level ROC curves of the
//! state-based and the fixed threshold, and score-over-time traces with their threshold
//! for a few normal and anomalous executions.

use crate::plot::{Chart, Figure, Line, Markers, Rgb, Shape, extent};
use feedlab_dataset::Execution;
use feedlab_detector::lstm_vae::ExecutionScores;
use feedlab_detector::metrics::{RocPoint, auc};
use plotters::prelude::SeriesLabelPosition;

const BLACK: Rgb = [20, 20, 20];
const GREY: Rgb = [150, 150, 150];
const BLUE: Rgb = [31, 119, 180];
const ORANGE: Rgb = [255, 127, 14];
const RED: Rgb = [214, 39, 40];

/// One execution's score over time with its threshold, onset and alarm.
fn trace(execution: &Execution, scores: &ExecutionScores, c: f64, alarm: Option<usize>) -> Chart {
    let thresholds: Vec<f64> = scores.expected.iter().map(|e| e + c).collect();
    let (t0, t1) = (scores.time_s.first().copied().unwrap_or(0.0), scores.time_s.last().copied().unwrap_or(1.0));
    let label = execution.label.anomaly_type.as_deref().unwrap_or("normal");
    let y_range = extent(scores.score.iter().chain(&thresholds).copied(), 0.05);
    let mut chart = Chart::new(format!("#{} {label}", execution.info.execution_id), ("time (s)", "score (NLL)"), t0..t1, y_range.clone());
    chart.legend = SeriesLabelPosition::UpperLeft;
    if let Some(onset) = execution.label.onset_s.filter(|t| (t0..=t1).contains(t)) {
        chart.lines.push(Line::new(GREY, 2, vec![(onset, y_range.start), (onset, y_range.end)]).dashed().labelled("onset"));
    }
    chart.lines.push(Line::new(BLACK, 1, scores.time_s.iter().copied().zip(scores.score.iter().copied()).collect()).labelled("score"));
    chart.lines.push(Line::new(RED, 2, scores.time_s.iter().copied().zip(thresholds).collect()).labelled("threshold"));
    if let Some(point) = alarm.and_then(|k| Some((*scores.time_s.get(k)?, *scores.score.get(k)?))) {
        chart.markers.push(Markers { label: Some("alarm".into()), colour: RED, shape: Shape::Dot(5), points: vec![point] });
    }
    chart
}

/// Draws the ROC curves (`curves`: label, points) and the traces of `shown` (at most 7).
pub fn draw(curves: &[(&str, &[RocPoint])], shown: &[(&Execution, &ExecutionScores, f64, Option<usize>)]) -> Figure {
    let mut roc = Chart::unit("execution-level ROC", ("false-positive rate", "true-positive rate"));
    roc.lines.push(Line::new([190, 190, 190], 1, vec![(0.0, 0.0), (1.0, 1.0)]).dashed());
    for (i, (label, points)) in curves.iter().enumerate() {
        let colour = if i == 0 { BLUE } else { ORANGE };
        roc.lines.push(
            Line::new(colour, 2, points.iter().map(|p| (p.fpr, p.tpr)).collect()).labelled(format!("{label}: AUC {:.3}", auc(points))),
        );
    }
    let charts = std::iter::once(roc).chain(shown.iter().take(7).map(|(e, s, c, alarm)| trace(e, s, *c, *alarm))).collect();
    Figure {
        size: (1500, 1000),
        title: "LSTM-VAE: execution-level ROC and anomaly scores".into(),
        grid: (2, 4),
        charts,
        footnote: Some("threshold: the state-based threshold at the calibrated c; dashed: the anomaly's onset; dot: the alarm".into()),
        row_labels: None,
    }
}
