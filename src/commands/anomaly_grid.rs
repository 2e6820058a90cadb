//! The anomaly picture: for each anomaly type, one anomalous execution's feeding window
//! (the 4 features, or the 17 raw signals) over the band of nominal executions, with the
//! onset marked.

use crate::canvas::{Canvas, Rgb};
use feedlab_dataset::channels::{FEATURES, SIGNALS};
use feedlab_dataset::{Dataset, Execution};
use std::collections::BTreeMap;

const PANEL_W: i64 = 250;
const PANEL_H: i64 = 110;
const GAP: i64 = 14;
const LEFT: i64 = 230;
const TOP: i64 = 56;
const BAND: Rgb = [120, 150, 200];
const MEDIAN: Rgb = [60, 90, 160];
const ANOMALY: Rgb = [210, 40, 40];
const ONSET: Rgb = [20, 20, 20];
const INK: Rgb = [30, 30, 30];

/// The feeding-window values of channel `c` of an execution, with their times relative
/// to the window's start.
fn window(e: &Execution, raw: bool, c: usize) -> Vec<(f64, f64)> {
    let mut w = e.feeding_window().peekable();
    let start = w.peek().map_or(0.0, |s| s.time_s);
    w.filter_map(|s| {
        let v = if raw { Some(s.signals[c]) } else { s.features.map(|f| f[c]) };
        v.map(|v| (s.time_s - start, v))
    })
    .collect()
}

/// Draws the grid; returns the canvas, or `None` when the dataset has no anomalies.
pub fn draw(dataset: &Dataset, raw: bool) -> Option<Canvas> {
    let names: Vec<&str> = if raw { SIGNALS.iter().map(|c| c.name).collect() } else { FEATURES.iter().map(|c| c.name).collect() };
    let units: Vec<&str> = if raw { SIGNALS.iter().map(|c| c.unit).collect() } else { FEATURES.iter().map(|c| c.unit).collect() };
    // One example per type: the first of its kind in dataset order.
    let mut examples: BTreeMap<&str, &Execution> = BTreeMap::new();
    for e in &dataset.executions {
        if let Some(t) = e.label.anomaly_type.as_deref() {
            examples.entry(t).or_insert(e);
        }
    }
    if examples.is_empty() {
        return None;
    }
    // The nominal band comes from normal executions of the examples' sets.
    let nominal: Vec<&Execution> = dataset
        .executions
        .iter()
        .filter(|e| !e.label.is_anomalous() && examples.values().any(|a| a.info.set == e.info.set))
        .collect();
    let columns = names.len() as i64;
    let width = LEFT + columns * (PANEL_W + GAP) + 10;
    let height = TOP + examples.len() as i64 * (PANEL_H + GAP) + 30;
    let mut canvas = Canvas::new(width as usize, height as usize);
    let title = format!(
        "one anomalous execution per type (red) over {} nominal executions (band: min-max, line: median); black: onset",
        nominal.len()
    );
    canvas.text(10, 10, &title, INK, 1);
    for (c, name) in names.iter().enumerate() {
        canvas.text(LEFT + c as i64 * (PANEL_W + GAP), TOP - 18, &format!("{name} [{}]", units[c]), INK, 1);
    }

    for (c, _) in names.iter().enumerate() {
        let nominal_series: Vec<Vec<(f64, f64)>> = nominal.iter().map(|e| window(e, raw, c)).collect();
        let len = nominal_series.iter().map(Vec::len).min().unwrap_or(0);
        let mut lo = vec![f64::INFINITY; len];
        let mut hi = vec![f64::NEG_INFINITY; len];
        let mut median = vec![0.0; len];
        for i in 0..len {
            let mut column: Vec<f64> = nominal_series.iter().map(|s| s[i].1).collect();
            column.sort_by(f64::total_cmp);
            lo[i] = column[0];
            hi[i] = column[column.len() - 1];
            median[i] = column[column.len() / 2];
        }
        let times: Vec<f64> = nominal_series.first().map(|s| s.iter().take(len).map(|p| p.0).collect()).unwrap_or_default();
        let duration = times.last().copied().unwrap_or(7.0).max(1e-9);

        for (row, (kind, example)) in examples.iter().enumerate() {
            let x0 = LEFT + c as i64 * (PANEL_W + GAP);
            let y0 = TOP + row as i64 * (PANEL_H + GAP);
            if c == 0 {
                canvas.text(10, y0 + PANEL_H / 2 - 4, kind, INK, 1);
            }
            let series = window(example, raw, c);
            let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in lo.iter().chain(hi.iter()).chain(series.iter().map(|p| &p.1)) {
                vmin = vmin.min(*v);
                vmax = vmax.max(*v);
            }
            if vmax <= vmin || !vmax.is_finite() || !vmin.is_finite() {
                vmax = vmin + 1.0;
            }
            let pad = 0.05 * (vmax - vmin);
            let (vmin, vmax) = (vmin - pad, vmax + pad);
            let px = |t: f64| x0 as f64 + t / duration * PANEL_W as f64;
            let py = |v: f64| (y0 + PANEL_H) as f64 - (v - vmin) / (vmax - vmin) * PANEL_H as f64;
            canvas.fill(x0, y0, x0 + PANEL_W, y0 + PANEL_H, [246, 246, 246], 1.0);
            for i in 0..len {
                let x = px(times[i]).round() as i64;
                let (a, b) = (py(hi[i]).round() as i64, py(lo[i]).round() as i64);
                canvas.fill(x, a, x + 2, b, BAND, 0.35);
            }
            for i in 1..len {
                canvas.line((px(times[i - 1]), py(median[i - 1])), (px(times[i]), py(median[i])), MEDIAN, 1);
            }
            for pair in series.windows(2) {
                canvas.line((px(pair[0].0), py(pair[0].1)), (px(pair[1].0), py(pair[1].1)), ANOMALY, 2);
            }
            // The onset, relative to the window's start (clamped to the panel).
            let start = example.feeding_window().next().map_or(0.0, |s| s.time_s);
            if let Some(onset) = example.label.onset_s {
                let x = px((onset - start).clamp(0.0, duration));
                for y in (y0..y0 + PANEL_H).step_by(4) {
                    canvas.line((x, y as f64), (x, (y + 2) as f64), ONSET, 1);
                }
            }
            canvas.text(x0 + 2, y0 + 2, &format!("{vmax:.3}"), INK, 1);
            canvas.text(x0 + 2, y0 + PANEL_H - 10, &format!("{vmin:.3}"), INK, 1);
        }
    }
    canvas.text(LEFT, height - 20, "time in the feeding window, 0 to 7 s", INK, 1);
    Some(canvas)
}
