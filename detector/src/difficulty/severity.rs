//! Detection by anomaly size: each type's test executions split into terciles of their
//! severity (the label parameter the type is graded by), each tercile's AUC against all
//! normal executions, and its median detection delay at the study's operating point.

use crate::evaluation::{Outcome, Summary};
use crate::metrics::mann_whitney_auc;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One tercile of one type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tercile {
    /// Smallest and largest severity in the tercile.
    pub severity: [f64; 2],
    /// Executions in it.
    pub executions: usize,
    /// Their AUC against every normal execution.
    #[serde(with = "crate::json_f64")]
    pub auc: f64,
    /// Median delay from onset to alarm of those detected at the operating point, s.
    pub delay_median_s: Option<f64>,
    /// Share of them detected at the operating point.
    pub detected: f64,
}

/// Terciles per anomaly type of one method's pooled `outcomes` (aligned with
/// `summary.statistics`); `severity` maps execution ids to sizes.
pub fn terciles(
    outcomes: &[Outcome],
    summary: &Summary,
    severity: &BTreeMap<u32, f64>,
    min_steps: usize,
) -> BTreeMap<String, Vec<Tercile>> {
    let normals: Vec<f64> = summary.statistics.iter().filter(|s| s.anomaly_type.is_none()).map(|s| s.statistic).collect();
    let mut by_type: BTreeMap<&str, Vec<(f64, usize)>> = BTreeMap::new();
    for (i, o) in outcomes.iter().enumerate() {
        if let (Some(t), Some(&size)) = (&o.anomaly_type, severity.get(&o.margins.execution_id)) {
            by_type.entry(t).or_default().push((size, i));
        }
    }
    by_type
        .into_iter()
        .map(|(t, mut members)| {
            members.sort_by(|a, b| a.0.total_cmp(&b.0));
            let n = members.len();
            let parts = (0..3)
                .map(|k| &members[k * n / 3..(k + 1) * n / 3])
                .filter(|part| !part.is_empty())
                .map(|part| {
                    let stats: Vec<f64> = part.iter().map(|&(_, i)| summary.statistics[i].statistic).collect();
                    let mut delays: Vec<f64> = Vec::new();
                    let mut detected = 0usize;
                    if let Some(c) = summary.operating_c {
                        delays.extend(part.iter().filter_map(|&(_, i)| outcomes[i].delay_s(c, min_steps)));
                        detected = delays.len();
                    }
                    delays.sort_by(f64::total_cmp);
                    Tercile {
                        severity: [part[0].0, part[part.len() - 1].0],
                        executions: part.len(),
                        auc: mann_whitney_auc(&stats, &normals),
                        delay_median_s: delays.get(delays.len() / 2).copied().filter(|_| !delays.is_empty()),
                        detected: detected as f64 / part.len() as f64,
                    }
                })
                .collect();
            (t.to_string(), parts)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bootstrap::BootstrapConfig;
    use crate::evaluation::{EvaluationConfig, summarise};
    use crate::method::StepMargins;

    fn outcome(id: u32, anomaly: bool, level: f64) -> Outcome {
        Outcome {
            participant_id: id % 3,
            anomaly_type: anomaly.then(|| "push".to_string()),
            onset_s: anomaly.then_some(0.0),
            margins: StepMargins { execution_id: id, time_s: vec![0.0, 1.0, 2.0], margin: vec![level; 3] },
            calibrated: None,
            within: None,
        }
    }

    #[test]
    fn terciles_split_by_size_and_score_each_third_against_every_normal() {
        // Normals at 1, 2, 3; anomalies of sizes 1..=6 scoring 0.5, 1.5, 2.5, 3.5, 4.5, 5.5.
        let mut outcomes: Vec<Outcome> = (0..3).map(|i| outcome(i, false, f64::from(i) + 1.0)).collect();
        let mut severity = BTreeMap::new();
        for k in 0..6u32 {
            outcomes.push(outcome(10 + k, true, f64::from(k) + 0.5));
            severity.insert(10 + k, f64::from(k) + 1.0);
        }
        let config =
            EvaluationConfig { bootstrap: BootstrapConfig { resamples: 20, ..BootstrapConfig::default() }, ..EvaluationConfig::default() };
        let summary = summarise(&outcomes, &config);
        let t = terciles(&outcomes, &summary, &severity, config.min_alarm_steps);
        let parts = &t["push"];
        assert_eq!(parts.len(), 3);
        assert_eq!(parts.iter().map(|p| p.severity).collect::<Vec<_>>(), vec![[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]]);
        // Smallest third {0.5, 1.5} against {1, 2, 3}: pairs won 0 + 1 of 6 → 1/6.
        // Middle {2.5, 3.5}: 2 + 3 of 6 → 5/6. Largest {4.5, 5.5}: 6 of 6.
        let aucs: Vec<f64> = parts.iter().map(|p| p.auc).collect();
        assert!((aucs[0] - 1.0 / 6.0).abs() < 1e-12 && (aucs[1] - 5.0 / 6.0).abs() < 1e-12 && (aucs[2] - 1.0).abs() < 1e-12, "{aucs:?}");
        assert!(parts[0].detected <= parts[1].detected && parts[1].detected <= parts[2].detected);
    }
}
