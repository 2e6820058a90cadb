//! Scoring: batch scores of whole sequences, and the streaming detector that carries
//! the LSTM state from one 20 Hz step to the next.

use super::data::Sequences;
use super::detector::LstmVaeDetector;
use super::host_step::{HostModel, HostState};
use super::model::LstmVae;
use crate::channels::check_finite;
use crate::error::DetectorError;
use crate::preprocess::{between, clock_step};
use crate::threshold::{AlarmCounter, ThresholdKind};

/// Per-step outputs of one preprocessed sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceScores {
    /// Anomaly score: -log N(x_t; mu_x, Sigma_x) with z at its mean.
    pub score: Vec<f32>,
    /// Latent mean per step.
    pub z: Vec<Vec<f32>>,
}

/// Scores sequences in batches of `batch_size` with `model`, on the host (see
/// `host_step`): the same model as burn's forward pass, without its tensor operations.
pub fn score_sequences(model: &LstmVae, sequences: &Sequences, batch_size: usize) -> Result<Vec<SequenceScores>, DetectorError> {
    Ok(score_on_host(&model.host()?, sequences, batch_size))
}

/// [`score_sequences`] with the model already on the host.
pub(crate) fn score_on_host(host: &HostModel, sequences: &Sequences, batch_size: usize) -> Vec<SequenceScores> {
    let steps = sequences.steps;
    let mut out = Vec::with_capacity(sequences.len());
    for chunk in sequences.data.chunks(batch_size.max(1)) {
        let x: Vec<f32> = chunk.iter().flatten().copied().collect();
        let (scores, z) = host.score_batch(&x, chunk.len(), steps);
        let latent = z.len() / (chunk.len() * steps).max(1);
        for b in 0..chunk.len() {
            out.push(SequenceScores {
                score: scores[b * steps..(b + 1) * steps].to_vec(),
                z: (0..steps).map(|t| z[(b * steps + t) * latent..(b * steps + t + 1) * latent].to_vec()).collect(),
            });
        }
    }
    out
}

/// Scores sequences of any lengths (rows of `width` values each) in batches of
/// `batch_size`, in order: each batch is padded to its longest sequence by holding its
/// last row, and each sequence's outputs are cut back to its own length. The LSTM is
/// causal, so the padding changes nothing before it.
pub(crate) fn score_ragged(host: &HostModel, sequences: &[Vec<Vec<f32>>], batch_size: usize) -> Vec<SequenceScores> {
    let mut out = Vec::with_capacity(sequences.len());
    for chunk in sequences.chunks(batch_size.max(1)) {
        let steps = chunk.iter().map(Vec::len).max().unwrap_or(0);
        if steps == 0 {
            out.extend(chunk.iter().map(|_| SequenceScores { score: Vec::new(), z: Vec::new() }));
            continue;
        }
        let width = chunk.iter().find_map(|rows| rows.first()).map_or(0, Vec::len);
        let zeros = vec![0.0; width];
        let row = |rows: &[Vec<f32>], t: usize| rows.get(t.min(rows.len().saturating_sub(1))).unwrap_or(&zeros).clone();
        let padded = Sequences { steps, width, data: chunk.iter().map(|rows| (0..steps).flat_map(|t| row(rows, t)).collect()).collect() };
        for (rows, mut scored) in chunk.iter().zip(score_on_host(host, &padded, chunk.len())) {
            scored.score.truncate(rows.len());
            scored.z.truncate(rows.len());
            out.push(scored);
        }
    }
    out
}

/// What the streaming detector says about one step.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamStep {
    /// 0-based step since the last reset.
    pub step: usize,
    /// Anomaly score.
    pub score: f64,
    /// The threshold eta_t it was compared with.
    pub threshold: f64,
    /// Latent mean.
    pub z: Vec<f32>,
    /// Whether the alarm has been raised (at this step or before).
    pub alarm: bool,
}

/// The model's clock of a stream of timed samples.
struct Clock {
    /// The execution's first sample's time, s: step 0.
    start_s: f64,
    /// The next step to score.
    next_step: usize,
    /// The last sample and its time, s.
    last_s: f64,
    last: Vec<f64>,
}

/// Online scoring of one execution at a time: O(1) work per step.
///
/// Observations come either with their times ([`Self::push_at`]), read onto the model's
/// clock as batch scoring reads them, at the training data's sample interval
/// ([`Self::push_next`], 1/20 s for feeding data), or already on the model's clock, one
/// per step ([`Self::push`]); the first one sets the offsets. A feeding window is scored step by step for as long as it lasts.
///
/// A model of imported series was trained on chunks of `steps` samples, each from a fresh
/// state with its own first row's offsets. Its stream never runs longer than that: every
/// `steps` samples the model state and the offsets restart (the alarm count goes on), at
/// the chunk boundaries where `feedlab score` cuts the series, so streaming a series
/// gives its batch scores (tested) and the LSTM never leaves the range of sequence
/// lengths it was trained on.
pub struct StreamingDetector<'a> {
    detector: &'a LstmVaeDetector,
    kind: ThresholdKind,
    c: f64,
    state: Option<HostState>,
    first: Option<Vec<f64>>,
    step: usize,
    /// Samples after which the model state restarts (series models), and those since the
    /// last restart.
    horizon: Option<usize>,
    since_restart: usize,
    counter: AlarmCounter,
    /// With timed samples ([`Self::push_at`]): where the model's clock stands.
    clock: Option<Clock>,
    /// Samples taken by [`Self::push_next`] since the last reset.
    samples: usize,
}

impl<'a> StreamingDetector<'a> {
    pub(crate) fn new(detector: &'a LstmVaeDetector, kind: ThresholdKind, c: f64) -> StreamingDetector<'a> {
        StreamingDetector {
            detector,
            kind,
            c,
            state: None,
            first: None,
            step: 0,
            horizon: detector.preprocessor.channels.is_series().then_some(detector.preprocessor.steps),
            since_restart: 0,
            counter: AlarmCounter::new(detector.config.threshold.min_alarm_steps),
            clock: None,
            samples: 0,
        }
    }

    /// Starts a new execution.
    pub fn reset(&mut self) {
        *self = StreamingDetector::new(self.detector, self.kind, self.c);
    }

    /// Takes one observation stamped `time_s` (s, increasing within an execution) and
    /// scores every step of the model's clock it completes (none, one or several): each
    /// read between this sample and the one before it as batch scoring reads it
    /// ([`crate::preprocess::between`]), so a stream of a window's samples gives its
    /// batch scores whatever the samples' timing. [`Self::push`] is this for samples
    /// already on the clock.
    pub fn push_at(&mut self, time_s: f64, row: &[f64]) -> Result<Vec<StreamStep>, DetectorError> {
        let pre = &self.detector.preprocessor;
        if row.len() != pre.width() {
            return Err(DetectorError::ChannelCount { expected: pre.width(), names: pre.channels.joined(), got: row.len() });
        }
        let step = self.step;
        let time_error = |problem: String| DetectorError::Time { step, problem };
        if !time_s.is_finite() {
            return Err(time_error(format!("{time_s} is not a number of seconds")));
        }
        let Some(clock) = &mut self.clock else {
            self.clock = Some(Clock { start_s: time_s, next_step: 1, last_s: time_s, last: row.to_vec() });
            return Ok(vec![self.push(row)?]);
        };
        if time_s <= clock.last_s {
            return Err(time_error(format!("{time_s} s does not come after the previous sample's {} s", clock.last_s)));
        }
        let mut values = Vec::new();
        match pre.step_secs {
            None => values.push(row.to_vec()),
            Some(dt) => {
                let snap = pre.snap_secs();
                loop {
                    let t = clock_step(clock.start_s, dt, clock.next_step);
                    if t > time_s + snap {
                        break;
                    }
                    values.push(between(clock.last_s, &clock.last, time_s, row, t, snap));
                    clock.next_step += 1;
                }
            }
        }
        (clock.last_s, clock.last) = (time_s, row.to_vec());
        values.iter().map(|v| self.push(v)).collect()
    }

    /// Takes the next sample of a stream without times: `sample_secs` (the training
    /// data's sample interval) after the one before it, read onto the model's clock as
    /// [`Self::push_at`] does (for series, whose samples are steps: [`Self::push`]).
    pub fn push_next(&mut self, row: &[f64]) -> Result<Vec<StreamStep>, DetectorError> {
        let Some(dt) = self.detector.preprocessor.sample_secs else { return Ok(vec![self.push(row)?]) };
        let time_s = self.samples as f64 * dt;
        self.samples += 1;
        self.push_at(time_s, row)
    }

    /// Scores one observation already on the model's clock (the model's channels, in its
    /// order, raw units): one step.
    pub fn push(&mut self, row: &[f64]) -> Result<StreamStep, DetectorError> {
        let pre = &self.detector.preprocessor;
        if row.len() != pre.width() {
            return Err(DetectorError::ChannelCount { expected: pre.width(), names: pre.channels.joined(), got: row.len() });
        }
        check_finite("stream", &pre.channels.names, self.step, row)?;
        if self.horizon == Some(self.since_restart) {
            (self.state, self.first, self.since_restart) = (None, None, 0);
        }
        self.since_restart += 1;
        let first = self.first.get_or_insert_with(|| row.to_vec());
        let x = pre.row(row, first);
        let host = &self.detector.host;
        let state = self.state.get_or_insert_with(|| host.initial_state());
        let out = host.step(&x, state);
        let (score, z) = (out.score, out.z);
        let threshold = match self.kind {
            ThresholdKind::StateBased => self.detector.threshold.expected(&z) + self.c,
            ThresholdKind::Fixed => self.c,
        };
        let alarm = self.counter.push(score, threshold);
        let step = self.step;
        self.step += 1;
        Ok(StreamStep { step, score, threshold, z, alarm })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend;
    use crate::lstm_vae::ModelConfig;
    use crate::lstm_vae::model::gaussian_nll;

    /// A seeded model of `hidden` units and `latent` dimensions on `channels`, and `n`
    /// sequences of `steps` values in [-1, 1).
    fn model_and_sequences(hidden: usize, latent: usize, channels: usize, steps: usize, n: usize) -> (LstmVae, Sequences) {
        let device = backend::device();
        let config = ModelConfig { hidden, latent, ..ModelConfig::default() };
        let model = backend::seeded(&device, 3, || LstmVae::new(&config, channels, &device));
        let value = |i: usize| ((i * 7919 + 17) % 1009) as f32 / 1009.0 * 2.0 - 1.0;
        let data = (0..n).map(|s| (0..steps * channels).map(|i| value(i + 1000 * s)).collect()).collect();
        (model, Sequences { steps, width: channels, data })
    }

    /// Host batch scoring against burn's forward pass of the same model (the training
    /// graph's arithmetic, z at its mean): scores within 1e-4 relative, latent means
    /// within 1e-5, on shapes with a partial last batch and H not a multiple of 16.
    #[test]
    fn host_scores_equal_burns_forward_pass() {
        let device = backend::device();
        for (hidden, latent, channels, steps, n) in [(16, 3, 17, 30, 5), (7, 2, 4, 9, 3)] {
            let (model, sequences) = model_and_sequences(hidden, latent, channels, steps, n);
            let host = score_sequences(&model, &sequences, 2).expect("host scores");
            let indices: Vec<usize> = (0..n).collect();
            let x = sequences.batch(&indices, &device);
            let vae = model.forward(x.clone(), None);
            let burn_scores = backend::to_vec(gaussian_nll::<3, 2>(x, vae.x_mean.clone(), vae.x_variance())).expect("scores");
            let burn_z = backend::to_vec(vae.z_mean).expect("z");
            for (s, h) in host.iter().enumerate() {
                for t in 0..steps {
                    let want = burn_scores[s * steps + t];
                    assert!((h.score[t] - want).abs() <= 1e-4 * want.abs().max(1.0), "sequence {s} step {t}: {} vs {want}", h.score[t]);
                    for (k, z) in h.z[t].iter().enumerate() {
                        let want = burn_z[(s * steps + t) * latent + k];
                        assert!((z - want).abs() <= 1e-5, "z at {s}/{t}/{k}: {z} vs {want}");
                    }
                }
            }
        }
    }

    /// The streaming step is batch scoring's step at one row: a sequence pushed through
    /// it step by step gets its batch scores' and latent means' bits.
    #[test]
    fn streamed_steps_give_the_batch_bits() {
        let (channels, steps) = (4, 11);
        let (model, sequences) = model_and_sequences(9, 3, channels, steps, 3);
        let host = model.host().expect("host model");
        let batch = score_on_host(&host, &sequences, 3);
        for (s, scored) in batch.iter().enumerate() {
            let mut state = host.initial_state();
            for t in 0..steps {
                let step = host.step(&sequences.data[s][t * channels..(t + 1) * channels], &mut state);
                assert_eq!(step.score.to_bits(), f64::from(scored.score[t]).to_bits(), "sequence {s} step {t}");
                assert_eq!(step.z, scored.z[t], "sequence {s} step {t}");
            }
        }
    }

    /// Batch scoring runs each chunk whole on one thread, the chunks cut by the thread
    /// count: 1, 2 and 3 threads give the same bits (batch 40 in chunks of 32 and 8, of
    /// 20 and 20, of 16, 16 and 8).
    #[test]
    fn host_scores_are_bit_identical_whatever_the_thread_count() {
        let n = 40;
        let (model, sequences) = model_and_sequences(9, 3, 4, 11, n);
        let bits = |threads: usize| {
            crate::lstm::threads::set_budget(threads);
            let scored = score_sequences(&model, &sequences, n).expect("host scores");
            scored
                .iter()
                .flat_map(|s| s.score.iter().map(|v| v.to_bits()).chain(s.z.iter().flatten().map(|v| v.to_bits())))
                .collect::<Vec<u32>>()
        };
        let one = bits(1);
        assert_eq!(one, bits(2));
        assert_eq!(one, bits(3));
        crate::lstm::threads::set_budget(crate::lstm::threads::cores());
    }
}
