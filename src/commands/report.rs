//! `feedlab report`: re-draw a study's report from its results file.

use crate::experiment::report;
use crate::experiment::results::Results;
use anyhow::{Context, Result};
use std::path::Path;

pub fn run(results: &Path, out: Option<&Path>) -> Result<()> {
    let text = std::fs::read_to_string(results).with_context(|| format!("reading {}", results.display()))?;
    let parsed: Results = serde_json::from_str(&text).with_context(|| format!("{}: not an experiment results file", results.display()))?;
    let dir = out.or_else(|| results.parent()).unwrap_or(Path::new("."));
    report::write_report(dir, &parsed)?;
    println!("report: {} (table.md, results.csv, pictures)", dir.display());
    Ok(())
}
