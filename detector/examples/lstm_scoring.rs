//! Times batched LSTM-VAE scoring (`score_sequences`, 17 channels) with 1 and 2 threads,
//! the fastest and the median of `calls` batches each, with nothing else in the process
//! (the benchmark also runs PyTorch), so that it can be profiled alone:
//! `cargo run --release -p feedlab-detector --example lstm_scoring [batch] [steps]
//! [hidden] [calls]`.
use feedlab_detector::backend;
use feedlab_detector::lstm;
use feedlab_detector::lstm_vae::LstmVaeConfig;
use feedlab_detector::lstm_vae::data::Sequences;
use feedlab_detector::lstm_vae::inference::score_sequences;
use feedlab_detector::lstm_vae::model::LstmVae;

mod common;

use common::{Args, time};
use std::time::Duration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    backend::keep_freed_memory();
    let args = Args::read();
    let arg = |i: usize, default: usize| args.get(i, default);
    let (batch, steps, hidden, calls) = (arg(0, 32), arg(1, 140), arg(2, 32), arg(3, 200));
    let mut config = LstmVaeConfig::default();
    config.model.steps = steps;
    config.model.hidden = hidden;
    let config = config.check()?;
    let width = 17;
    let device = backend::device();
    let model = LstmVae::new(&config.model, width, &device);
    let data = (0..batch).map(|b| (0..steps * width).map(|i| ((i * 7919 + b * 31) % 1000) as f32 / 1000.0).collect()).collect();
    let sequences = Sequences { steps, width, data };
    println!("batch {batch}, T {steps}, H {hidden}: fastest / median of {calls} batches, ms");
    // The same input every call: one that scores once scores every time.
    score_sequences(&model, &sequences, batch)?;
    for threads in [1, 2, 1, 2] {
        lstm::threads::set_budget(threads);
        let (fastest, median) = time(calls, Duration::ZERO, || {
            std::hint::black_box(score_sequences(&model, &sequences, batch)).ok();
        });
        println!("threads {threads}: {fastest:.3} / {median:.3}");
    }
    Ok(())
}
