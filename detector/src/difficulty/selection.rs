//! Leave-one-person-out choice of a cue: of a table of candidate statistics (one value
//! per execution and candidate), each fold picks the candidate and sign with the best
//! AUC on its training participants only, then scores its held-out participant with it,
//! z-scored against the training normals so that folds that chose differently pool.

use crate::evaluation::{Positives, Scored};
use crate::metrics::mann_whitney_auc;
use serde::{Deserialize, Serialize};

/// What the selection needs of one execution.
#[derive(Debug, Clone, PartialEq)]
pub struct Meta {
    /// Execution id.
    pub execution_id: u32,
    /// Participant (fold).
    pub participant_id: u32,
    /// Anomaly type; `None` for a normal execution.
    pub anomaly_type: Option<String>,
}

/// One fold's choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Choice {
    /// The held-out participant.
    pub participant_id: u32,
    /// The chosen candidate, with `-` in front when low values flag.
    pub cue: String,
    /// Its AUC on the training participants.
    pub train_auc: f64,
}

/// Candidate statistics of every execution for one fold: `values[e][j]` of candidate `j`.
pub struct Table {
    /// Candidate names.
    pub names: Vec<String>,
    /// One row per execution, in the order of the metas.
    pub values: Vec<Vec<f64>>,
}

/// Runs the selection: `table(p)` gives the candidates' table for the fold holding out
/// `p` (it may use the other participants' labels, never `p`'s).
pub fn select<'a>(metas: &[Meta], positives: Positives, table: impl Fn(u32) -> &'a Table) -> (Vec<Scored>, Vec<Choice>) {
    let mut participants: Vec<u32> = metas.iter().map(|m| m.participant_id).collect();
    participants.sort_unstable();
    participants.dedup();
    let (mut scored, mut choices) = (Vec::new(), Vec::new());
    for &held_out in &participants {
        let t = table(held_out);
        let train: Vec<usize> = (0..metas.len()).filter(|&i| metas[i].participant_id != held_out).collect();
        let label = |i: usize| positives.admits_type(metas[i].anomaly_type.as_deref());
        let mut best: Option<(f64, usize, f64)> = None;
        for j in 0..t.names.len() {
            let (mut pos, mut neg) = (Vec::new(), Vec::new());
            for &i in &train {
                let v = t.values[i][j];
                if !v.is_finite() {
                    continue;
                }
                match label(i) {
                    Some(true) => pos.push(v),
                    Some(false) => neg.push(v),
                    None => {}
                }
            }
            if pos.is_empty() || neg.is_empty() {
                continue;
            }
            let a = mann_whitney_auc(&pos, &neg);
            let (auc, sign) = if a >= 0.5 { (a, 1.0) } else { (1.0 - a, -1.0) };
            if best.is_none_or(|(b, _, _)| auc > b) {
                best = Some((auc, j, sign));
            }
        }
        let Some((train_auc, j, sign)) = best else { continue };
        let normals: Vec<f64> =
            train.iter().filter(|&&i| label(i) == Some(false)).map(|&i| t.values[i][j]).filter(|v| v.is_finite()).collect();
        let mean = normals.iter().sum::<f64>() / normals.len().max(1) as f64;
        let sd = (normals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / normals.len().max(1) as f64).sqrt();
        let sd = if sd > 0.0 { sd } else { 1.0 };
        for (i, m) in metas.iter().enumerate().filter(|(_, m)| m.participant_id == held_out) {
            let v = t.values[i][j];
            let statistic = if v.is_finite() { sign * (v - mean) / sd } else { f64::NEG_INFINITY };
            scored.push(Scored { execution_id: m.execution_id, participant_id: held_out, anomaly_type: m.anomaly_type.clone(), statistic });
        }
        let cue = if sign < 0.0 { format!("-{}", t.names[j]) } else { t.names[j].clone() };
        choices.push(Choice { participant_id: held_out, cue, train_auc });
    }
    (scored, choices)
}

/// The cue most folds chose, and in how many.
pub fn most_chosen(choices: &[Choice]) -> (String, usize) {
    let mut counts: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for c in choices {
        *counts.entry(&c.cue).or_default() += 1;
    }
    counts.into_iter().max_by_key(|(_, n)| *n).map(|(c, n)| (c.to_string(), n)).unwrap_or_default()
}
