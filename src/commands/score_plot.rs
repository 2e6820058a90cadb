//! The picture `feedlab score --plot` draws: the execution-level ROC curves of the
//! state-based and the fixed threshold, and score-over-time traces with their threshold
//! for a few normal and anomalous executions.

use crate::canvas::{Canvas, Rgb};
use feedlab_dataset::Execution;
use feedlab_detector::lstm_vae::ExecutionScores;
use feedlab_detector::metrics::{RocPoint, auc};

const BLACK: Rgb = [20, 20, 20];
const GREY: Rgb = [160, 160, 160];
const BLUE: Rgb = [31, 119, 180];
const ORANGE: Rgb = [255, 127, 14];
const RED: Rgb = [214, 39, 40];

/// A rectangle in pixels mapping data ranges.
struct Panel {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

impl Panel {
    fn at(&self, (vx, vy): (f64, f64)) -> (f64, f64) {
        let u = (vx - self.x_range.0) / (self.x_range.1 - self.x_range.0).max(1e-12);
        let v = (vy - self.y_range.0) / (self.y_range.1 - self.y_range.0).max(1e-12);
        (self.x + u.clamp(0.0, 1.0) * self.w, self.y + self.h - v.clamp(0.0, 1.0) * self.h)
    }

    fn frame(&self, canvas: &mut Canvas) {
        let (x0, y0, x1, y1) = (self.x, self.y, self.x + self.w, self.y + self.h);
        for (a, b) in [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))] {
            canvas.line(a, b, GREY, 1);
        }
    }

    fn polyline(&self, canvas: &mut Canvas, points: &[(f64, f64)], colour: Rgb, thickness: i64) {
        for w in points.windows(2) {
            canvas.line(self.at(w[0]), self.at(w[1]), colour, thickness);
        }
    }
}

/// Draws the ROC curves (`curves`: label, colour, points) and the traces of `shown`.
pub fn draw(curves: &[(&str, &[RocPoint])], shown: &[(&Execution, &ExecutionScores, f64, Option<usize>)]) -> Canvas {
    let mut canvas = Canvas::new(1280, 760);
    canvas.text(20, 12, "LSTM-VAE: execution-level ROC and anomaly scores", BLACK, 2);

    let roc = Panel { x: 60.0, y: 90.0, w: 420.0, h: 420.0, x_range: (0.0, 1.0), y_range: (0.0, 1.0) };
    roc.frame(&mut canvas);
    roc.polyline(&mut canvas, &[(0.0, 0.0), (1.0, 1.0)], GREY, 1);
    for (i, (label, points)) in curves.iter().enumerate() {
        let colour = if i == 0 { BLUE } else { ORANGE };
        let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.fpr, p.tpr)).collect();
        roc.polyline(&mut canvas, &xy, colour, 3);
        canvas.text(80, 530 + 22 * i as i64, &format!("{label}: AUC {:.3}", auc(points)), colour, 2);
    }
    canvas.text(200, 515 + 22 * curves.len() as i64 + 20, "false-positive rate", BLACK, 1);
    canvas.text(8, 70, "true-positive rate", BLACK, 1);

    let (cols, rows) = (2, 3);
    for (i, (execution, scores, c, alarm)) in shown.iter().take(cols * rows).enumerate() {
        let (col, row) = (i % cols, i / cols);
        let (t0, t1) = (scores.time_s[0], scores.time_s[scores.time_s.len() - 1]);
        let thresholds: Vec<f64> = scores.expected.iter().map(|e| e + c).collect();
        let lo = scores.score.iter().chain(&thresholds).copied().fold(f64::INFINITY, f64::min);
        let hi = scores.score.iter().chain(&thresholds).copied().fold(f64::NEG_INFINITY, f64::max);
        let panel = Panel {
            x: 560.0 + col as f64 * 360.0,
            y: 90.0 + row as f64 * 220.0,
            w: 330.0,
            h: 170.0,
            x_range: (t0, t1),
            y_range: (lo, hi + 0.05 * (hi - lo)),
        };
        panel.frame(&mut canvas);
        let label = execution.label.anomaly_type.as_deref().unwrap_or("normal");
        canvas.text(panel.x as i64, panel.y as i64 - 14, &format!("#{} {label}", execution.info.execution_id), BLACK, 1);
        if let Some(onset) = execution.label.onset_s.filter(|t| *t >= t0 && *t <= t1) {
            panel.polyline(&mut canvas, &[(onset, lo), (onset, hi)], GREY, 2);
        }
        let trace: Vec<(f64, f64)> = scores.time_s.iter().copied().zip(scores.score.iter().copied()).collect();
        panel.polyline(&mut canvas, &trace, BLACK, 1);
        let eta: Vec<(f64, f64)> = scores.time_s.iter().copied().zip(thresholds.iter().copied()).collect();
        panel.polyline(&mut canvas, &eta, RED, 2);
        if let Some(k) = alarm {
            let (x, y) = panel.at((scores.time_s[*k], scores.score[*k]));
            canvas.fill(x as i64 - 4, y as i64 - 4, x as i64 + 4, y as i64 + 4, RED, 1.0);
        }
    }
    canvas.text(560, 740, "black: score  red: state-based threshold  grey: anomaly onset  square: alarm", BLACK, 1);
    canvas
}
