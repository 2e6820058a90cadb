//! The difficulty section of a study's report: how far the learnt methods spread, what
//! a one-liner achieves per anomaly type beside the detectors, the nuisance cues, the
//! between-participant share of nominal variation, and detection by anomaly size.

use super::results::{Results, interval_text};
use crate::canvas::Canvas;
use feedlab_detector::difficulty::{ChosenCue, Difficulty};
use super::results::MethodId;
use feedlab_detector::method::Method;
use std::fmt::Write;

/// A one-liner at or above this AUC solves its type (the bar).
pub const SOLVED_AUC: f64 = 0.95;
/// How far from 0.5 a nuisance cue may be before the report points at it.
pub const NUISANCE_BAND: f64 = 0.1;

/// The best and worst of the five learnt methods on `input`, and best minus worst with
/// its paired interval.
pub fn spread(results: &Results, input: &str) -> Option<(MethodId, MethodId, f64, feedlab_detector::bootstrap::Interval)> {
    let learnt: Vec<_> = results.rows.iter().filter(|r| r.input == input && matches!(&r.method, MethodId::Ours(m) if Method::LEARNT.contains(m))).collect();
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
    let _ = writeln!(s, "\n### Between-participant share of nominal variance (ICC(1), normal executions)\n");
    let _ = writeln!(s, "| descriptor | ICC |\n|---|---|");
    for (name, v) in &d.icc {
        let _ = writeln!(s, "| {name} | {} |", v.map_or("–".into(), |x| format!("{x:.2}")));
    }
    severity(&mut s, results, &inputs);
    s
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
    let solved: Vec<&str> = d.one_liner_per_type.iter().filter(|(_, c)| c.auc >= SOLVED_AUC).map(|(t, _)| t.as_str()).collect();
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
                    r.by_severity.get(t).map_or("–".into(), |ps| ps.iter().map(|p| format!("{:.2}", p.auc)).collect::<Vec<_>>().join(" / "))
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
/// (black bar), on an AUC axis from 0.3 to 1 with grid lines every 0.1.
pub fn picture(results: &Results, input: &str) -> Option<Canvas> {
    let d = results.difficulty.as_ref()?;
    let rows: Vec<_> = results.rows.iter().filter(|r| r.input == input && !r.method.is(Method::Random)).collect();
    let types: Vec<&String> = d.one_liner_per_type.keys().collect();
    let (x0, y0, width, height) = (250.0, 60.0, 560.0, 24.0 * (types.len() + 1) as f64);
    let mut c = Canvas::new(1100, (y0 + height + 80.0) as usize);
    c.text(20, 12, &format!("AUC per anomaly type, {input}"), [20, 20, 20], 2);
    let subtitle = format!("{}: dots are the methods, the black bar the best one-liner (chosen on the training folds)", results.experiment);
    c.text(20, 36, &subtitle, [60, 60, 60], 1);
    let (lo, hi) = (0.3, 1.0);
    let x_of = |auc: f64| x0 + (auc.clamp(lo, hi) - lo) / (hi - lo) * width;
    for k in 0..=7 {
        let auc = lo + 0.1 * f64::from(k);
        c.line((x_of(auc), y0), (x_of(auc), y0 + height), [215, 215, 215], 1);
        c.text(x_of(auc) as i64 - 12, (y0 + height + 8.0) as i64, &format!("{auc:.1}"), [60, 60, 60], 1);
    }
    c.text((x0 + width / 2.0 - 40.0) as i64, (y0 + height + 24.0) as i64, "execution AUC", [20, 20, 20], 1);
    let all = std::iter::once("all types").chain(types.iter().map(|t| t.as_str()));
    for (i, t) in all.enumerate() {
        let y = y0 + 12.0 + 24.0 * i as f64;
        c.text(10, y as i64 - 4, t, [20, 20, 20], 1);
        let one = if i == 0 { d.one_liner_pooled.auc } else { d.one_liner_per_type[t].auc };
        c.fill(x_of(one) as i64 - 1, y as i64 - 9, x_of(one) as i64 + 1, y as i64 + 9, [0, 0, 0], 1.0);
        for r in &rows {
            let auc = if i == 0 { Some(r.summary.auc) } else { r.summary.auc_per_type.get(t).copied() };
            if let Some(auc) = auc.filter(|a| a.is_finite()) {
                let x = x_of(auc) as i64;
                c.fill(x - 3, y as i64 - 3, x + 3, y as i64 + 3, super::report::colour(&r.method), 0.85);
            }
        }
    }
    c.fill(850, 70, 852, 84, [0, 0, 0], 1.0);
    c.text(862, 72, "best one-liner", [20, 20, 20], 1);
    for (k, r) in rows.iter().enumerate() {
        let y = 96 + 20 * k as i64;
        c.fill(846, y, 856, y + 10, super::report::colour(&r.method), 1.0);
        c.text(862, y + 1, r.method.title(), [20, 20, 20], 1);
    }
    Some(c)
}

/// Detection by anomaly size on `input`: for each method, the mean over anomaly types of
/// each size third's AUC, smallest to largest, on an AUC axis from 0.4 to 1.
pub fn severity_picture(results: &Results, input: &str) -> Option<Canvas> {
    let rows: Vec<_> = results.rows.iter().filter(|r| r.input == input && !r.by_severity.is_empty()).collect();
    if rows.is_empty() {
        return None;
    }
    let (x0, y0, width, height) = (90.0, 70.0, 520.0, 420.0);
    let (lo, hi) = (0.4, 1.0);
    let mut c = Canvas::new(960, 580);
    c.text(20, 12, &format!("AUC by anomaly size, {input}"), [20, 20, 20], 2);
    c.text(20, 36, &format!("{}: mean over the anomaly types of each third of their size range", results.experiment), [60, 60, 60], 1);
    let y_of = |auc: f64| y0 + height - (auc.clamp(lo, hi) - lo) / (hi - lo) * height;
    let x_of = |k: usize| x0 + width * (0.1 + 0.4 * k as f64);
    for k in 0..=6 {
        let auc = lo + 0.1 * f64::from(k);
        c.line((x0, y_of(auc)), (x0 + width, y_of(auc)), [215, 215, 215], 1);
        c.text(x0 as i64 - 36, y_of(auc) as i64 - 4, &format!("{auc:.1}"), [60, 60, 60], 1);
    }
    for (k, label) in ["smallest third", "middle third", "largest third"].iter().enumerate() {
        c.text(x_of(k) as i64 - 4 * label.len() as i64, (y0 + height + 12.0) as i64, label, [20, 20, 20], 1);
    }
    c.text(10, (y0 - 20.0) as i64, "execution AUC", [20, 20, 20], 1);
    for (i, r) in rows.iter().enumerate() {
        let means: Vec<f64> = (0..3)
            .map(|k| {
                let v: Vec<f64> = r.by_severity.values().filter_map(|parts| parts.get(k)).map(|p| p.auc).filter(|a| a.is_finite()).collect();
                v.iter().sum::<f64>() / v.len().max(1) as f64
            })
            .collect();
        let colour = super::report::colour(&r.method);
        for k in 0..2 {
            c.line((x_of(k), y_of(means[k])), (x_of(k + 1), y_of(means[k + 1])), colour, 3);
        }
        c.fill(650, 80 + 22 * i as i64, 664, 92 + 22 * i as i64, colour, 1.0);
        c.text(672, 82 + 22 * i as i64, r.method.title(), [20, 20, 20], 1);
    }
    Some(c)
}
