//! The anomaly picture: for each anomaly type, one anomalous execution's feeding window
//! (the 4 features, or the 17 raw signals) over the band of nominal executions, with the
//! onset marked.

use crate::plot::{Band, Chart, Figure, Line, Rgb, extent};
use feedlab_dataset::Execution;
use feedlab_dataset::channels::{FEATURES, SIGNALS};
use std::collections::BTreeMap;

const BAND: Rgb = [120, 150, 200];
const MEDIAN: Rgb = [60, 90, 160];
const ANOMALY: Rgb = [210, 40, 40];
const ONSET: Rgb = [20, 20, 20];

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

/// (time, min, max) per step, and (time, median) per step.
type NominalBand = (Vec<(f64, f64, f64)>, Vec<(f64, f64)>);

/// The nominal band of channel `c` over `nominal`, on the shortest window's steps.
fn band(nominal: &[&Execution], raw: bool, c: usize) -> NominalBand {
    let series: Vec<Vec<(f64, f64)>> = nominal.iter().map(|e| window(e, raw, c)).collect();
    let len = series.iter().map(Vec::len).min().unwrap_or(0);
    let (mut band, mut median) = (Vec::with_capacity(len), Vec::with_capacity(len));
    for i in 0..len {
        let mut column: Vec<f64> = series.iter().filter_map(|s| s.get(i).map(|p| p.1)).collect();
        column.sort_by(f64::total_cmp);
        let t = series.first().and_then(|s| s.get(i)).map_or(0.0, |p| p.0);
        if let (Some(lo), Some(hi), Some(mid)) = (column.first(), column.last(), column.get(column.len() / 2)) {
            band.push((t, *lo, *hi));
            median.push((t, *mid));
        }
    }
    (band, median)
}

/// Normal executions per set the band is drawn from, at most: the picture's memory does
/// not grow with the dataset.
pub const MAX_NOMINAL_PER_SET: usize = 256;

/// What the picture shows, gathered from executions offered one at a time in dataset
/// order: the first anomalous execution of each type, and the first
/// [`MAX_NOMINAL_PER_SET`] normal executions of each set.
#[derive(Debug, Default)]
pub struct Examples {
    anomalous: BTreeMap<String, Execution>,
    normal: BTreeMap<String, Vec<Execution>>,
}

impl Examples {
    /// Keeps `e` if the picture needs it.
    pub fn offer(&mut self, e: &Execution) {
        match e.label.anomaly_type.as_deref() {
            Some(t) if !self.anomalous.contains_key(t) => {
                self.anomalous.insert(t.to_string(), e.clone());
            }
            Some(_) => {}
            None => {
                let kept = self.normal.entry(e.info.set.clone()).or_default();
                if kept.len() < MAX_NOMINAL_PER_SET {
                    // The band reads the feeding window alone.
                    let mut window = Execution { samples: e.feeding_window().cloned().collect(), ..e.clone() };
                    window.samples.shrink_to_fit();
                    kept.push(window);
                }
            }
        }
    }
}

/// Draws the grid (anomaly types down, channels across); `None` when the dataset has
/// no anomalies.
pub fn draw(picked: &Examples, raw: bool) -> Option<Figure> {
    let channels: Vec<(&str, &str)> =
        if raw { SIGNALS.iter().map(|c| (c.name, c.unit)).collect() } else { FEATURES.iter().map(|c| (c.name, c.unit)).collect() };
    let examples = &picked.anomalous;
    if examples.is_empty() {
        return None;
    }
    // The nominal band comes from normal executions of the examples' sets.
    let nominal: Vec<&Execution> =
        picked.normal.iter().filter(|(set, _)| examples.values().any(|a| &a.info.set == *set)).flat_map(|(_, kept)| kept.iter()).collect();
    let bands: Vec<_> = (0..channels.len()).map(|c| band(&nominal, raw, c)).collect();
    let mut charts = Vec::new();
    for example in examples.values() {
        let start = example.feeding_window().next().map_or(0.0, |s| s.time_s);
        for (c, (name, unit)) in channels.iter().enumerate() {
            let series = window(example, raw, c);
            let (band, median) = bands.get(c).cloned().unwrap_or_default();
            let values = band.iter().flat_map(|b| [b.1, b.2]).chain(series.iter().map(|p| p.1));
            let duration = band.last().map_or(7.0, |b| b.0).max(series.last().map_or(0.0, |p| p.0));
            let mut chart = Chart::new(*name, ("time in the feeding window (s)", unit), 0.0..duration, extent(values, 0.05));
            chart.bands.push(Band { colour: BAND, points: band });
            chart.lines.push(Line::new(MEDIAN, 1, median));
            chart.lines.push(Line::new(ANOMALY, 2, series));
            if let Some(onset) = example.label.onset_s {
                let x = (onset - start).clamp(0.0, duration);
                chart.lines.push(Line::new(ONSET, 1, vec![(x, chart.y_range.start), (x, chart.y_range.end)]).dashed());
            }
            charts.push(chart);
        }
    }
    let (rows, cols) = (examples.len(), channels.len());
    Some(Figure {
        size: (300 + 330 * cols as u32, 60 + 210 * rows as u32),
        title: format!("One anomalous execution per type (red) over {} nominal executions (band: min to max, line: median)", nominal.len()),
        grid: (rows, cols),
        charts,
        footnote: Some("dashed: the anomaly's onset".into()),
        row_labels: Some(examples.keys().map(|k| k.to_string()).collect()),
    })
}
