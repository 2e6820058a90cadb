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
pub fn terciles(outcomes: &[Outcome], summary: &Summary, severity: &BTreeMap<u32, f64>, min_steps: usize) -> BTreeMap<String, Vec<Tercile>> {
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
                    let mut detected = 0;
                    if let Some(c) = summary.operating_c {
                        for &(_, i) in part {
                            let o = &outcomes[i];
                            if let (Some(at), Some(&first)) = (o.alarm_time_s(c, min_steps), o.margins.time_s.first()) {
                                detected += 1;
                                delays.push(at - o.onset_s.unwrap_or(first).max(first));
                            }
                        }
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
