//! `feedlab inspect` on an imported series dataset: files, sets, segments and channel
//! ranges; `--plot` draws the first anomalous test series with its labelled segments.

use crate::plot::{Chart, Figure, Line, Rgb, extent};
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
        println!(
            "  {:>3} {:<6} {:>7} samples, {:>6} anomalous in {:>3} segments  {}",
            s.series_id,
            s.set,
            s.len(),
            anomalous,
            s.segments().len(),
            s.file
        );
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
        draw(&dataset).ok_or_else(|| anyhow::anyhow!("{}: no anomalous test series to plot", dir.display()))?.save(path)?;
        println!("\nsignal picture: {} (and {})", path.display(), path.with_extension("svg").display());
    }
    Ok(())
}

const COLOURS: [Rgb; 6] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [148, 103, 189], [140, 86, 75], [214, 39, 40]];

/// The first anomalous test series: each channel (at most 8) in its own chart, the
/// labelled segments shaded.
fn draw(dataset: &SeriesDataset) -> Option<Figure> {
    let s = dataset.of_set(TEST_SET).find(|s| s.anomalous.iter().any(|&a| a))?;
    let names = dataset.manifest.channel_names();
    let lanes = names.len().min(8);
    let t = |k: usize| s.time_s.get(k).copied().unwrap_or(k as f64);
    let duration = t(s.len().saturating_sub(1));
    let spans: Vec<(f64, f64, Rgb)> =
        s.segments().into_iter().map(|seg| (t(seg.start), t(seg.end.saturating_sub(1)).max(t(seg.start) + 1e-9), [214, 39, 40])).collect();
    let charts = names
        .iter()
        .take(lanes)
        .enumerate()
        .map(|(lane, name)| {
            let points: Vec<(f64, f64)> = s.values.iter().enumerate().filter_map(|(k, r)| r.get(lane).map(|v| (t(k), *v))).collect();
            let mut chart = Chart::new(name.clone(), ("time (s)", name), 0.0..duration, extent(points.iter().map(|p| p.1), 0.05));
            chart.spans = spans.clone();
            chart.lines.push(Line::new(COLOURS[lane % COLOURS.len()], 1, points));
            chart
        })
        .collect();
    Some(Figure {
        size: (1400, 60 + 200 * lanes as u32),
        title: format!(
            "series {} ({}): labelled anomalies shaded",
            s.series_id,
            Path::new(&s.file).file_name().map_or(s.file.as_str(), |n| n.to_str().unwrap_or(&s.file))
        ),
        grid: (lanes, 1),
        charts,
        footnote: None,
        row_labels: None,
    })
}
