//! `feedlab score`: checkpoint + dataset → per-step scores, thresholds, z and alarms.

use super::train::executions_of_set;
use crate::recording::{RecordArgs, execution as rec_execution};
use anyhow::{Context, Result};
use feedlab_detector::lstm_vae::LstmVaeDetector;
use feedlab_detector::metrics::{mann_whitney_auc, roc};
use feedlab_detector::threshold::ThresholdKind;
use std::path::Path;

pub fn run(model: &Path, data: &Path, set: &str, out: &Path, plot: Option<&Path>, record: &RecordArgs) -> Result<()> {
    let detector = LstmVaeDetector::load(model, None)?;
    if feedlab_dataset::store::kind(data).with_context(|| format!("reading the dataset {}", data.display()))?
        == feedlab_dataset::store::Kind::Series
    {
        return super::score_series::run(&detector, data, set, out);
    }
    let executions = executions_of_set(data, set)?;
    let scores = detector.score(&executions)?;
    feedlab_detector::scores_file::write(out, &detector, &executions, &scores).with_context(|| format!("writing {}", out.display()))?;

    if let Some(recording) = record.open(rec_execution::blueprint(executions[0].info.execution_id, true))? {
        for (e, s) in executions.iter().zip(&scores) {
            rec_execution::log(&recording.stream, e)?;
            crate::recording::detector::log(&recording.stream, &detector, s)?;
        }
        recording.finish()?;
        if let Some(path) = &record.save {
            println!("recording: {} (every scored execution's signals and the detector's view)", path.display());
        }
    }
    let min_steps = detector.config.threshold.min_alarm_steps;
    println!("scores: {} ({} executions)", out.display(), executions.len());
    let mut curves = Vec::new();
    // The anomalous execution furthest below the state-based c: what to look at first.
    let mut worst: Option<(f64, u32, String)> = None;
    for kind in [ThresholdKind::StateBased, ThresholdKind::Fixed] {
        let c = detector.calibration.c(kind);
        let (mut pos, mut neg) = (Vec::new(), Vec::new());
        let mut delays = Vec::new();
        for (e, s) in executions.iter().zip(&scores) {
            // The study's protocol: an anomalous execution counts from its onset on.
            let onset = e.label.onset_s.filter(|_| e.label.is_anomalous());
            let statistic = s.statistic(kind, min_steps, onset);
            if e.label.is_anomalous() {
                pos.push(statistic);
                let below = c - statistic;
                if kind == ThresholdKind::StateBased && worst.as_ref().is_none_or(|(b, _, _)| below > *b) {
                    worst = Some((below, e.info.execution_id, e.label.anomaly_type.clone().unwrap_or_default()));
                }
                // When the online alarm came, relative to the onset (or the window's
                // start, if it came earlier); negative: before the anomaly.
                if let (Some(k), Some(&first)) = (s.alarm_step(kind, c, min_steps), s.time_s.first()) {
                    delays.push(s.time_s[k] - e.label.onset_s.unwrap_or(first).max(first));
                }
            } else {
                neg.push(statistic);
            }
        }
        let flagged = |v: &[f64]| v.iter().filter(|s| **s > c).count();
        let name = match kind {
            ThresholdKind::StateBased => "state-based",
            ThresholdKind::Fixed => "fixed",
        };
        let both = !pos.is_empty() && !neg.is_empty();
        let area = if both { format!(", execution AUC {:.3}", mann_whitney_auc(&pos, &neg)) } else { String::new() };
        if both {
            curves.push((name, roc(&pos, &neg)));
        }
        let early = delays.iter().filter(|d| **d < 0.0).count();
        let mut after: Vec<f64> = delays.into_iter().filter(|d| *d >= 0.0).collect();
        after.sort_by(f64::total_cmp);
        let timing = match after.get(after.len() / 2) {
            Some(median) => format!("; alarms {median:.2} s after the onset (median of {}), {early} before it", after.len()),
            None => String::new(),
        };
        let target = detector.calibration.target_false_alarm_rate;
        let rate = if neg.is_empty() {
            String::new()
        } else {
            format!(" (false-alarm rate {:.1}%, target {:.1}%)", 100.0 * flagged(&neg) as f64 / neg.len() as f64, 100.0 * target)
        };
        println!(
            "{name} threshold (c {c:.3}): {}/{} anomalous executions detected from their onset, {}/{} normal executions flagged{rate}{area}{timing}",
            flagged(&pos),
            pos.len(),
            flagged(&neg),
            neg.len()
        );
    }
    if let Some(path) = plot {
        let c = detector.calibration.c(ThresholdKind::StateBased);
        // Two normal executions, then one of each anomaly type in order of appearance.
        let mut shown = Vec::new();
        let mut types = std::collections::BTreeSet::new();
        let mut normals = 0;
        for (e, s) in executions.iter().zip(&scores) {
            let wanted = match &e.label.anomaly_type {
                None => {
                    normals += 1;
                    normals <= 2
                }
                Some(t) => types.insert(t.clone()),
            };
            if wanted {
                shown.push((e, s, c, s.alarm_step(ThresholdKind::StateBased, c, min_steps)));
            }
        }
        let curves: Vec<(&str, &[_])> = curves.iter().map(|(n, p)| (*n, p.as_slice())).collect();
        super::score_plot::draw(&curves, &shown).save(path)?;
        println!("plot: {} (and {})", path.display(), path.with_extension("svg").display());
    }
    print_next(model, data, plot, worst);
    Ok(())
}

/// The last line: what to open next (the picture, then the worst miss in Rerun).
fn print_next(model: &Path, data: &Path, plot: Option<&Path>, worst: Option<(f64, u32, String)>) {
    let mut next = Vec::new();
    if let Some(path) = plot {
        next.push(format!("open {}", path.display()));
    }
    if let Some((below, id, kind)) = worst {
        let what = if below >= 0.0 { "the worst miss" } else { "the closest call (every anomalous execution was detected)" };
        next.push(format!(
            "look at {what}, execution {id} ({kind}), in Rerun: feedlab view {} --execution {id} --model {} (--web on a machine with no display)",
            data.display(),
            model.display()
        ));
    }
    if !next.is_empty() {
        println!("next: {}", next.join("; "));
    }
}
