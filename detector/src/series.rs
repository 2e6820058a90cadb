//! Continuous series as detector input: cut into chunks of the detectors' sequence
//! length (each chunk scored with fresh state, as a feeding window is), and the chunks'
//! per-step margins stitched back into one margin per sample.
//!
//! For fitting, chunks do not overlap ([`normal_chunks`]). For scoring, each chunk after
//! the first starts `warmup` samples before the previous one ends and its first `warmup`
//! margins are discarded ([`scoring_chunks`]): every kept margin (but the first chunk's)
//! comes after at least `warmup` samples of context, so an anomaly that straddles a
//! chunk boundary is seen whole by one chunk's state, and no model runs longer than the
//! sequences it was trained on. A last chunk is aligned to the series' end so no sample
//! is left out; where it overlaps more, the earlier chunk's margins are kept.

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

/// Chunks of `series` in `channels`, `steps` samples long and not overlapping (but for a
/// last one aligned to the end), with ids from `first_id` on. Series shorter than `steps`
/// are an error naming the series and its file.
pub fn chunks(
    series: &[&Series],
    channels: &ChannelSet,
    steps: usize,
    first_id: u32,
) -> Result<(Vec<RawWindow>, Vec<ChunkPlace>), DetectorError> {
    scoring_chunks(series, channels, steps, 0, first_id)
}

/// The share of a scoring chunk that is context only, by default: none. Models whose
/// margins depend on the place in the chunk (HMM-GP's left-to-right states, the
/// LSTM-VAE's progress prior) were fitted on chunks starting every `steps` samples, and
/// overlapping scoring chunks start elsewhere; on a signal periodic in `steps`, half a
/// chunk of warm-up raised HMM-GP's false-alarm rate from 0.07 to 0.31 (docs/src/own-data.md).
pub const DEFAULT_WARMUP_FRACTION: f64 = 0.0;

/// The warm-up of chunks of `steps` samples for `fraction` of context.
///
/// # Examples
/// ```
/// assert_eq!(feedlab_detector::series::warmup(64, 0.5), 32);
/// assert_eq!(feedlab_detector::series::warmup(64, 0.0), 0);
/// ```
pub fn warmup(steps: usize, fraction: f64) -> usize {
    ((steps as f64 * fraction).round() as usize).min(steps.saturating_sub(1))
}

/// Chunks for scoring: as [`chunks`], but each one after the first of a series starts
/// `warmup` samples (less than `steps`) before the previous one ends, its first `warmup`
/// margins discarded when stitched.
pub fn scoring_chunks(
    series: &[&Series],
    channels: &ChannelSet,
    steps: usize,
    warmup: usize,
    first_id: u32,
) -> Result<(Vec<RawWindow>, Vec<ChunkPlace>), DetectorError> {
    if warmup >= steps {
        return Err(DetectorError::param("pointwise.warmup", format!("must be below the chunk length {steps}, got {warmup}")));
    }
    cut(series, channels, first_id, |s| {
        let n = s.len();
        if n < steps {
            return Err(DetectorError::NotEnoughData(format!(
                "series {} ({}, {} set) has {n} samples; the detectors read sequences of {steps} (lower `steps`)",
                s.series_id, s.file, s.set
            )));
        }
        let mut starts: Vec<usize> = (0..=n - steps).step_by(steps - warmup).collect();
        if starts.last().is_some_and(|&last| last + steps < n) {
            starts.push(n - steps);
        }
        Ok(starts.into_iter().map(|start| (start, start + steps)).collect())
    })
}

/// The chunks of `series` in `channels` over the sample spans `spans` gives each series
/// (in order; a span may overlap the one before it, whose margins are then kept).
fn cut(
    series: &[&Series],
    channels: &ChannelSet,
    first_id: u32,
    spans: impl Fn(&Series) -> Result<Vec<(usize, usize)>, DetectorError>,
) -> Result<(Vec<RawWindow>, Vec<ChunkPlace>), DetectorError> {
    if !channels.is_series() {
        return Err(DetectorError::param(
            "channels",
            format!("`{}` names feeding signals, not columns of an imported series", channels.label),
        ));
    }
    let mut windows = Vec::new();
    let mut places = Vec::new();
    for (k, s) in series.iter().enumerate() {
        let mut covered: usize = 0;
        for (start, end) in spans(s)? {
            windows.push(RawWindow {
                id: first_id + windows.len() as u32,
                times_s: s.time_s[start..end].to_vec(),
                values: s.values[start..end].iter().map(|row| channels.read_columns(row)).collect(),
            });
            places.push(ChunkPlace { series: k, start, keep_from: covered.saturating_sub(start) });
            covered = end;
        }
    }
    Ok((windows, places))
}

/// Chunks for scoring as a stream reads a series: non-overlapping, starting every
/// `steps` samples, the last one shorter when the series is not a whole number of
/// chunks. A streaming detector restarts its state every `steps` samples and cannot know
/// where a series will end, so it cannot score a last chunk aligned to the end as
/// [`scoring_chunks`] does; scored this way, a study's margins are what `feedlab detect`
/// gives. Every method scores sequences of any length up to `steps`.
///
/// # Examples
/// ```
/// use feedlab_dataset::series::Series;
/// use feedlab_detector::channels::ChannelSet;
/// let s = Series {
///     series_id: 0, file: "f.csv".into(), set: "test".into(),
///     time_s: (0..10).map(f64::from).collect(), values: (0..10).map(|i| vec![f64::from(i)]).collect(),
///     anomalous: vec![false; 10], change_point: vec![false; 10],
/// };
/// let channels = ChannelSet::of_columns("all", &["a".into()]).unwrap();
/// let (windows, places) = feedlab_detector::series::stream_chunks(&[&s], &channels, 4, 0).unwrap();
/// assert_eq!(places.iter().map(|p| p.start).collect::<Vec<_>>(), vec![0, 4, 8]);
/// assert_eq!(windows[2].values.len(), 2, "the last chunk is what is left");
/// ```
pub fn stream_chunks(
    series: &[&Series],
    channels: &ChannelSet,
    steps: usize,
    first_id: u32,
) -> Result<(Vec<RawWindow>, Vec<ChunkPlace>), DetectorError> {
    if steps == 0 {
        return Err(DetectorError::param("pointwise.steps", "must be at least 1"));
    }
    cut(series, channels, first_id, |s| Ok((0..s.len()).step_by(steps).map(|start| (start, (start + steps).min(s.len()))).collect()))
}

/// The anomaly-free chunks only (for fitting: a chunk touching a labelled sample is left
/// out).
pub fn normal_chunks(series: &[&Series], channels: &ChannelSet, steps: usize, first_id: u32) -> Result<Vec<RawWindow>, DetectorError> {
    Ok(normal_chunks_placed(series, channels, steps, steps, first_id)?.into_iter().map(|(w, _)| w).collect())
}

/// The anomaly-free chunks starting every `stride` samples (at most `steps`; a last one
/// aligned to the series' end), with their places.
pub fn normal_chunks_placed(
    series: &[&Series],
    channels: &ChannelSet,
    steps: usize,
    stride: usize,
    first_id: u32,
) -> Result<Vec<(RawWindow, ChunkPlace)>, DetectorError> {
    if stride == 0 || stride > steps {
        return Err(DetectorError::param("pointwise.train_stride", format!("must be in 1..={steps}, got {stride}")));
    }
    let (windows, places) = scoring_chunks(series, channels, steps, steps - stride, first_id)?;
    Ok(windows.into_iter().zip(places).filter(|(_, p)| !series[p.series].anomalous[p.start..p.start + steps].iter().any(|&a| a)).collect())
}

/// Whether chunks of `steps` samples at `a` and `b` share a sample.
fn overlap(a: &ChunkPlace, b: &ChunkPlace, steps: usize) -> bool {
    a.series == b.series && a.start < b.start + steps && b.start < a.start + steps
}

/// Training chunks split into those models fit on and those held out to choose c.
#[derive(Debug, Clone)]
pub struct Split {
    /// The chunks models fit on.
    pub fitting: Vec<RawWindow>,
    /// The chunks c is chosen on.
    pub held_out: Vec<RawWindow>,
    /// Where each held-out chunk lies, in the same order.
    pub held_out_places: Vec<ChunkPlace>,
}

/// Which of the normal training chunks are held out to choose c.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeldOut {
    /// The last share of each training series in time (the default): c is chosen on rows
    /// that come after every row the model fits, so it sees the drift a run shows after
    /// the rows it was trained on, as the test rows that follow them will.
    #[default]
    Later,
    /// A seeded random share of all chunks, from anywhere in the training rows.
    Random,
}

/// The anomaly-free training chunks of `series` split into those models fit on and those
/// held out to choose c: `held_out_fraction` of the non-overlapping chunks are held out
/// (the last ones of each series with [`HeldOut::Later`], a draw with `seed` with
/// [`HeldOut::Random`]); the fitting chunks start every `stride` samples (the chunk
/// length: the other non-overlapping chunks) and never share a sample with a held-out
/// one, so c is chosen on rows the model never saw.
pub fn fitting_and_held_out(
    series: &[&Series],
    channels: &ChannelSet,
    steps: usize,
    stride: usize,
    held_out: HeldOut,
    held_out_fraction: f64,
    seed: u64,
) -> Result<Split, DetectorError> {
    let normal = normal_chunks_placed(series, channels, steps, steps, 0)?;
    // c is chosen on chunks that start where a test series' chunks do (every `steps`
    // samples): a last chunk aligned to a series' end starts elsewhere, and for a model
    // whose margins depend on the place in the chunk (a signal periodic in `steps`, the
    // LSTM-VAE's progress prior) its margins are not a test chunk's.
    let candidates: Vec<usize> = (0..normal.len()).filter(|&i| normal[i].1.start % steps == 0).collect();
    let picked = match held_out {
        HeldOut::Random => crate::lstm_vae::training::split(candidates.len(), held_out_fraction, seed).1,
        HeldOut::Later => last_of_each_series(&candidates.iter().map(|&i| normal[i].1).collect::<Vec<_>>(), held_out_fraction),
    };
    let held_idx: Vec<usize> = picked.into_iter().map(|k| candidates[k]).collect();
    let held_out_places: Vec<ChunkPlace> = held_idx.iter().map(|&i| normal[i].1).collect();
    let fitting: Vec<RawWindow> = if stride == steps {
        normal.iter().enumerate().filter(|(i, _)| !held_idx.contains(i)).map(|(_, c)| c).cloned().collect()
    } else {
        // Their own ids, apart from the held-out chunks'.
        normal_chunks_placed(series, channels, steps, stride, 1 << 19)?
    }
    .into_iter()
    // A series' last chunk is aligned to its end and may overlap the one before it.
    .filter(|(_, place)| !held_out_places.iter().any(|h| overlap(h, place, steps)))
    .map(|(w, _)| w)
    .collect();
    Ok(Split { fitting, held_out: held_idx.iter().map(|&i| normal[i].0.clone()).collect(), held_out_places })
}

/// Each training file's held-out margins in time order (`places` and `held_out` in the
/// order of [`Split::held_out_places`]): the past a file's relative margins start from,
/// in a study and in a stream of one run alike.
pub fn own_pasts<'a>(train: &[&'a Series], places: &[ChunkPlace], held_out: &[Vec<f64>]) -> std::collections::BTreeMap<&'a str, Vec<f64>> {
    let mut order: Vec<usize> = (0..held_out.len()).collect();
    order.sort_by_key(|&i| (places[i].series, places[i].start));
    let mut pasts: std::collections::BTreeMap<&str, Vec<f64>> = std::collections::BTreeMap::new();
    for i in order {
        pasts.entry(train[places[i].series].file.as_str()).or_default().extend(&held_out[i]);
    }
    pasts
}

/// The indices of the last `fraction` of each series' chunks (`places` in series order,
/// then in time): at least one of a series with two or more, never all of one.
fn last_of_each_series(places: &[ChunkPlace], fraction: f64) -> Vec<usize> {
    let mut held = Vec::new();
    let mut first = 0;
    while first < places.len() {
        let end = first + places[first..].iter().take_while(|p| p.series == places[first].series).count();
        let n = end - first;
        let k = ((n as f64 * fraction).round() as usize).clamp(usize::from(n >= 2), n.saturating_sub(1));
        held.extend(end - k..end);
        first = end;
    }
    held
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

    #[test]
    fn overlapping_fitting_chunks_never_touch_a_held_out_chunk() {
        let mut s = series(200);
        s.anomalous = vec![false; 200];
        let channels = ChannelSet::of_columns("all", &["a".into(), "b".into()]).expect("channels");
        let plain = fitting_and_held_out(&[&s], &channels, 10, 10, HeldOut::Random, 0.3, 1).expect("split");
        let (plain_fit, plain_held) = (plain.fitting, plain.held_out);
        assert!(
            plain.held_out_places.iter().zip(&plain_held).all(|(p, w)| w.times_s[0] == s.time_s[p.start]),
            "the places are the held-out chunks'"
        );
        assert_eq!(plain_fit.len() + plain_held.len(), 20, "non-overlapping chunks, split");
        let split = fitting_and_held_out(&[&s], &channels, 10, 2, HeldOut::Random, 0.3, 1).expect("split");
        let (fit, held) = (split.fitting, split.held_out);
        assert_eq!(
            held.iter().map(|w| w.times_s[0]).collect::<Vec<_>>(),
            plain_held.iter().map(|w| w.times_s[0]).collect::<Vec<_>>(),
            "the same chunks held out"
        );
        assert!(fit.len() > 2 * plain_fit.len(), "many more fitting chunks: {} against {}", fit.len(), plain_fit.len());
        for f in &fit {
            let (a, b) = (f.times_s[0], f.times_s[9]);
            assert!(held.iter().all(|h| b < h.times_s[0] || a > h.times_s[9]), "fitting chunk {a}-{b} shares rows with a held-out chunk");
        }
        assert!(fitting_and_held_out(&[&s], &channels, 10, 11, HeldOut::Random, 0.3, 1).is_err());
    }

    #[test]
    fn scoring_chunks_overlap_by_their_warmup_and_keep_only_margins_after_it() {
        let s = series(11);
        let channels = ChannelSet::of_columns("all", &["a".into(), "b".into()]).expect("channels");
        let (windows, places) = scoring_chunks(&[&s], &channels, 4, 2, 0).expect("chunks");
        let kept: Vec<(usize, usize)> = places.iter().map(|p| (p.start, p.keep_from)).collect();
        // Chunks 0-3, 2-5, 4-7, 6-9, then 7-10 aligned to the end; each keeps what follows
        // at least 2 samples of its own context (the first keeps all).
        assert_eq!(kept, vec![(0, 0), (2, 2), (4, 2), (6, 2), (7, 3)]);
        let margins: Vec<StepMargins> = windows
            .iter()
            .map(|w| StepMargins { execution_id: w.id, time_s: w.times_s.clone(), margin: w.values.iter().map(|r| r[0]).collect() })
            .collect();
        assert_eq!(stitch(&[&s], &places, &margins).expect("stitched")[0], (0..11).map(|i| i as f64).collect::<Vec<_>>());
        assert!(scoring_chunks(&[&s], &channels, 4, 4, 0).is_err(), "a warm-up as long as the chunk leaves nothing to keep");
    }

    /// By default c is chosen on the end of each training series: the held-out chunks
    /// come after every fitting chunk of their series in time, each series gives its
    /// share, and no fitting chunk shares a sample with a held-out one. The last chunk,
    /// aligned to the series' end, starts where no test chunk does, so it is never held
    /// out (and, overlapping the last held-out chunk, not fitted on either).
    #[test]
    fn later_held_out_chunks_are_the_end_of_each_training_series() {
        let mut a = series(205);
        a.anomalous = vec![false; 205];
        let mut b = series(103);
        b.anomalous = vec![false; 103];
        let channels = ChannelSet::of_columns("all", &["a".into(), "b".into()]).expect("channels");
        let split = fitting_and_held_out(&[&a, &b], &channels, 10, 10, HeldOut::Later, 0.3, 1).expect("split");
        let per_series = |k: usize| split.held_out_places.iter().filter(|p| p.series == k).map(|p| p.start).collect::<Vec<_>>();
        // a: 20 chunks every 10 (and one at 195, aligned), 6 held out; b: 10 (and 93), 3.
        assert_eq!(per_series(0), vec![140, 150, 160, 170, 180, 190]);
        assert_eq!(per_series(1), vec![70, 80, 90]);
        let held_starts: Vec<f64> = split.held_out.iter().map(|w| w.times_s[0]).collect();
        assert_eq!(held_starts, vec![140.0, 150.0, 160.0, 170.0, 180.0, 190.0, 70.0, 80.0, 90.0]);
        // Fitting chunks: a's 0..140 and b's 0..70, none touching a held-out sample.
        assert_eq!(split.fitting.len(), 14 + 7);
        let overlapping = fitting_and_held_out(&[&a], &channels, 10, 5, HeldOut::Later, 0.3, 1).expect("split");
        assert!(overlapping.fitting.iter().all(|w| w.times_s[9] < 140.0), "overlapping fitting chunks stop before the held-out end");
        let random = fitting_and_held_out(&[&a, &b], &channels, 10, 10, HeldOut::Random, 0.3, 1).expect("split");
        assert!(random.held_out_places.iter().all(|p| p.start % 10 == 0), "a random draw holds out no end-aligned chunk either");
    }
}
