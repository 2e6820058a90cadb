//! `feedlab regress`: fail when an AUC fell below a committed baseline by more than the
//! noise of the study can explain.

use crate::experiment::results::{Check, Results, check, interval_text};
use anyhow::{Context, Result};
use feedlab_detector::evaluation::PROTOCOL_VERSION;
use std::path::Path;

fn read(path: &Path) -> Result<Results> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let results: Results = serde_json::from_str(&text).with_context(|| format!("{}: not an experiment results file", path.display()))?;
    if results.protocol_version != PROTOCOL_VERSION {
        anyhow::bail!(
            "{} was evaluated with protocol version {}, this build evaluates with version {PROTOCOL_VERSION}: its AUCs mean something else (re-record it from a clean run)",
            path.display(),
            results.protocol_version
        );
    }
    Ok(results)
}

pub fn run(
    baseline: &Path,
    tolerance: f64,
    experiment: Option<&Path>,
    results: Option<&Path>,
    out: Option<&Path>,
    jobs: usize,
) -> Result<()> {
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        anyhow::bail!("--tolerance must be a number >= 0, got {tolerance}");
    }
    let base = read(baseline)?;
    let current = match (results, experiment) {
        (Some(path), _) => read(path)?,
        (None, Some(path)) => super::experiment::run(path, out, jobs, &crate::recording::RecordArgs::default())?.0,
        (None, None) => anyhow::bail!("give --experiment FILE to re-run, or --results FILE to compare"),
    };
    let checks = check(&base, &current, tolerance, &current.config.evaluation.bootstrap);
    let fallen: Vec<_> = checks.iter().filter(|c| c.fell).collect();
    let confidence = 100.0 * current.config.evaluation.bootstrap.confidence;
    // Every method's overall AUC with the paired interval of its change, rises included:
    // what a user comparing two studies on the same evaluated executions wants to see.
    let overall: Vec<_> = checks.iter().filter(|c| c.what == "overall").collect();
    print_table(&format!("overall AUCs, {} against the baseline {}:", current.experiment, baseline.display()), &overall, confidence);
    if fallen.is_empty() {
        let worst = checks.iter().filter_map(|c| c.change.map(|d| (c, d))).min_by(|a, b| a.1.difference.total_cmp(&b.1.difference));
        println!("regress: none of the {} AUCs of {} fell by more than {tolerance} beyond noise", checks.len(), baseline.display());
        if let Some((c, d)) = worst {
            println!(
                "largest fall: {} {} {} {:+.4} ({confidence:.0}% paired interval {})",
                c.input,
                c.method.name(),
                c.what,
                d.difference,
                interval_text(Some(d.interval))
            );
        }
        return Ok(());
    }
    print_table("fell:", &fallen, confidence);
    anyhow::bail!(
        "{} of {} AUCs fell below {}: missing, NaN, or with the whole {confidence:.0}% interval of the change below -{tolerance}",
        fallen.len(),
        checks.len(),
        baseline.display()
    )
}

/// One line per check: baseline and current AUC, the change and its paired interval.
fn print_table(title: &str, checks: &[&Check], confidence: f64) {
    println!("{title}");
    println!(
        "{:<10} {:<16} {:<36} {:>9} {:>9} {:>8}  {confidence:.0}% interval of the change",
        "input", "method", "AUC", "baseline", "current", "change"
    );
    for c in checks {
        let now = match c.current {
            Some(v) if v.is_nan() => "NaN".to_string(),
            Some(v) => format!("{v:.4}"),
            None => "missing".into(),
        };
        let change = c.change.map_or(String::new(), |d| format!("{:+.4}", d.difference));
        println!(
            "{:<10} {:<16} {:<36} {:>9.4} {:>9} {:>8}  {}",
            c.input,
            c.method.name(),
            c.what,
            c.baseline,
            now,
            change,
            interval_text(c.change.map(|d| d.interval))
        );
    }
}
