//! `feedlab score`: checkpoint + dataset → per-step scores, thresholds, z and alarms.

use super::train::executions_of_set;
use anyhow::{Context, Result};
use feedlab_detector::lstm_vae::LstmVaeDetector;
use feedlab_detector::metrics::{auc, roc};
use feedlab_detector::threshold::ThresholdKind;
use std::path::Path;

pub fn run(model: &Path, data: &Path, set: &str, out: &Path) -> Result<()> {
    let detector = LstmVaeDetector::load(model, None)?;
    let executions = executions_of_set(data, set)?;
    let scores = detector.score(&executions)?;
    feedlab_detector::scores_file::write(out, &detector, &executions, &scores)
        .with_context(|| format!("writing {}", out.display()))?;

    let min_steps = detector.config.threshold.min_alarm_steps;
    println!("scores: {} ({} executions)", out.display(), executions.len());
    for kind in [ThresholdKind::StateBased, ThresholdKind::Fixed] {
        let c = detector.calibration.c(kind);
        let (mut pos, mut neg) = (Vec::new(), Vec::new());
        let (mut flagged_pos, mut flagged_neg) = (0, 0);
        for (e, s) in executions.iter().zip(&scores) {
            let flagged = s.alarm_step(kind, c, min_steps).is_some();
            if e.label.is_anomalous() {
                pos.push(s.statistic(kind, min_steps));
                flagged_pos += usize::from(flagged);
            } else {
                neg.push(s.statistic(kind, min_steps));
                flagged_neg += usize::from(flagged);
            }
        }
        let name = match kind {
            ThresholdKind::StateBased => "state-based",
            ThresholdKind::Fixed => "fixed",
        };
        let area = if !pos.is_empty() && !neg.is_empty() { format!(", execution AUC {:.3}", auc(&roc(&pos, &neg))) } else { String::new() };
        println!(
            "{name} threshold (c {c:.3}): {flagged_pos}/{} anomalous and {flagged_neg}/{} normal executions flagged{area}",
            pos.len(),
            neg.len()
        );
    }
    Ok(())
}
