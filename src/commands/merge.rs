//! `feedlab merge`: completes a dataset generated in shards.

use anyhow::{Context, Result};
use std::path::Path;
use std::time::Instant;

pub fn run(dir: &Path) -> Result<()> {
    let started = Instant::now();
    let manifest = feedlab_dataset::shards::merge(dir).with_context(|| format!("merging {}", dir.display()))?;
    let secs = started.elapsed().as_secs_f64();
    let bytes: u64 = manifest.content_sha256.keys().filter_map(|f| std::fs::metadata(dir.join(f)).ok()).map(|m| m.len()).sum();
    let c = &manifest.counts;
    println!("dataset: {}", dir.display());
    println!(
        "{} executions ({} anomalous) in {} files; {:.1} MB checked against the shards' records in {secs:.2} s ({:.0} MB/s)",
        c.executions,
        c.anomalous,
        manifest.content_sha256.len(),
        bytes as f64 / 1e6,
        bytes as f64 / 1e6 / secs.max(1e-9)
    );
    Ok(())
}
