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
    let reader = store::Reader::open(dir)?;
    let m = &reader.manifest;
    println!("dataset {} — scenario `{}`, seed {}, {}", dir.display(), m.source.scenario, m.source.seed, m.source.generator);
    println!("{} executions, {} anomalous, {} samples", m.counts.executions, m.counts.anomalous, m.counts.samples);

    // One pass, part by part: what is kept is the table, a range per channel and the
    // picture's examples, whatever the dataset's size.
    let mut table: BTreeMap<(String, u32), BTreeMap<String, usize>> = BTreeMap::new();
    let mut ranges = vec![Range::default(); SIGNALS.len() + FEATURES.len()];
    let mut examples = super::anomaly_grid::Examples::default();
    for part in reader.parts() {
        for e in part? {
            let label = e.label.anomaly_type.clone().unwrap_or_else(|| "normal".into());
            *table.entry((e.info.set.clone(), e.info.participant_id)).or_default().entry(label).or_default() += 1;
            for s in &e.samples {
                for (range, v) in ranges.iter_mut().zip(s.signals) {
                    range.add(v);
                }
                for (range, v) in ranges[SIGNALS.len()..].iter_mut().zip(s.features.iter().flatten()) {
                    range.add(*v);
                }
            }
            if plot.is_some() {
                examples.offer(&e);
            }
        }
    }
    println!("\nexecutions per set and participant:");
    for ((set, participant), labels) in &table {
        let labels: Vec<String> = labels.iter().map(|(l, n)| format!("{l} {n}")).collect();
        println!("  {set:<10} participant {participant:>3}: {}", labels.join(", "));
    }

    println!("\nchannel ranges (all samples; features over the feeding window):");
    println!("  {:<30} {:>6} {:>12} {:>12} {:>12}", "channel", "unit", "min", "mean", "max");
    let channels = SIGNALS.iter().chain(FEATURES.iter());
    for (c, range) in channels.zip(&ranges) {
        println!("  {:<30} {:>6} {:>12.4} {:>12.4} {:>12.4}", c.name, c.unit, range.min, range.mean(), range.max);
    }
    if let Some(path) = plot {
        let figure = super::anomaly_grid::draw(&examples, raw)
            .ok_or_else(|| anyhow::anyhow!("{}: no anomalous executions to plot", dir.display()))?;
        figure.save(path)?;
        println!("\nanomaly picture: {} (and {})", path.display(), path.with_extension("svg").display());
    }
    Ok(())
}

/// Minimum, sum and count of one channel's values, added one at a time.
#[derive(Debug, Clone, Copy)]
struct Range {
    min: f64,
    max: f64,
    sum: f64,
    n: usize,
}

impl Default for Range {
    fn default() -> Self {
        Range { min: f64::INFINITY, max: f64::NEG_INFINITY, sum: 0.0, n: 0 }
    }
}

impl Range {
    fn add(&mut self, v: f64) {
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        self.sum += v;
        self.n += 1;
    }

    fn mean(&self) -> f64 {
        if self.n > 0 { self.sum / self.n as f64 } else { f64::NAN }
    }
}
