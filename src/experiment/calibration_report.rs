//! The calibration section of a study's report: whether each method's c keeps its
//! false-alarm promise on held-out people, how it spreads over them, and what adapting
//! to a new person's first executions does.

use super::results::Results;
use crate::plot::{Band, Categories, Chart, Figure, Line, Markers, Shape};
use feedlab_detector::bootstrap::Interval;
use plotters::prelude::SeriesLabelPosition;
use std::fmt::Write as _;

/// A rate and its exact interval, in percent.
fn percent_interval(rate: f64, i: Option<Interval>) -> String {
    match i {
        Some(i) => format!("{:.1}% [{:.1}, {:.1}]", 100.0 * rate, 100.0 * i.lo, 100.0 * i.hi),
        None => format!("{:.1}%", 100.0 * rate),
    }
}

/// The promise of each calibrated c: target, realised false-alarm rate with its exact
/// interval, whether it lies in the target's binomial range, the detection rate, the
/// spread over people, the LSTM-VAE's own c beside it, and the adaptations.
pub fn tables(s: &mut String, results: &Results) {
    let calibrated: Vec<_> = results.rows.iter().filter_map(|r| r.summary.calibration.as_ref().map(|c| (r, c))).collect();
    if calibrated.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## False alarms on held-out people at the calibrated c\n");
    let _ = writeln!(
        s,
        "c is chosen in each fold on the training people's normal executions, each scored by a model fitted without its group (cross-fitting), so it reflects a person the model never saw. \
         Rates are on the held-out people's test executions, with exact 95% intervals; the promise holds when the realised rate lies in the range a detector at the target would give 95% of the time.\n"
    );
    let _ = writeln!(
        s,
        "| input | method | target (95% range) | false alarms | promise | detection | per-person false alarms (min–max) | own c (the LSTM-VAE's within its training people; an external detector's own threshold): false alarms, detection |\n|---|---|---|---|---|---|---|---|"
    );
    for (r, c) in &calibrated {
        let range = c.target_interval.map_or(String::new(), |i| format!(" ({:.1}–{:.1}%)", 100.0 * i.lo, 100.0 * i.hi));
        let promise = match c.keeps_promise() {
            Some(true) => "kept",
            Some(false) if c.false_alarm_rate > c.target_false_alarm_rate => "broken (too many)",
            Some(false) => "conservative",
            None => "–",
        };
        let rates: Vec<f64> = c.per_person.iter().filter(|p| p.1 > 0).map(|p| p.2 as f64 / p.1 as f64).collect();
        let spread = match (rates.iter().copied().reduce(f64::min), rates.iter().copied().reduce(f64::max)) {
            (Some(lo), Some(hi)) => format!("{:.0}–{:.0}%", 100.0 * lo, 100.0 * hi),
            _ => "–".into(),
        };
        let within = r.summary.calibration_within.as_ref().map_or("–".into(), |w| {
            format!("{}, {:.1}%", percent_interval(w.false_alarm_rate, w.false_alarm_interval), 100.0 * w.detection_rate)
        });
        let _ = writeln!(
            s,
            "| {} | {} | {:.1}%{range} | {} ({} of {}) | {promise} | {:.1}% | {spread} | {within} |",
            r.input,
            r.method.title(),
            100.0 * c.target_false_alarm_rate,
            percent_interval(c.false_alarm_rate, c.false_alarm_interval),
            c.false_alarms.1,
            c.false_alarms.0,
            100.0 * c.detection_rate,
        );
    }
    let adapted: Vec<_> = calibrated.iter().filter(|(_, c)| c.adapted.len() > 1).collect();
    if adapted.is_empty() {
        return;
    }
    let ks: Vec<usize> = adapted[0].1.adapted.iter().map(|a| a.k).collect();
    let _ = writeln!(
        s,
        "\n## After a new person's first k normal executions\n\nc re-centred on each held-out person by the median statistic of their first k normal executions against the calibration pool's median; those k are left out of the person's rates. False alarms (exact 95% interval) / detection.\n"
    );
    let head: Vec<String> = ks.iter().map(|k| format!("k = {k}")).collect();
    let _ = writeln!(s, "| input | method | {} |\n|---|---|{}", head.join(" | "), "---|".repeat(ks.len()));
    for (r, c) in adapted {
        let cells: Vec<String> = c
            .adapted
            .iter()
            .map(|a| format!("{} / {:.1}%", percent_interval(a.false_alarm_rate, Some(a.false_alarm_interval)), 100.0 * a.detection_rate))
            .collect();
        let _ = writeln!(s, "| {} | {} | {} |", r.input, r.method.title(), cells.join(" | "));
    }
}

/// Each held-out person's false-alarm rate at the calibrated c, per method on `input`,
/// against the target and the range a calibrated detector gives one person 95% of the time.
pub fn per_person_picture(results: &Results, input: &str) -> Option<Figure> {
    let rows: Vec<_> =
        results.rows.iter().filter(|r| r.input == input).filter_map(|r| r.summary.calibration.as_ref().map(|c| (r, c))).collect();
    if rows.is_empty() {
        return None;
    }
    let rates = |c: &feedlab_detector::evaluation::CalibrationCheck| -> Vec<f64> {
        c.per_person.iter().filter(|p| p.1 > 0).map(|p| 100.0 * p.2 as f64 / p.1 as f64).collect()
    };
    let target = 100.0 * rows[0].1.target_false_alarm_rate;
    let spreads: Vec<Spread> = rows
        .iter()
        .map(|(r, c)| Spread {
            method: r.method.title().to_string(),
            colour: super::report::colour(&r.method),
            rates: rates(c),
            pooled: 100.0 * c.false_alarm_rate,
        })
        .collect();
    let top = spreads.iter().flat_map(|s| s.rates.iter().copied()).fold(20.0_f64, f64::max).min(100.0) + 5.0;
    let mut chart = spread_chart("false alarms of one held-out person (%)", &spreads, target, &format!("target {target:.0}%"), top);
    // One person's normal test executions: the typical count, for the target's range.
    let mut counts: Vec<usize> = rows[0].1.per_person.iter().map(|p| p.1).collect();
    counts.sort_unstable();
    if let Some(&typical) = counts.get(counts.len() / 2) {
        let (lo, hi) = feedlab_detector::calibration::target_interval(typical, target / 100.0, 0.95);
        let right = spreads.len() as f64 - 0.4;
        chart.bands.push(Band { colour: [120, 160, 220], points: vec![(-0.6, 100.0 * lo, 100.0 * hi), (right, 100.0 * lo, 100.0 * hi)] });
    }
    Some(Figure {
        size: (1100, 560),
        title: format!("False alarms per held-out person at the cross-fitted c, {input}"),
        grid: (1, 1),
        charts: vec![chart],
        footnote: Some(format!(
            "{}: dots are people, the black bar the pooled rate; shaded: the range a detector at the target gives one person of {} normal executions 95% of the time",
            results.experiment,
            counts.get(counts.len() / 2).copied().unwrap_or(0)
        )),
        row_labels: None,
    })
}

/// One method's false-alarm rates over people or files (%), and its pooled rate.
pub struct Spread {
    /// Its title.
    pub method: String,
    /// Its colour.
    pub colour: crate::plot::Rgb,
    /// One rate per person or file, %.
    pub rates: Vec<f64>,
    /// The pooled rate, %.
    pub pooled: f64,
}

/// A chart of each method's rates side by side as dots, its pooled rate as a black bar,
/// and the target (%, labelled `target_label`) dashed, up to `top` %. The per-person and
/// the per-file pictures share it.
pub fn spread_chart(y_label: &str, spreads: &[Spread], target: f64, target_label: &str, top: f64) -> Chart {
    let n = spreads.len();
    let mut chart = Chart::new("", ("method", y_label), -0.6..n as f64 - 0.4, 0.0..top);
    chart.x_categories = Some(Categories(spreads.iter().map(|s| s.method.clone()).collect()));
    chart.legend = SeriesLabelPosition::UpperRight;
    chart
        .lines
        .push(Line::new([40, 40, 40], 2, vec![(-0.6, target), (n as f64 - 0.4, target)]).dashed().labelled(target_label.to_string()));
    for (k, s) in spreads.iter().enumerate() {
        // Spread side by side over 0.6 of the category's width.
        let step = 0.6 / s.rates.len().max(1) as f64;
        let dots =
            s.rates.iter().enumerate().map(|(j, &v)| (k as f64 + step * (j as f64 - (s.rates.len() as f64 - 1.0) / 2.0), v)).collect();
        chart.markers.push(Markers { label: None, colour: s.colour, shape: Shape::Dot(4), points: dots });
        chart.lines.push(Line::new([0, 0, 0], 3, vec![(k as f64 - 0.35, s.pooled), (k as f64 + 0.35, s.pooled)]));
    }
    chart
}
