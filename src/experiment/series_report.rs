//! The point-wise study's report: table.md, results.csv, results.json, scores.parquet
//! (every test step's margin and alarm per method) and ROC/PR pictures per input.

use super::calibration_report::{Spread, spread_chart};
use super::report::{colour, curve_picture};
use super::results::MethodId;
use super::series_study::{SeriesResults, SeriesRow, StepScores};
use crate::plot::Figure;
use anyhow::{Context, Result};
use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array};
use arrow_schema::{DataType, Field};
use feedlab_detector::method::Method;
use feedlab_detector::pointwise::FileFalseAlarms;
use feedlab_detector::small_data::FitPlan;
use std::path::Path;
use std::sync::Arc;

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "—".into(), |v| format!("{v:.2}"))
}

/// Precision, recall, F1, F1-PA, false- and missed-alarm rates, ROC-AUC, PR-AUC: the
/// columns both tables share, in order.
fn rates(s: &feedlab_detector::pointwise::PointwiseSummary) -> [f64; 8] {
    [s.precision, s.recall, s.f1, s.f1_point_adjusted, s.false_alarm_rate, s.missed_alarm_rate, s.roc_auc, s.pr_auc]
}

/// The results as a Markdown table per input.
pub fn markdown(results: &SeriesResults) -> String {
    let d = &results.dataset;
    let p = &results.config.pointwise;
    let mut out = format!(
        "# {}: point-wise evaluation\n\nDataset `{}`: {} channels at {} Hz; {} training series ({} samples), {} test series ({} samples, {} anomalous in {} segments). Run time {:.1} s.\n\n\
         Every step is a prediction. Precision, recall and F1 are point-wise; F1-PA is the point-adjusted F1 (a segment counts whole once any of its steps alarms), shown for comparison with the literature only. \
         The alarm constant c is the {} quantile of each method's margins on held-out normal training chunks ({} samples each), so its target false-alarm rate is 1 minus that; test labels choose nothing. \
         The best F1 (oracle) column picks the threshold with the test labels: it is not a detector's result, and is there only for comparison with papers that report it.\n",
        results.experiment,
        d.path,
        d.channels.len(),
        d.sample_rate_hz,
        d.series.0,
        d.samples.0,
        d.series.1,
        d.samples.1,
        d.anomalous_samples,
        d.segments,
        results.duration_secs,
        p.threshold_quantile,
        p.steps,
    );
    out += &normalisation_line(&results.normalisation, p.normalise);
    if !results.drifting.is_empty() {
        let list: Vec<String> = results.drifting.iter().map(|d| format!("`{}` {:.2}", d.channel, d.rise_sd)).collect();
        out += &format!(
            "\nLeft out of input `all` because their training rows drift (`drifting = \"exclude\"`; the median over training series of the least-squares rise across a series, in its standard deviations, above `drift_limit` {}): {}. A per-step detector judges each row against the training rows, and a channel moving through its range while they were recorded puts every later row outside them; `drifting = \"keep\"` keeps them.\n",
            p.drift_limit,
            list.join(", ")
        );
    }
    if p.whiten {
        out += &format!(
            "Each input's channels were then whitened (`whiten = true`) by the covariance of the same training rows ({}).\n",
            if results.normalisation.applied == "per-series" { "each file's own" } else { "all of them" }
        );
    }
    let scales = p.scales();
    if scales.len() > 1 {
        out += &format!(
            "Every margin series (held-out chunks and test series alike; not external scores) was scored at {} time scales (`scales`, causal moving means over {} steps){}; each scale was put in common units by its held-out margins (0 at their median, 1 at their {} quantile) and a step's margin is the largest of them, so a short spike counts at scale 1 and a long small shift at the longest scale. c was chosen on the combined held-out margins.\n",
            scales.len(),
            scales.iter().map(usize::to_string).collect::<Vec<_>>().join(", "),
            if p.relative_steps > 0 { " and each made relative as below" } else { "" },
            p.threshold_quantile
        );
    } else if scales[0] > 1 {
        out += &format!(
            "Every margin series (held-out chunks and test series alike; not external scores) was smoothed by a causal moving mean over {} steps (`scales = [{}]`) before c was chosen and the metrics taken.\n",
            scales[0], scales[0]
        );
    }
    if p.relative_steps > 0 {
        out += &format!(
            "Every margin was then taken relative to its own series' past (`relative_steps`): its robust z, (margin - median) / MAD over the last {} margins of its series, a file's held-out training chunks in time order coming before its test series; c was chosen on the held-out chunks' relative margins.\n",
            p.relative_steps
        );
    }
    if p.fit == feedlab_detector::pointwise::Fit::PerSeries {
        out += "One model per file (`fit = \"per-series\"`), fitted on that file's own training rows, its c chosen on that file's held-out training chunks; each file's margins are shown less its own c, so c = 0 below. No model is saved for `feedlab detect` (each is of one file's run only; `fit = \"pooled\"` saves one).\n";
    }
    let mut inputs: Vec<&str> = results.rows.iter().map(|r| r.input.as_str()).collect();
    inputs.dedup();
    for input in inputs {
        out += &format!(
            "\n## Input `{input}`\n\n| Method | Precision | Recall | F1 [95% interval over series] | F1-PA | False-alarm rate (target {:.3}) [interval] | Missed-alarm rate | ROC-AUC [interval] | PR-AUC | Segments found | Median delay (s) | Execution AUC | c | Best F1 (oracle) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
            1.0 - p.threshold_quantile
        );
        for r in results.rows.iter().filter(|r| r.input == input) {
            let s = &r.summary;
            let mut rates: Vec<String> = rates(s).iter().map(|v| format!("{v:.3}")).collect();
            for (k, interval) in [(2, s.f1_interval), (4, s.false_alarm_interval), (6, s.roc_auc_interval)] {
                if let Some(i) = interval {
                    rates[k] += &format!(" {i}");
                }
            }
            out += &format!(
                "| {} | {} | {}/{} | {} | {} | {:.3} | {:.3} |\n",
                r.method.title(),
                rates.join(" | "),
                s.segments_detected,
                s.segments,
                opt(s.delay_median_s),
                s.execution_auc.map_or_else(|| "—".into(), |v| format!("{v:.3}")),
                s.threshold_c,
                s.best_f1_oracle,
            );
        }
        let rows: Vec<&SeriesRow> = results.rows.iter().filter(|r| r.input == input).collect();
        out += &per_file_table(&rows, 1.0 - p.threshold_quantile, p.steps);
        out += &plan_line(&rows, p.adapt_small_data);
        out += &training_line(&rows);
    }
    out
}

/// Whether c keeps its promise file by file: the pooled false-alarm rate against the
/// target, the spread of the files' rates, and the files above twice the target (an
/// external detector's threshold is its own, so it has no target here).
fn per_file_table(rows: &[&SeriesRow], target: f64, memory_steps: usize) -> String {
    let mut out = format!(
        "\nFalse alarms per test file at c (target {:.1}%; a file's steps are not independent, so no binomial range is given). *Away from anomalies*: the normal steps more than a chunk ({memory_steps} steps) after any anomalous one, where neither a model's state nor a moving mean still holds an anomaly; the held-out chunks c was chosen on are all of that kind, so this is the rate c promises. *Before any anomaly*: the normal steps before each series' first anomalous one, where the system is still in the state its training rows were in (after an anomaly it may settle elsewhere, labelled normal):\n\n| Method | false alarms (all files) | away from anomalies | before any anomaly | per file: min / median / max | files above {:.1}% (2x target) | worst file |\n|---|---|---|---|---|---|---|\n",
        100.0 * target,
        200.0 * target
    );
    for r in rows {
        let files: Vec<&FileFalseAlarms> = r.summary.per_file.iter().filter(|f| f.normal_steps > 0).collect();
        let mut rates: Vec<f64> = files.iter().map(|f| f.rate()).collect();
        rates.sort_by(f64::total_cmp);
        let Some(worst) = files.iter().max_by(|a, b| a.rate().total_cmp(&b.rate())) else { continue };
        let ours = matches!(r.method, MethodId::Ours(_));
        let above = if ours {
            format!("{} of {}", rates.iter().filter(|&&v| v > 2.0 * target).count(), rates.len())
        } else {
            "– (own threshold)".into()
        };
        let rates_of = feedlab_detector::pointwise::false_alarm_rates(&r.summary.per_file);
        out += &format!(
            "| {} | {:.1}% | {:.1}% | {} | {:.1}% / {:.1}% / {:.1}% | {above} | {} ({:.1}%) |\n",
            r.method.title(),
            100.0 * r.summary.false_alarm_rate,
            100.0 * rates_of.away,
            rates_of.before_any.map_or_else(|| "–".to_string(), |v| format!("{:.1}%", 100.0 * v)),
            100.0 * rates[0],
            100.0 * rates[rates.len() / 2],
            100.0 * rates[rates.len() - 1],
            worst.file,
            100.0 * worst.rate()
        );
    }
    out
}

/// Each test file's false-alarm rate at c, per method of ours on `input`, against the
/// target: how the point-wise promise spreads over runs.
fn per_file_picture(results: &SeriesResults, input: &str) -> Option<Figure> {
    let rows: Vec<&SeriesRow> = results.rows.iter().filter(|r| r.input == input && matches!(r.method, MethodId::Ours(_))).collect();
    if rows.is_empty() {
        return None;
    }
    let n = rows.len();
    let rates =
        |r: &SeriesRow| -> Vec<f64> { r.summary.per_file.iter().filter(|f| f.normal_steps > 0).map(|f| 100.0 * f.rate()).collect() };
    let spreads: Vec<Spread> = rows
        .iter()
        .map(|r| Spread {
            method: r.method.title().to_string(),
            colour: colour(&r.method),
            rates: rates(r),
            pooled: 100.0 * r.summary.false_alarm_rate,
        })
        .collect();
    let top = spreads.iter().flat_map(|s| s.rates.iter().copied()).fold(5.0_f64, f64::max).min(100.0) * 1.05;
    let target = 100.0 * (1.0 - results.config.pointwise.threshold_quantile);
    let chart = spread_chart("false alarms of one test file (%)", &spreads, target, &format!("target {target:.1}%"), top);
    Some(Figure {
        size: ((150 * n as u32).max(1100), 560),
        title: format!("False alarms per test file at c, {input}"),
        grid: (1, 1),
        charts: vec![chart],
        footnote: Some(format!("{}: dots are test files, the black bar the pooled rate over all their normal steps", results.experiment)),
        row_labels: None,
    })
}

/// `a` or `a–b` for the smallest and largest of `values`.
fn span(values: impl Iterator<Item = usize>) -> String {
    let v: Vec<usize> = values.collect();
    match (v.iter().min(), v.iter().max()) {
        (Some(a), Some(b)) if a == b => a.to_string(),
        (Some(a), Some(b)) => format!("{a}–{b}"),
        _ => "—".into(),
    }
}

/// What the small-data rules changed for one input's models, in a sentence (nothing
/// when they changed nothing). With the rules off (`adapt`) only the LSTM-VAE's batch
/// can differ from the study's, capped at the chunks there are, and the line says so.
fn plan_line(rows: &[&SeriesRow], adapt: bool) -> String {
    let Some(first) = rows.first() else { return String::new() };
    let adapted: Vec<&FitPlan> = first.plans.iter().filter(|p| p.adapted).collect();
    if adapted.is_empty() {
        return String::new();
    }
    let what = if adapt {
        "were adapted (`pointwise.adapt_small_data`)"
    } else {
        "had their batch capped at their chunks (`pointwise.adapt_small_data = false`: otherwise as given)"
    };
    let mut line = format!(
        "\nSmall data: {} of {} model fits {what}; they fitted on chunks starting every {} samples ({} chunks per fit)",
        adapted.len(),
        first.plans.len(),
        span(adapted.iter().map(|p| p.stride)),
        span(adapted.iter().map(|p| p.fit_chunks)),
    );
    if let Some(vae) = rows.iter().find(|r| r.method.is(Method::LstmVae) || r.method.is(Method::LstmVaeFixed)) {
        let plans = &vae.plans;
        line += &format!(
            "; the LSTM-VAE trained with batch {}, patience {} epochs, at most {} epochs",
            span(plans.iter().map(|p| p.batch_size)),
            span(plans.iter().map(|p| p.patience)),
            span(plans.iter().map(|p| p.max_epochs)),
        );
    }
    line + ".\n"
}

/// How the LSTM-VAE's training ended for one input's fits, in a sentence, so that a fit
/// cut short by the epoch bound is seen (nothing without an LSTM-VAE).
fn training_line(rows: &[&SeriesRow]) -> String {
    let Some(trained) = rows.iter().map(|r| &r.trained).find(|t| !t.is_empty()) else { return String::new() };
    let bounded = trained.iter().filter(|t| !t.stopped_early).count();
    let mut line = format!(
        "\nLSTM-VAE training: {} epochs run, the weights of epoch {} kept; {} of {} fits stopped by the patience rule",
        span(trained.iter().map(|t| t.epochs)),
        span(trained.iter().map(|t| t.best_epoch)),
        trained.len() - bounded,
        trained.len(),
    );
    if bounded > 0 {
        line += &format!(", {bounded} ran into `lstm_vae.training.max_epochs` (more epochs may help)");
    }
    line + ".\n"
}

/// The results as CSV, one row per (input, method).
pub fn csv(results: &SeriesResults) -> String {
    let mut out = String::from(
        "input,method,precision,recall,f1,f1_point_adjusted,false_alarm_rate,missed_alarm_rate,roc_auc,pr_auc,segments,segments_detected,delay_median_s,execution_auc,threshold_c,best_f1_oracle,duration_secs\n",
    );
    for r in &results.rows {
        let s = &r.summary;
        let rates: Vec<String> = rates(s).iter().map(f64::to_string).collect();
        out += &format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            r.input,
            r.method.name(),
            rates.join(","),
            s.segments,
            s.segments_detected,
            s.delay_median_s.map_or_else(String::new, |v| v.to_string()),
            s.execution_auc.map_or_else(String::new, |v| v.to_string()),
            s.threshold_c,
            s.best_f1_oracle,
            r.duration_secs
        );
    }
    out
}

fn write_scores(path: &Path, scores: &[StepScores]) -> Result<()> {
    let (mut input, mut method, mut series, mut time, mut label, mut margin, mut alarm) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for s in scores {
        for ser in &s.series {
            let n = ser.margin.len();
            input.extend(std::iter::repeat_n(s.input.clone(), n));
            method.extend(std::iter::repeat_n(s.method.name(), n));
            series.extend(std::iter::repeat_n(ser.series_id, n));
            time.extend_from_slice(&ser.time_s);
            label.extend_from_slice(&ser.anomalous);
            margin.extend_from_slice(&ser.margin);
            alarm.extend(ser.alarms(s.c));
        }
    }
    let columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("input", DataType::Utf8, false), Arc::new(StringArray::from(input))),
        (Field::new("method", DataType::Utf8, false), Arc::new(StringArray::from(method))),
        (Field::new("series_id", DataType::UInt32, false), Arc::new(UInt32Array::from(series))),
        (Field::new("time_s", DataType::Float64, false), Arc::new(Float64Array::from(time))),
        (Field::new("anomalous", DataType::Boolean, false), Arc::new(BooleanArray::from(label))),
        (Field::new("margin", DataType::Float64, false), Arc::new(Float64Array::from(margin))),
        (Field::new("alarm", DataType::Boolean, false), Arc::new(BooleanArray::from(alarm))),
    ];
    Ok(feedlab_dataset::parquet_io::write_columns(path, columns)?)
}

/// Writes the report into `dir`.
pub fn write(dir: &Path, results: &SeriesResults, scores: &[StepScores]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let put = |name: &str, bytes: &[u8]| -> Result<()> { Ok(feedlab_dataset::atomic::write_file(&dir.join(name), bytes)?) };
    put("results.json", &serde_json::to_vec_pretty(results)?)?;
    put("table.md", markdown(results).as_bytes())?;
    put("results.csv", csv(results).as_bytes())?;
    write_scores(&dir.join("scores.parquet"), scores)?;
    let mut inputs: Vec<&str> = results.rows.iter().map(|r| r.input.as_str()).collect();
    inputs.dedup();
    for input in inputs {
        let rows: Vec<_> = results.rows.iter().filter(|r| r.input == input && !r.method.is(Method::LstmVaeFixed)).collect();
        let roc: Vec<_> = rows
            .iter()
            .map(|r| {
                (
                    format!("{} {:.3}", r.method.title(), r.summary.roc_auc),
                    colour(&r.method),
                    r.summary.roc.iter().map(|p| (p.fpr, p.tpr)).collect(),
                )
            })
            .collect();
        let pr: Vec<_> = rows
            .iter()
            .map(|r| {
                (
                    format!("{} {:.3}", r.method.title(), r.summary.pr_auc),
                    colour(&r.method),
                    r.summary.pr.iter().map(|p| (p.recall, p.precision)).collect(),
                )
            })
            .collect();
        let safe = file_stem(input);
        curve_picture(&format!("{}: per-step ROC, {input}", results.experiment), ("false-alarm rate", "recall"), &roc, true)
            .save(&dir.join(format!("roc_{safe}.png")))?;
        curve_picture(&format!("{}: per-step precision-recall, {input}", results.experiment), ("recall", "precision"), &pr, false)
            .save(&dir.join(format!("pr_{safe}.png")))?;
        if let Some(picture) = per_file_picture(results, input) {
            picture.save(&dir.join(format!("false_alarms_{safe}.png")))?;
        }
    }
    Ok(())
}

/// An input label as part of a file name.
pub fn file_stem(input: &str) -> String {
    input.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '-' }).collect()
}

/// Where the study saves the LSTM-VAE of `input` (with its pipeline, for `feedlab detect`).
pub fn model_dir(out: &Path, input: &str) -> std::path::PathBuf {
    out.join("models").join(format!("{}-lstm_vae.model", file_stem(input)))
}

/// How the series were standardised, in a sentence.
fn normalisation_line(n: &feedlab_detector::normalise::NormalisationReport, asked: feedlab_detector::normalise::Normalise) -> String {
    let asked = serde_json::to_value(asked).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default();
    match n.applied.as_str() {
        "per-series" => {
            let mut line = format!(
                "\nEach series was standardised by its own file's training rows before any method saw it (`normalise = \"{asked}\"`): {} test series by their own statistics",
                n.own_statistics
            );
            if !n.pooled_fallback.is_empty() {
                line += &format!(
                    "; {} file(s) with no training rows of their own ({}) by the pooled statistics",
                    n.pooled_fallback.len(),
                    n.pooled_fallback.join(", ")
                );
            }
            line + ".\n"
        }
        "pooled" => format!(
            "\nEvery series was standardised by the statistics of all training rows (`normalise = \"{asked}\"`{}).\n",
            if asked == "auto" { ": some test series have no training rows of their own" } else { "" }
        ),
        _ => String::new(),
    }
}
