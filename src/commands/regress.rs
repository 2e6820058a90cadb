//! `feedlab regress`: fail when any AUC fell below a committed baseline.

use crate::experiment::results::{Results, drops};
use anyhow::{Context, Result};
use std::path::Path;

fn read(path: &Path) -> Result<Results> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not an experiment results file", path.display()))
}

pub fn run(baseline: &Path, tolerance: f64, experiment: Option<&Path>, results: Option<&Path>, out: Option<&Path>, jobs: usize) -> Result<()> {
    let base = read(baseline)?;
    let current = match (results, experiment) {
        (Some(path), _) => read(path)?,
        (None, Some(path)) => super::experiment::run(path, out, jobs, &crate::recording::RecordArgs::default())?.0,
        (None, None) => anyhow::bail!("give --experiment FILE to re-run, or --results FILE to compare"),
    };
    let fallen = drops(&base, &current, tolerance);
    let checked: usize = base.rows.iter().map(|r| 1 + r.summary.auc_per_type.len()).sum();
    if fallen.is_empty() {
        println!("regress: all {checked} AUCs of {} within {tolerance} of the baseline", baseline.display());
        return Ok(());
    }
    println!("{:<10} {:<16} {:<36} {:>9} {:>9} {:>8}", "input", "method", "AUC", "baseline", "current", "change");
    for d in &fallen {
        let (now, change) = match d.current {
            Some(v) => (format!("{v:.4}"), format!("{:+.4}", v - d.baseline)),
            None => ("missing".into(), String::new()),
        };
        println!("{:<10} {:<16} {:<36} {:>9.4} {:>9} {:>8}", d.input, d.method.name(), d.what, d.baseline, now, change);
    }
    anyhow::bail!("{} of {checked} AUCs fell more than {tolerance} below {}", fallen.len(), baseline.display())
}
