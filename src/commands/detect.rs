//! `feedlab detect`: online monitoring. Reads one CSV line of observations per sample on
//! stdin (after a header naming the channels), writes one line per step of the model's
//! clock with score, threshold and alarm, flushed at once so a robot's loop can pipe
//! through it. With a `time_s` column the samples may come at any times: they are read
//! onto the model's clock as a study's batch scoring reads them, so the output equals
//! the study's; without one they are taken to come at the training data's sample
//! interval (1/20 s for feeding data; for series models each line is a step).
//! With `--adapt K`, c is re-centred on the person after their first K executions.
//! A point-wise study's model carries the study's pipeline: each run's first rows are its
//! training rows (`--baseline-rows`), every later row gets the study's margin and alarm.

use anyhow::{Context, Result};
use feedlab_detector::lstm_vae::{LstmVaeDetector, StreamingDetector};
use feedlab_detector::series_pipeline::SeriesStream;
use feedlab_detector::threshold::ThresholdKind;
use std::io::{BufRead, Read, Write};
use std::path::Path;

/// Re-centring c on one person after their first `k` executions.
struct Adaptation {
    k: usize,
    pool_median: f64,
    statistics: Vec<f64>,
    margins: Vec<f64>,
    min_steps: usize,
}

impl Adaptation {
    fn new(detector: &LstmVaeDetector, kind: ThresholdKind, k: usize, c_given: bool) -> Result<Adaptation> {
        if c_given {
            anyhow::bail!("--adapt re-centres the checkpoint's calibrated c; it cannot be combined with --c");
        }
        let Some(across) = &detector.calibration.across_people else {
            anyhow::bail!(
                "--adapt needs a checkpoint whose c was chosen across people (`feedlab train` on a dataset of 2 or more participants, threshold.cross_fit_groups ≥ 2)"
            );
        };
        Ok(Adaptation {
            k,
            pool_median: across.pool_median(kind),
            statistics: Vec::new(),
            margins: Vec::new(),
            min_steps: detector.config.threshold.min_alarm_steps,
        })
    }

    /// At an execution's end: the adapted c once the k-th execution has ended.
    fn end_execution(&mut self, c: f64) -> Option<f64> {
        if self.statistics.len() >= self.k {
            return None;
        }
        self.statistics.push(feedlab_detector::threshold::alarm_statistic(&self.margins, self.min_steps));
        self.margins.clear();
        (self.statistics.len() == self.k).then(|| feedlab_detector::calibration::adapted_c(c, self.pool_median, &self.statistics))
    }
}

/// A feeding model's stream, with its optional adaptation.
struct Feeding<'a> {
    detector: &'a LstmVaeDetector,
    kind: ThresholdKind,
    c: f64,
    stream: StreamingDetector<'a>,
    adaptation: Option<Adaptation>,
}

/// What a stream's lines go through: a feeding model, or a point-wise study's pipeline.
enum Monitor<'a> {
    Feeding(Box<Feeding<'a>>),
    Series(Box<SeriesStream<'a>>),
}

impl<'a> Monitor<'a> {
    fn new(
        detector: &'a LstmVaeDetector,
        kind: ThresholdKind,
        c: Option<f64>,
        adapt: Option<usize>,
        baseline_rows: Option<usize>,
    ) -> Result<Monitor<'a>> {
        if detector.pipeline.is_some() {
            if adapt.is_some() {
                anyhow::bail!(
                    "--adapt re-centres a feeding checkpoint's c on a person; this model is a point-wise study's, whose runs begin with their training rows instead (--baseline-rows N)"
                );
            }
            return Ok(Monitor::Series(Box::new(SeriesStream::new(detector, kind, c, baseline_rows)?)));
        }
        if baseline_rows.is_some() {
            anyhow::bail!(
                "--baseline-rows: the model carries no point-wise pipeline (a point-wise study saves one with each LSTM-VAE, in OUT/models)"
            );
        }
        let adaptation = adapt.map(|k| Adaptation::new(detector, kind, k, c.is_some())).transpose()?;
        let c = c.unwrap_or(detector.calibration.c(kind));
        Ok(Monitor::Feeding(Box::new(Feeding { detector, kind, c, stream: detector.stream_with_c(kind, c), adaptation })))
    }

    fn header(&self) -> &'static str {
        match self {
            Monitor::Feeding(_) => "execution,step,score,threshold,alarm",
            Monitor::Series(_) => "execution,step,margin,c,alarm",
        }
    }

    /// A new execution (or run) begins.
    fn reset(&mut self) {
        match self {
            Monitor::Feeding(f) => {
                f.stream.reset();
                if let Some(adapted) = f.adaptation.as_mut().and_then(|a| a.end_execution(f.c)) {
                    f.c = adapted;
                    f.stream = f.detector.stream_with_c(f.kind, f.c);
                }
            }
            Monitor::Series(s) => s.reset(),
        }
    }

    /// The output lines of one input row (with its time, when the input has them).
    fn push(&mut self, execution: usize, time_s: Option<f64>, row: &[f64], out: &mut impl Write) -> Result<()> {
        match self {
            Monitor::Feeding(f) => {
                let steps = match time_s {
                    Some(t) => f.stream.push_at(t, row)?,
                    None => f.stream.push_next(row)?,
                };
                for step in steps {
                    if let Some(a) = f.adaptation.as_mut().filter(|a| a.statistics.len() < a.k) {
                        // Score minus the threshold without c: the study's margin.
                        a.margins.push(step.score - (step.threshold - f.c));
                    }
                    writeln!(out, "{execution},{},{:.4},{:.4},{}", step.step, step.score, step.threshold, u8::from(step.alarm))?;
                }
            }
            // Series rows are steps: their times are not needed.
            Monitor::Series(s) => {
                if let Some(step) = s.push(row)? {
                    writeln!(out, "{execution},{},{:.6},{:.6},{}", step.step, step.margin, s.c(), u8::from(step.alarm))?;
                }
            }
        }
        Ok(())
    }
}

pub fn run(model: &Path, fixed: bool, c: Option<f64>, adapt: Option<usize>, baseline_rows: Option<usize>) -> Result<()> {
    let detector = LstmVaeDetector::load(model, None)?;
    let kind = if fixed { ThresholdKind::Fixed } else { ThresholdKind::StateBased };
    let mut monitor = Monitor::new(&detector, kind, c, adapt, baseline_rows)?;
    let names = &detector.channels().names;

    let stdin = std::io::stdin();
    let mut lines = BoundedLines { input: stdin.lock(), buffer: Vec::new() }.enumerate();
    let (_, header) = lines.next().context("stdin is empty: expected a CSV header with the channel names")?;
    let header = header.context("line 1")?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    // Where each model channel sits among the input's columns.
    let mut position = Vec::with_capacity(names.len());
    for name in names {
        let i = columns
            .iter()
            .position(|c| c == name)
            .with_context(|| format!("line 1: the header lacks channel `{name}` (the model reads: {})", names.join(",")))?;
        position.push(i);
    }
    let time_column = columns.iter().position(|c| *c == TIME_COLUMN);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    writeln!(out, "{}", monitor.header())?;
    let mut execution = 0;
    let mut row = vec![0.0; names.len()];
    for (n, line) in lines {
        let line = line.with_context(|| format!("line {}", n + 1))?;
        let line = line.trim();
        if line.is_empty() || line.eq_ignore_ascii_case("reset") {
            monitor.reset();
            execution += 1;
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            anyhow::bail!("line {}: {} values, the header has {} columns", n + 1, fields.len(), columns.len());
        }
        for (value, (&field, &column)) in row.iter_mut().zip(position.iter().filter_map(|&i| fields.get(i).zip(columns.get(i)))) {
            *value = field.parse().with_context(|| format!("line {}: `{field}` is not a number (column `{column}`)", n + 1))?;
        }
        let time_s = match time_column {
            Some(i) => {
                let field = fields.get(i).copied().with_context(|| format!("line {}: no `{TIME_COLUMN}` value", n + 1))?;
                Some(field.parse::<f64>().with_context(|| format!("line {}: `{field}` is not a number (column `{TIME_COLUMN}`)", n + 1))?)
            }
            None => None,
        };
        monitor.push(execution, time_s, &row, &mut out).with_context(|| format!("line {}", n + 1))?;
        out.flush()?;
    }
    Ok(())
}

/// The input column that stamps each sample, s.
pub const TIME_COLUMN: &str = "time_s";

/// The longest line `detect` reads: a step of a few dozen numbers is well under 1 KiB, a
/// header of channel names a few KiB; anything longer is refused, not buffered.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// Lines of at most [`MAX_LINE_BYTES`], read without holding more than that.
struct BoundedLines<R> {
    input: R,
    buffer: Vec<u8>,
}

impl<R: BufRead> Iterator for BoundedLines<R> {
    type Item = Result<String>;

    fn next(&mut self) -> Option<Result<String>> {
        self.buffer.clear();
        let limit = MAX_LINE_BYTES as u64 + 1;
        match self.input.by_ref().take(limit).read_until(b'\n', &mut self.buffer) {
            Ok(0) => None,
            Err(e) => Some(Err(anyhow::Error::new(e).context("reading stdin"))),
            // Without a newline within the limit: a line too long to hold.
            Ok(_) if self.buffer.len() > MAX_LINE_BYTES && self.buffer.last() != Some(&b'\n') => {
                Some(Err(anyhow::anyhow!("a line longer than {MAX_LINE_BYTES} bytes (one step is one short line of numbers)")))
            }
            Ok(_) => {
                if self.buffer.last() == Some(&b'\n') {
                    self.buffer.pop();
                }
                Some(String::from_utf8(std::mem::take(&mut self.buffer)).context("not UTF-8 text"))
            }
        }
    }
}
