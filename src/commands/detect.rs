//! `feedlab detect`: online monitoring. Reads one CSV line of observations per 20 Hz
//! step on stdin (after a header naming the channels), writes one line per step with
//! score, threshold and alarm, flushed at once so a robot's loop can pipe through it.

use anyhow::{Context, Result};
use feedlab_detector::lstm_vae::LstmVaeDetector;
use feedlab_detector::threshold::ThresholdKind;
use std::io::{BufRead, Write};
use std::path::Path;

pub fn run(model: &Path, fixed: bool, c: Option<f64>) -> Result<()> {
    let detector = LstmVaeDetector::load(model, None)?;
    let kind = if fixed { ThresholdKind::Fixed } else { ThresholdKind::StateBased };
    let c = c.unwrap_or(detector.calibration.c(kind));
    let names = &detector.channels().names;
    let mut stream = detector.stream_with_c(kind, c);

    let stdin = std::io::stdin();
    let mut lines = stdin.lock().lines().enumerate();
    let (_, header) = lines.next().context("stdin is empty: expected a CSV header with the channel names")?;
    let header = header.context("reading stdin")?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    // Where each model channel sits among the input's columns.
    let mut position = Vec::with_capacity(names.len());
    for name in names {
        let i = columns.iter().position(|c| c == name).with_context(|| {
            format!("line 1: the header lacks channel `{name}` (the model reads: {})", names.join(","))
        })?;
        position.push(i);
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    writeln!(out, "execution,step,score,threshold,alarm")?;
    let mut execution = 0;
    let mut row = vec![0.0; names.len()];
    for (n, line) in lines {
        let line = line.context("reading stdin")?;
        let line = line.trim();
        if line.is_empty() || line.eq_ignore_ascii_case("reset") {
            stream.reset();
            execution += 1;
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            anyhow::bail!("line {}: {} values, the header has {} columns", n + 1, fields.len(), columns.len());
        }
        for (value, &i) in row.iter_mut().zip(&position) {
            *value = fields[i].parse().with_context(|| format!("line {}: `{}` is not a number (column `{}`)", n + 1, fields[i], columns[i]))?;
        }
        let step = stream.push(&row).with_context(|| format!("line {}", n + 1))?;
        writeln!(out, "{execution},{},{:.4},{:.4},{}", step.step, step.score, step.threshold, u8::from(step.alarm))?;
        out.flush()?;
    }
    Ok(())
}
