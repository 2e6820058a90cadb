//! Continuous series as detector input: cut into chunks of the detectors' sequence
//! length (each chunk scored with fresh state, as a feeding window is), and the chunks'
//! per-step margins stitched back into one margin per sample.
//!
//! Chunks start every `steps` samples; a last chunk is aligned to the series' end so no
//! sample is left out, and where it overlaps the one before, the earlier chunk's
//! margins are kept.

use feedlab_dataset::series::Series;

use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;

/// Where a chunk came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkPlace {
    /// Index of the series in the list that was chunked.
    pub series: usize,
    /// First sample of the chunk in the series.
    pub start: usize,
    /// Samples before this (counted from `start`) are already covered by an earlier chunk.
    pub keep_from: usize,
}

/// Chunks of `series` in `channels`, `steps` samples long, with ids from `first_id` on.
/// Series shorter than `steps` are an error naming the series and its file.
pub fn chunks(series: &[&Series], channels: &ChannelSet, steps: usize, first_id: u32) -> Result<(Vec<RawWindow>, Vec<ChunkPlace>), DetectorError> {
    if !channels.is_series() {
        return Err(DetectorError::param("channels", format!("`{}` names feeding signals, not columns of an imported series", channels.label)));
    }
    let mut windows = Vec::new();
    let mut places = Vec::new();
    for (k, s) in series.iter().enumerate() {
        let n = s.len();
        if n < steps {
            return Err(DetectorError::NotEnoughData(format!(
                "series {} ({}, {} set) has {n} samples; the detectors read sequences of {steps} (lower `steps`)",
                s.series_id, s.file, s.set
            )));
        }
        let mut starts: Vec<usize> = (0..=n - steps).step_by(steps).collect();
        if starts.last().is_some_and(|&last| last + steps < n) {
            starts.push(n - steps);
        }
        let mut covered: usize = 0;
        for start in starts {
            windows.push(RawWindow {
                id: first_id + windows.len() as u32,
                times_s: s.time_s[start..start + steps].to_vec(),
                values: s.values[start..start + steps].iter().map(|row| channels.read_columns(row)).collect(),
            });
            places.push(ChunkPlace { series: k, start, keep_from: covered.saturating_sub(start) });
            covered = start + steps;
        }
    }
    Ok((windows, places))
}

/// The anomaly-free chunks only (for fitting: a chunk touching a labelled sample is left
/// out).
pub fn normal_chunks(series: &[&Series], channels: &ChannelSet, steps: usize, first_id: u32) -> Result<Vec<RawWindow>, DetectorError> {
    let (windows, places) = chunks(series, channels, steps, first_id)?;
    Ok(windows
        .into_iter()
        .zip(places)
        .filter(|(_, p)| !series[p.series].anomalous[p.start..p.start + steps].iter().any(|&a| a))
        .map(|(w, _)| w)
        .collect())
}

/// One margin per sample of each series, from the margins of its chunks (in the order
/// [`chunks`] made them).
pub fn stitch(series: &[&Series], places: &[ChunkPlace], margins: &[StepMargins]) -> Result<Vec<Vec<f64>>, DetectorError> {
    let mut out: Vec<Vec<f64>> = series.iter().map(|s| Vec::with_capacity(s.len())).collect();
    if places.len() != margins.len() {
        return Err(DetectorError::NotEnoughData(format!("{} chunks but {} scored", places.len(), margins.len())));
    }
    for (p, m) in places.iter().zip(margins) {
        out[p.series].extend_from_slice(&m.margin[p.keep_from..]);
    }
    for (s, o) in series.iter().zip(&out) {
        if o.len() != s.len() {
            return Err(DetectorError::NotEnoughData(format!("series {}: {} margins for {} samples", s.series_id, o.len(), s.len())));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(n: usize) -> Series {
        Series {
            series_id: 0,
            file: "f.csv".into(),
            set: "test".into(),
            time_s: (0..n).map(|i| i as f64).collect(),
            values: (0..n).map(|i| vec![i as f64, -(i as f64)]).collect(),
            anomalous: (0..n).map(|i| i == 7).collect(),
            change_point: vec![false; n],
        }
    }

    #[test]
    fn chunks_cover_every_sample_once_and_stitch_back_in_order() {
        let s = series(11);
        let channels = ChannelSet::of_columns("all", &["a".into(), "b".into()]).expect("channels");
        let (windows, places) = chunks(&[&s], &channels, 4, 100).expect("chunks");
        let starts: Vec<usize> = places.iter().map(|p| p.start).collect();
        assert_eq!(starts, vec![0, 4, 7]);
        assert_eq!(places[2].keep_from, 1, "sample 7 belongs to the second chunk");
        assert_eq!(windows[2].id, 102);
        // Margins equal to the sample index come back as 0..11.
        let margins: Vec<StepMargins> = windows
            .iter()
            .map(|w| StepMargins { execution_id: w.id, time_s: w.times_s.clone(), margin: w.values.iter().map(|r| r[0]).collect() })
            .collect();
        let stitched = stitch(&[&s], &places, &margins).expect("stitched");
        assert_eq!(stitched[0], (0..11).map(|i| i as f64).collect::<Vec<_>>());
        let normal = normal_chunks(&[&s], &channels, 4, 0).expect("normal");
        assert_eq!(normal.len(), 1, "chunks holding sample 7 are left out");
        assert!(chunks(&[&s], &channels, 12, 0).is_err());
        assert!(chunks(&[&s], &ChannelSet::raw17(), 4, 0).is_err(), "feeding channels cannot read a series");
    }
}
