//! `feedlab inspect`: what a dataset holds.

use anyhow::Result;
use feedlab_dataset::channels::{FEATURES, SIGNALS};
use feedlab_dataset::store;
use std::collections::BTreeMap;
use std::path::Path;

pub fn run(dir: &Path, plot: Option<&Path>, raw: bool) -> Result<()> {
    if store::kind(dir)? == store::Kind::Series {
        return super::inspect_series::run(dir, plot);
    }
    let dataset = store::read(dir)?;
    let m = &dataset.manifest;
    println!("dataset {} — scenario `{}`, seed {}, {}", dir.display(), m.source.scenario, m.source.seed, m.source.generator);
    println!("{} executions, {} anomalous, {} samples", m.counts.executions, m.counts.anomalous, m.counts.samples);

    let mut table: BTreeMap<(String, u32), BTreeMap<String, usize>> = BTreeMap::new();
    for e in &dataset.executions {
        let label = e.label.anomaly_type.clone().unwrap_or_else(|| "normal".into());
        *table.entry((e.info.set.clone(), e.info.participant_id)).or_default().entry(label).or_default() += 1;
    }
    println!("\nexecutions per set and participant:");
    for ((set, participant), labels) in &table {
        let labels: Vec<String> = labels.iter().map(|(l, n)| format!("{l} {n}")).collect();
        println!("  {set:<10} participant {participant:>3}: {}", labels.join(", "));
    }

    println!("\nchannel ranges (all samples; features over the feeding window):");
    println!("  {:<30} {:>6} {:>12} {:>12} {:>12}", "channel", "unit", "min", "mean", "max");
    let row = |name: &str, unit: &str, values: &mut dyn Iterator<Item = f64>| {
        let (mut lo, mut hi, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for v in values {
            lo = lo.min(v);
            hi = hi.max(v);
            sum += v;
            n += 1;
        }
        let mean = if n > 0 { sum / n as f64 } else { f64::NAN };
        println!("  {name:<30} {unit:>6} {lo:>12.4} {mean:>12.4} {hi:>12.4}");
    };
    let samples = || dataset.executions.iter().flat_map(|e| e.samples.iter());
    for (i, c) in SIGNALS.iter().enumerate() {
        row(c.name, c.unit, &mut samples().map(|s| s.signals[i]));
    }
    for (i, c) in FEATURES.iter().enumerate() {
        row(c.name, c.unit, &mut samples().filter_map(|s| s.features.map(|f| f[i])));
    }
    if let Some(path) = plot {
        let figure = super::anomaly_grid::draw(&dataset, raw)
            .ok_or_else(|| anyhow::anyhow!("{}: no anomalous executions to plot", dir.display()))?;
        figure.save(path)?;
        println!("\nanomaly picture: {} (and {})", path.display(), path.with_extension("svg").display());
    }
    Ok(())
}
