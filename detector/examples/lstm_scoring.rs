//! Times batched LSTM-VAE scoring (`score_sequences`, 17 channels) with 1 and 2 threads,
//! the fastest and the median of `calls` batches each, with nothing else in the process
//! (the benchmark also runs PyTorch), so that it can be profiled alone:
//! `cargo run --release -p feedlab-detector --example lstm_scoring [batch] [steps]
//! [hidden] [calls]`.
use feedlab_detector::lstm;
use feedlab_detector::lstm_vae::data::Sequences;
use feedlab_detector::lstm_vae::inference::score_sequences;
use feedlab_detector::lstm_vae::model::LstmVae;
use feedlab_detector::lstm_vae::LstmVaeConfig;
use feedlab_detector::backend;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    backend::keep_freed_memory();
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let arg = |i: usize, default: usize| args.get(i).copied().unwrap_or(default);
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
    for threads in [1, 2, 1, 2] {
        lstm::threads::set_budget(threads);
        let mut ms: Vec<f64> = (0..calls)
            .map(|_| {
                let started = Instant::now();
                std::hint::black_box(score_sequences(&model, &sequences, batch)).map(|_| started.elapsed().as_secs_f64() * 1e3)
            })
            .collect::<Result<_, _>>()?;
        ms.sort_by(f64::total_cmp);
        println!("threads {threads}: {:.3} / {:.3}", ms[0], ms[calls / 2]);
    }
    Ok(())
}
