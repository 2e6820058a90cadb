//! `feedlab inspect` on an imported series dataset: files, sets, segments and channel
//! ranges; `--plot` draws the first anomalous test series with its labelled segments.

use crate::canvas::Canvas;
use anyhow::Result;
use feedlab_dataset::series::{SeriesDataset, TEST_SET};
use feedlab_dataset::series_store;
use std::path::Path;

pub fn run(dir: &Path, plot: Option<&Path>) -> Result<()> {
    let dataset = series_store::read(dir)?;
    let m = &dataset.manifest;
    let c = &m.counts;
    println!("series dataset {} — imported by {} from {} files, {} Hz", dir.display(), m.generator, m.inputs.len(), m.sample_rate_hz);
    println!("{} series, {} samples, {} anomalous in {} segments", c.series, c.samples, c.anomalous_samples, c.segments);
    println!("\nseries:");
    for s in &dataset.series {
        let anomalous = s.anomalous.iter().filter(|&&a| a).count();
        println!("  {:>3} {:<6} {:>7} samples, {:>6} anomalous in {:>3} segments  {}", s.series_id, s.set, s.len(), anomalous, s.segments().len(), s.file);
    }
    println!("\nchannel ranges (all samples):");
    println!("  {:<30} {:>12} {:>12} {:>12}", "channel", "min", "mean", "max");
    for (i, name) in m.channel_names().iter().enumerate() {
        let (mut lo, mut hi, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for v in dataset.series.iter().flat_map(|s| s.values.iter().map(move |r| r[i])) {
            lo = lo.min(v);
            hi = hi.max(v);
            sum += v;
            n += 1;
        }
        println!("  {name:<30} {lo:>12.4} {:>12.4} {hi:>12.4}", sum / n.max(1) as f64);
    }
    if let Some(path) = plot {
        draw(&dataset)
            .ok_or_else(|| anyhow::anyhow!("{}: no anomalous test series to plot", dir.display()))?
            .save_png(path)?;
        println!("\nsignal picture: {}", path.display());
    }
    Ok(())
}

const COLOURS: [[u8; 3]; 6] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [148, 103, 189], [140, 86, 75], [214, 39, 40]];

/// The first anomalous test series: each channel min-max scaled in its own lane, the
/// labelled segments shaded.
fn draw(dataset: &SeriesDataset) -> Option<Canvas> {
    let s = dataset.of_set(TEST_SET).find(|s| s.anomalous.iter().any(|&a| a))?;
    let names = dataset.manifest.channel_names();
    let lanes = names.len().min(8);
    let (x0, width, lane_h, top) = (170.0, 900.0, 90.0, 50.0);
    let mut c = Canvas::new(1100, (top + lane_h * lanes as f64 + 40.0) as usize);
    c.text(20, 16, &format!("series {} ({}): labelled anomalies shaded", s.series_id, s.file), [20, 20, 20], 2);
    let n = s.len().max(2);
    let x = |k: usize| x0 + width * k as f64 / (n - 1) as f64;
    for seg in s.segments() {
        c.fill(x(seg.start) as i64, top as i64, x(seg.end.saturating_sub(1)).max(x(seg.start) + 1.0) as i64, (top + lane_h * lanes as f64) as i64, [214, 39, 40], 0.18);
    }
    for (lane, name) in names.iter().take(lanes).enumerate() {
        let values: Vec<f64> = s.values.iter().map(|r| r[lane]).collect();
        let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let range = if hi - lo > 1e-12 { hi - lo } else { 1.0 };
        let y = |v: f64| top + lane_h * lane as f64 + lane_h * 0.9 - (v - lo) / range * lane_h * 0.8;
        c.text(10, (top + lane_h * lane as f64 + lane_h * 0.4) as i64, name, [20, 20, 20], 1);
        let colour = COLOURS[lane % COLOURS.len()];
        for k in 1..values.len() {
            c.line((x(k - 1), y(values[k - 1])), (x(k), y(values[k])), colour, 1);
        }
    }
    Some(c)
}
