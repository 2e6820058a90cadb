//! Times LSTM-VAE training steps (`train_batch`, 17 channels) with the fused LSTM's
//! training calls on 1 or 2 threads (`threads::set_training_budget`), the fastest and
//! the median of `batches` steps, with nothing else in the process, so that the two can
//! be profiled apart:
//! `cargo run --release -p feedlab-detector --example lstm_training [threads] [batch]
//! [steps] [hidden] [batches]`.
use feedlab_detector::backend;
use feedlab_detector::lstm;
use feedlab_detector::lstm_vae::LstmVaeConfig;
use feedlab_detector::lstm_vae::data::Sequences;
use feedlab_detector::lstm_vae::model::{LstmVae, progress_prior};
use feedlab_detector::lstm_vae::training::train_batch;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Duration;

mod common;

use common::{Args, time};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    backend::keep_freed_memory();
    let args = Args::read();
    let arg = |i: usize, default: usize| args.get(i, default);
    let (threads, batch, steps, hidden, batches) = (arg(0, 1), arg(1, 32), arg(2, 200), arg(3, 64), arg(4, 60));
    lstm::threads::set_budget(threads);
    lstm::threads::set_training_budget(threads);
    let mut config = LstmVaeConfig::default();
    config.model.steps = steps;
    config.model.hidden = hidden;
    config.training.batch_size = batch;
    let config = config.check()?;
    let width = 17;
    let device = backend::device().autodiff();
    let prior = progress_prior(&config.model, &device);
    let data = (0..batch).map(|b| (0..steps * width).map(|i| ((i * 7919 + b * 31) % 1000) as f32 / 1000.0).collect()).collect();
    let sequences = Sequences { steps, width, data };
    let indices: Vec<usize> = (0..batch).collect();
    let mut model = Some(LstmVae::new(&config.model, width, &device));
    let mut optim = burn::optim::AdamConfig::new().init();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (fastest, median) = time(batches, Duration::ZERO, || {
        // train_batch takes the model and gives it back; it is always there to take.
        if let Some(m) = model.take() {
            let x = sequences.batch(&indices, &device);
            let (m, loss) = train_batch(m, &mut optim, x, &prior, &config, &mut rng);
            model = Some(m);
            std::hint::black_box(loss);
        }
    });
    println!(
        "threads {threads}, batch {batch}, T {steps}, H {hidden}: fastest / median of {batches} training steps {fastest:.2} / {median:.2} ms"
    );
    Ok(())
}
