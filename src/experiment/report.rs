//! The report of an experiment: the table like the paper's Table I (Markdown, CSV),
//! the extra metrics, and ROC curves as pictures.

use super::results::{MethodId, Results};
use crate::plot::{Chart, Figure, Line, Rgb};
use anyhow::{Context, Result};
use feedlab_detector::method::Method;
use feedlab_detector::metrics::RocPoint;
use plotters::prelude::SeriesLabelPosition;
use std::fmt::Write as _;
use std::path::Path;

/// The paper's Table I (AUC), for the side-by-side column.
pub fn paper_auc(input: &str, method: &MethodId) -> Option<f64> {
    let MethodId::Ours(method) = method else { return None };
    let row = match input {
        "features4" => [0.5121, 0.7427, 0.8121, 0.8123, 0.7995, 0.8564],
        "raw17" => [0.5052, 0.7376, f64::NAN, 0.8012, 0.8075, 0.8710],
        _ => return None,
    };
    let i = match method {
        Method::Random => 0,
        Method::Osvm => 1,
        Method::HmmGp => 2,
        Method::Ae => 3,
        Method::EncDecAd => 4,
        Method::LstmVae => 5,
        Method::LstmVaeFixed | Method::NominalBand | Method::HotellingT2 | Method::PcaT2Q => return None,
    };
    Some(row[i]).filter(|v| v.is_finite())
}

/// The inputs of `results`, in row order.
pub(crate) fn inputs(results: &Results) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in &results.rows {
        if !v.contains(&r.input) {
            v.push(r.input.clone());
        }
    }
    v
}

fn methods(results: &Results) -> Vec<MethodId> {
    let mut v: Vec<MethodId> = Vec::new();
    for r in &results.rows {
        if !v.contains(&r.method) {
            v.push(r.method.clone());
        }
    }
    v
}

fn cell(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.4}"))
}

/// The Markdown report.
pub fn markdown(results: &Results) -> String {
    let ms = methods(results);
    let mut s = String::new();
    let d = &results.dataset;
    let _ = writeln!(s, "# {} — leave-one-person-out AUC\n", results.experiment);
    let _ = writeln!(
        s,
        "Dataset `{}` (scenario `{}`, seed {}): {} executions, {} anomalous, {} participants (folds). Wall time {:.0} s.\n",
        d.path, d.scenario, d.seed, d.executions, d.anomalous, d.participants, results.duration_secs
    );
    let header = |s: &mut String, first: &str| {
        let _ = writeln!(s, "| {first} | {} |", ms.iter().map(|m| m.title()).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(ms.len()));
    };
    let confidence = 100.0 * results.config.evaluation.bootstrap.confidence;
    let _ = writeln!(
        s,
        "## AUC with its {confidence:.0}% interval (bootstrap over participants, {} resamples; the paper's in parentheses)\n",
        results.config.evaluation.bootstrap.resamples
    );
    header(&mut s, "input");
    for input in inputs(results) {
        let cells: Vec<String> = ms
            .iter()
            .map(|m| {
                let ours = results.row(&input, m).map_or("–".into(), |r| format!("{:.3} {}", r.summary.auc, r.summary.auc_interval));
                match paper_auc(&input, m) {
                    Some(p) => format!("{ours} ({p:.3})"),
                    None => ours,
                }
            })
            .collect();
        let _ = writeln!(s, "| {input} | {} |", cells.join(" | "));
    }
    super::calibration_report::tables(&mut s, results);
    for (title, f) in [
        (
            "True-positive rate at 5% false positives",
            (|r: &super::results::Row| Some(r.summary.tpr_at_low_fpr)) as fn(&super::results::Row) -> Option<f64>,
        ),
        ("Median detection delay after onset at 10% false positives (s)", |r| r.summary.delay_median_s),
        ("90th-percentile detection delay at 10% false positives (s)", |r| r.summary.delay_p90_s),
        ("Wall time of all folds, fit and score (s)", |r| Some(r.duration_secs)),
    ] {
        let _ = writeln!(s, "\n## {title}\n");
        header(&mut s, "input");
        for input in inputs(results) {
            let cells: Vec<String> = ms.iter().map(|m| cell(results.row(&input, m).and_then(f))).collect();
            let _ = writeln!(s, "| {input} | {} |", cells.join(" | "));
        }
    }
    for input in inputs(results) {
        let _ = writeln!(s, "\n## Paired AUC differences, {input} (row minus column, {confidence:.0}% interval)\n");
        let _ = writeln!(s, "| first | second | difference | interval |\n|---|---|---|---|");
        for c in results.comparisons.iter().filter(|c| c.input == input) {
            let d = &c.difference;
            let sure = if d.interval.lo > 0.0 || d.interval.hi < 0.0 { " *" } else { "" };
            let _ = writeln!(
                s,
                "| {} | {} | {:+.3}{sure} | {} |",
                c.first.title(),
                c.second.title(),
                d.difference,
                super::results::interval_text(Some(d.interval))
            );
        }
        let _ = writeln!(s, "\n\\* the interval excludes 0.");
    }
    if !results.transfer.is_empty() {
        let _ = writeln!(
            s,
            "\n## Across robots: AUC tested on the other robot minus tested on the training robot ({confidence:.0}% paired interval over participants)\n"
        );
        let _ = writeln!(s, "| tested across | tested within | method | difference | interval |\n|---|---|---|---|---|");
        for t in &results.transfer {
            let d = &t.difference;
            let sure = if d.interval.lo > 0.0 || d.interval.hi < 0.0 { " *" } else { "" };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:+.3}{sure} | {} |",
                t.across,
                t.within,
                t.method.title(),
                d.difference,
                super::results::interval_text(Some(d.interval))
            );
        }
        let _ = writeln!(s, "\n\\* the interval excludes 0.");
    }
    for input in inputs(results) {
        let _ = writeln!(s, "\n## AUC per anomaly type, {input}\n");
        header(&mut s, "anomaly type");
        let mut types: Vec<String> = results.rows.iter().flat_map(|r| r.summary.auc_per_type.keys().cloned()).collect();
        types.sort();
        types.dedup();
        for t in types {
            let cells: Vec<String> = ms
                .iter()
                .map(|m| {
                    let Some(r) = results.row(&input, m) else { return "–".into() };
                    let interval = r.summary.auc_per_type_interval.get(&t).map_or(String::new(), |i| format!(" {i}"));
                    format!("{}{interval}", cell(r.summary.auc_per_type.get(&t).copied()))
                })
                .collect();
            let _ = writeln!(s, "| {t} | {} |", cells.join(" | "));
        }
    }
    s.push_str(&super::difficulty_report::markdown(results));
    s
}

/// Long-format CSV: input, method, metric, anomaly type, value.
pub fn csv(results: &Results) -> String {
    let mut s = String::from("input,method,metric,anomaly_type,value\n");
    for r in &results.rows {
        let m = r.method.name();
        let _ = writeln!(s, "{},{m},auc,,{}", r.input, r.summary.auc);
        let _ = writeln!(s, "{},{m},auc_lo,,{}", r.input, r.summary.auc_interval.lo);
        let _ = writeln!(s, "{},{m},auc_hi,,{}", r.input, r.summary.auc_interval.hi);
        let _ = writeln!(s, "{},{m},tpr_at_5pct_fpr,,{}", r.input, r.summary.tpr_at_low_fpr);
        for (name, v) in [("delay_median_s", r.summary.delay_median_s), ("delay_p90_s", r.summary.delay_p90_s)] {
            let _ = writeln!(s, "{},{m},{name},,{}", r.input, v.map_or(String::new(), |x| x.to_string()));
        }
        let _ = writeln!(s, "{},{m},duration_secs,,{}", r.input, r.duration_secs);
        for (t, v) in &r.summary.auc_per_type {
            let _ = writeln!(s, "{},{m},auc,{t},{v}", r.input);
            if let Some(i) = r.summary.auc_per_type_interval.get(t) {
                let _ = writeln!(s, "{},{m},auc_lo,{t},{}\n{},{m},auc_hi,{t},{}", r.input, i.lo, r.input, i.hi);
            }
        }
    }
    s
}

/// One colour per method of [`Method::ALL`] (the length ties them at compile time).
const COLOURS: [Rgb; Method::ALL.len()] = [
    [127, 127, 127],
    [23, 190, 207],
    [255, 127, 14],
    [44, 160, 44],
    [148, 103, 189],
    [140, 86, 75],
    [31, 119, 180],
    [214, 39, 40],
    [227, 119, 194],
    [188, 189, 34],
];

/// Colours of external methods, in the order they were given (distinct from ours).
const EXTERNAL_COLOURS: [Rgb; 4] = [[0, 0, 0], [255, 187, 120], [152, 223, 138], [197, 176, 213]];

pub(crate) fn colour(m: &MethodId) -> Rgb {
    match m {
        MethodId::Ours(m) => COLOURS[Method::ALL.iter().position(|x| x == m).unwrap_or(0)],
        MethodId::External(name) => EXTERNAL_COLOURS[name.bytes().map(usize::from).sum::<usize>() % EXTERNAL_COLOURS.len()],
    }
}

/// A labelled, coloured curve of (x, y) points on the unit square.
pub type Curve = (String, Rgb, Vec<(f64, f64)>);

/// ROC curves of `curves` in one picture.
pub fn roc_picture(title: &str, curves: &[(String, Rgb, &[RocPoint])]) -> Figure {
    let xy: Vec<Curve> = curves.iter().map(|(l, c, pts)| (l.clone(), *c, pts.iter().map(|p| (p.fpr, p.tpr)).collect())).collect();
    curve_picture(title, ("false-positive rate (share of normal executions flagged)", "true-positive rate"), &xy, true)
}

/// Curves on the unit square (with the chance diagonal when `diagonal`), and a legend.
pub fn curve_picture(title: &str, labels: (&str, &str), curves: &[Curve], diagonal: bool) -> Figure {
    let mut chart = Chart::unit("", labels);
    if diagonal {
        chart.lines.push(Line::new([170, 170, 170], 1, vec![(0.0, 0.0), (1.0, 1.0)]).dashed().labelled("chance"));
    } else {
        chart.legend = SeriesLabelPosition::LowerLeft;
    }
    chart.lines.extend(curves.iter().map(|(label, c, points)| Line::new(*c, 2, points.clone()).labelled(label.clone())));
    Figure { size: (900, 760), title: title.to_string(), grid: (1, 1), charts: vec![chart], footnote: None, row_labels: None }
}

/// Writes results.json, and the report drawn from it, into `dir`.
pub fn write(dir: &Path, results: &Results) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    feedlab_dataset::atomic::write_file(&dir.join("results.json"), &serde_json::to_vec_pretty(results)?)?;
    write_report(dir, results)
}

/// Writes table.md, results.csv and the pictures of `results` into `dir`.
pub fn write_report(dir: &Path, results: &Results) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let put = |name: &str, bytes: &[u8]| -> Result<()> { Ok(feedlab_dataset::atomic::write_file(&dir.join(name), bytes)?) };
    put("table.md", markdown(results).as_bytes())?;
    put("results.csv", csv(results).as_bytes())?;
    for input in inputs(results) {
        let curves: Vec<(String, Rgb, &[RocPoint])> = results
            .rows
            .iter()
            .filter(|r| r.input == input && !r.method.is(Method::LstmVaeFixed))
            .map(|r| (format!("{} {:.3}", r.method.title(), r.summary.auc), colour(&r.method), r.summary.roc.as_slice()))
            .collect();
        roc_picture(&format!("{}: ROC, {input}", results.experiment), &curves).save(&dir.join(format!("roc_{input}.png")))?;
        let vae: Vec<(String, Rgb, &[RocPoint])> = results
            .rows
            .iter()
            .filter(|r| r.input == input && (r.method.is(Method::LstmVae) || r.method.is(Method::LstmVaeFixed)))
            .map(|r| {
                let label = if r.method.is(Method::LstmVae) { "state-based" } else { "fixed" };
                (format!("{label} {:.3}", r.summary.auc), colour(&r.method), r.summary.roc.as_slice())
            })
            .collect();
        if vae.len() == 2 {
            roc_picture(&format!("LSTM-VAE thresholds, {input}"), &vae).save(&dir.join(format!("thresholds_{input}.png")))?;
        }
        if let Some(picture) = super::difficulty_report::picture(results, &input) {
            picture.save(&dir.join(format!("difficulty_{input}.png")))?;
        }
        if let Some(picture) = super::difficulty_report::severity_picture(results, &input) {
            picture.save(&dir.join(format!("severity_{input}.png")))?;
        }
        if let Some(picture) = super::calibration_report::per_person_picture(results, &input) {
            picture.save(&dir.join(format!("false_alarms_{input}.png")))?;
        }
    }
    Ok(())
}
