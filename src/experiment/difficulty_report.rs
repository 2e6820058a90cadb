//! The difficulty section of a study's report: how far the learnt methods spread, what
//! a one-liner achieves per anomaly type beside the detectors, the nuisance cues, the
//! between-participant share of nominal variation, and detection by anomaly size.

use super::results::MethodId;
use super::results::{Results, interval_text};
use crate::plot::{Categories, Chart, Figure, Line, Markers, Shape};
use feedlab_detector::difficulty::{ChosenCue, Difficulty};
use feedlab_detector::method::Method;
use plotters::prelude::SeriesLabelPosition;
use std::fmt::Write;

/// A one-liner at or above this AUC solves its type (the bar).
pub const SOLVED_AUC: f64 = 0.95;

/// The anomaly types a one-liner solves (AUC at least [`SOLVED_AUC`]).
pub fn solved_types(d: &Difficulty) -> Vec<&str> {
    d.one_liner_per_type.iter().filter(|(_, c)| c.auc >= SOLVED_AUC).map(|(t, _)| t.as_str()).collect()
}
/// How far from 0.5 a nuisance cue may be before the report points at it.
pub const NUISANCE_BAND: f64 = 0.1;

/// The best and worst of the five learnt methods on `input`, and best minus worst with
/// its paired interval.
pub fn spread(results: &Results, input: &str) -> Option<(MethodId, MethodId, f64, feedlab_detector::bootstrap::Interval)> {
    let learnt: Vec<_> =
        results.rows.iter().filter(|r| r.input == input && matches!(&r.method, MethodId::Ours(m) if Method::LEARNT.contains(m))).collect();
    let best = learnt.iter().max_by(|a, b| a.summary.auc.total_cmp(&b.summary.auc))?;
    let worst = learnt.iter().min_by(|a, b| a.summary.auc.total_cmp(&b.summary.auc))?;
    let c = results.comparisons.iter().find(|c| {
        c.input == input && ((c.first == best.method && c.second == worst.method) || (c.first == worst.method && c.second == best.method))
    })?;
    let d = &c.difference;
    let (diff, interval) = if c.first == best.method {
        (d.difference, d.interval)
    } else {
        (-d.difference, feedlab_detector::bootstrap::Interval { lo: -d.interval.hi, hi: -d.interval.lo })
    };
    Some((best.method.clone(), worst.method.clone(), diff, interval))
}

fn cue(c: &ChosenCue) -> String {
    format!("`{}` ({} of {} folds)", c.cue, c.chosen_in, c.folds)
}

/// The Markdown section (empty for results without a difficulty report).
pub fn markdown(results: &Results) -> String {
    let mut s = String::new();
    let Some(d) = &results.difficulty else { return s };
    let inputs = super::report::inputs(results);
    let _ = writeln!(s, "\n## Difficulty\n");
    let _ = writeln!(s, "### Spread of the five learnt methods (best minus worst, paired interval)\n");
    let _ = writeln!(s, "| input | best | worst | difference | interval |\n|---|---|---|---|---|");
    for input in &inputs {
        if let Some((best, worst, diff, interval)) = spread(results, input) {
            let _ = writeln!(s, "| {input} | {} | {} | {diff:.3} | {} |", best.title(), worst.title(), interval_text(Some(interval)));
        }
    }
    one_liners(&mut s, results, d);
    let _ = writeln!(s, "\n### Nuisance cues as detectors, scored as they are (near 0.5 when labels do not leak through them)\n");
    let _ = writeln!(s, "| cue | AUC | interval |\n|---|---|---|");
    for c in &d.nuisance {
        let flag = if (c.auc - 0.5).abs() > NUISANCE_BAND { " (outside 0.5 ± 0.1)" } else { "" };
        let _ = writeln!(s, "| {} | {:.3}{flag} | {} |", c.cue, c.auc, c.auc_interval);
    }
    icc_table(&mut s, d);
    ablation_table(&mut s, results, d);
    severity(&mut s, results, &inputs);
    s
}

/// What the literature says of a descriptor's spread between people, where it says
/// anything (docs/src/realism.md, "People", has the sources in full).
fn icc_source(name: &str) -> &'static str {
    match name {
        "behaviour.lip_force_n" => {
            "ICC 0.83 within a session (Hägg 2008), R 0.90 across days (Wood 1992); between-person CV 0.30 (Kugimiya 2021)"
        }
        "behaviour.chewing_hz" => "ICC 0.88 across days (Po 2011)",
        "behaviour.acceptance_s" => "none for a robot's spoon: pooled 0.3 ± 0.1 s mouth-opening lead (HHCD), split as ICC 0.76 [EST]",
        "behaviour.take_s" => "pooled 0.9 ± 0.5 s utensil at the mouth (HHCD), split as ICC 0.76 [EST]",
        "behaviour.lean_m" | "behaviour.head_motion_m" => "none [EST]",
        "behaviour.hold_s" | "hold_at_mouth_s" | "feeding_window_s" => "follows from the take's timing",
        _ => "",
    }
}

fn icc_table(s: &mut String, d: &Difficulty) {
    let _ = writeln!(s, "\n### Between-participant share of nominal variance (ICC(1), normal executions)\n");
    let _ = writeln!(
        s,
        "Signal descriptors come from what the detectors see; `behaviour.*` are the values the simulator drew (ground truth).\n"
    );
    let _ = writeln!(s, "| descriptor | ICC | between-person CV | source |\n|---|---|---|---|");
    let text = |v: Option<&Option<f64>>| v.copied().flatten().map_or("–".into(), |x| format!("{x:.2}"));
    for (name, v) in &d.icc {
        let _ = writeln!(s, "| {name} | {} | {} | {} |", text(Some(v)), text(d.between_cv.get(name)), icc_source(name));
    }
}

fn ablation_table(s: &mut String, results: &Results, d: &Difficulty) {
    if results.ablation.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n### Ablation: one part of reality switched back to ideal\n");
    let _ = writeln!(
        s,
        "Each part regenerates the dataset from the same scenario and seed with that part ideal (`[difficulty] ablate`). The difference is its AUC minus the realistic dataset's, paired over participants (95% interval).\n"
    );
    let _ = writeln!(
        s,
        "| part ideal | types a one-liner solves | input | method | AUC | interval | minus realistic | interval |\n|---|---|---|---|---|---|---|---|"
    );
    for r in results.rows.iter().filter(|r| super::ablation::METHODS.iter().any(|m| r.method == MethodId::Ours(*m))) {
        let a = &r.summary;
        let _ = writeln!(
            s,
            "| none (realistic) | {} | {} | {} | {:.3} | {} | | |",
            solved_types(d).len(),
            r.input,
            r.method.title(),
            a.auc,
            a.auc_interval
        );
    }
    for entry in &results.ablation {
        for r in &entry.rows {
            let a = &r.summary;
            let diff = entry.differences.iter().find(|d| d.input == r.input && d.method == r.method).map(|d| d.difference);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.3} | {} | {} | {} |",
                entry.part,
                entry.one_liner_solved,
                r.input,
                r.method.title(),
                a.auc,
                a.auc_interval,
                diff.map_or("–".into(), |d| format!("{:+.3}", d.difference)),
                interval_text(diff.map(|d| d.interval))
            );
        }
    }
}

fn one_liners(s: &mut String, results: &Results, d: &Difficulty) {
    let _ = writeln!(s, "\n### Best one-liner per anomaly type (Wu & Keogh), chosen on the training folds only\n");
    let _ = writeln!(s, "| anomaly type | one-liner | AUC | interval | best detector | its AUC |\n|---|---|---|---|---|---|");
    let best_detector = |t: Option<&str>| {
        results
            .rows
            .iter()
            .filter(|r| !r.method.is(Method::Random))
            .filter_map(|r| {
                let auc = match t {
                    Some(t) => *r.summary.auc_per_type.get(t)?,
                    None => r.summary.auc,
                };
                Some((format!("{} ({})", r.method.title(), r.input), auc))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or_default()
    };
    for (t, c) in &d.one_liner_per_type {
        let (name, auc) = best_detector(Some(t));
        let _ = writeln!(s, "| {t} | {} | {:.3} | {} | {name} | {auc:.3} |", cue(c), c.auc, c.auc_interval);
    }
    let (name, auc) = best_detector(None);
    let p = &d.one_liner_pooled;
    let _ = writeln!(s, "| **all types** | {} | {:.3} | {} | {name} | {auc:.3} |", cue(p), p.auc, p.auc_interval);
    let solved = solved_types(d);
    let _ = writeln!(
        s,
        "\nSolved by a one-liner (AUC ≥ {SOLVED_AUC}): {} of {} types{}.",
        solved.len(),
        d.one_liner_per_type.len(),
        if solved.is_empty() { String::new() } else { format!(" ({})", solved.join(", ")) }
    );
}

fn severity(s: &mut String, results: &Results, inputs: &[String]) {
    for input in inputs {
        let rows: Vec<_> = results.rows.iter().filter(|r| &r.input == input && !r.by_severity.is_empty()).collect();
        let Some(first) = rows.first() else { continue };
        let _ = writeln!(s, "\n### AUC by anomaly size, {input}: smallest / middle / largest third of each type\n");
        let _ = writeln!(s, "| anomaly type | size ranges | {} |", rows.iter().map(|r| r.method.title()).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(s, "|---|---|{}", "---|".repeat(rows.len()));
        for (t, parts) in &first.by_severity {
            let ranges: Vec<String> = parts.iter().map(|p| format!("{:.3}–{:.3}", p.severity[0], p.severity[1])).collect();
            let cells: Vec<String> = rows
                .iter()
                .map(|r| {
                    r.by_severity
                        .get(t)
                        .map_or("–".into(), |ps| ps.iter().map(|p| format!("{:.2}", p.auc)).collect::<Vec<_>>().join(" / "))
                })
                .collect();
            let _ = writeln!(s, "| {t} | {} | {} |", ranges.join(" / "), cells.join(" | "));
        }
        let _ = writeln!(s, "\nMedian detection delay (s) at the 10%-false-positive operating point, same thirds:\n");
        let _ = writeln!(s, "| anomaly type | {} |", rows.iter().map(|r| r.method.title()).collect::<Vec<_>>().join(" | "));
        let _ = writeln!(s, "|---|{}", "---|".repeat(rows.len()));
        for t in first.by_severity.keys() {
            let cells: Vec<String> = rows
                .iter()
                .map(|r| {
                    r.by_severity.get(t).map_or("–".into(), |ps| {
                        ps.iter().map(|p| p.delay_median_s.map_or("–".into(), |d| format!("{d:.2}"))).collect::<Vec<_>>().join(" / ")
                    })
                })
                .collect();
            let _ = writeln!(s, "| {t} | {} |", cells.join(" | "));
        }
    }
}

/// Per anomaly type of `input`: each method's AUC (coloured dots) beside the one-liner's
/// (black bar), on an AUC axis from 0.3 to 1.
pub fn picture(results: &Results, input: &str) -> Option<Figure> {
    let d = results.difficulty.as_ref()?;
    let rows: Vec<_> = results.rows.iter().filter(|r| r.input == input && !r.method.is(Method::Random)).collect();
    let types: Vec<String> = std::iter::once("all types".to_string()).chain(d.one_liner_per_type.keys().cloned()).collect();
    // Category k is drawn at y = n - 1 - k, so the list reads from the top.
    let n = types.len();
    let y = |k: usize| (n - 1 - k) as f64;
    let mut chart = Chart::new("", ("execution AUC", ""), 0.3..1.0, -0.5..n as f64 - 0.5);
    chart.y_categories = Some(Categories(types.iter().rev().cloned().collect()));
    chart.legend = SeriesLabelPosition::UpperLeft;
    let one_liners = std::iter::once(d.one_liner_pooled.auc).chain(d.one_liner_per_type.values().map(|c| c.auc));
    chart.markers.push(Markers {
        label: Some("best one-liner".into()),
        colour: [0, 0, 0],
        shape: Shape::Bar(9),
        points: one_liners.enumerate().map(|(k, a)| (a.clamp(0.3, 1.0), y(k))).collect(),
    });
    for r in &rows {
        let aucs = types.iter().enumerate().filter_map(|(k, t)| {
            let auc = if k == 0 { Some(r.summary.auc) } else { r.summary.auc_per_type.get(t).copied() };
            auc.filter(|a| a.is_finite()).map(|a| (a.clamp(0.3, 1.0), y(k)))
        });
        chart.markers.push(Markers {
            label: Some(r.method.title().to_string()),
            colour: super::report::colour(&r.method),
            shape: Shape::Dot(4),
            points: aucs.collect(),
        });
    }
    Some(Figure {
        size: (1100, 160 + 30 * n as u32),
        title: format!("AUC per anomaly type, {input}"),
        grid: (1, 1),
        charts: vec![chart],
        footnote: Some(format!(
            "{}: dots are the methods, the black bar the best one-liner (chosen on the training folds); AUCs below 0.3 drawn at 0.3",
            results.experiment
        )),
        row_labels: None,
    })
}

/// Detection by anomaly size on `input`: for each method, the mean over anomaly types of
/// each size third's AUC, smallest to largest.
pub fn severity_picture(results: &Results, input: &str) -> Option<Figure> {
    let rows: Vec<_> = results.rows.iter().filter(|r| r.input == input && !r.by_severity.is_empty()).collect();
    if rows.is_empty() {
        return None;
    }
    let mut chart =
        Chart::new("", ("size of the anomaly, within its type's range", "execution AUC (mean over types)"), -0.2..2.2, 0.4..1.0);
    chart.x_categories = Some(Categories(["smallest third", "middle third", "largest third"].map(String::from).to_vec()));
    for r in &rows {
        let means: Vec<(f64, f64)> = (0..3)
            .map(|k| {
                let v: Vec<f64> =
                    r.by_severity.values().filter_map(|parts| parts.get(k)).map(|p| p.auc).filter(|a| a.is_finite()).collect();
                (k as f64, v.iter().sum::<f64>() / v.len().max(1) as f64)
            })
            .collect();
        chart.lines.push(Line::new(super::report::colour(&r.method), 3, means).labelled(r.method.title()));
    }
    Some(Figure {
        size: (960, 640),
        title: format!("AUC by anomaly size, {input}"),
        grid: (1, 1),
        charts: vec![chart],
        footnote: Some(format!("{}: mean over the anomaly types of each third of their size range", results.experiment)),
        row_labels: None,
    })
}
