//! Times fitting and scoring the neural baselines of Table I (AE, EncDec-AD) on synthetic
//! 17-channel executions, with nothing else in the process, so that each can be profiled
//! on its own: `cargo run --release -p feedlab-detector --example baseline_fit
//! [executions] [epochs]`. Every epoch runs (patience = epochs), so the times of two
//! builds compare.
use feedlab_detector::baselines::autoencoder::Autoencoder;
use feedlab_detector::baselines::encdec_ad::EncDecAd;
use feedlab_detector::baselines::{Baseline, BaselineConfig};
use feedlab_detector::channels::{ChannelSet, RawWindow};
use std::time::Instant;

mod common;

use common::Args;

/// A smooth execution of `steps` samples at 20 Hz, different for every `id`.
fn execution(id: u32, steps: usize) -> RawWindow {
    let times_s: Vec<f64> = (0..steps).map(|t| t as f64 / 20.0).collect();
    let values = times_s
        .iter()
        .map(|&t| {
            (0..17).map(|c| ((c as f64 + 1.0) * t * 0.7 + id as f64 * 0.37).sin() + 0.1 * ((id as usize * 7919 + c) % 13) as f64).collect()
        })
        .collect();
    RawWindow { id, times_s, values }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    feedlab_detector::backend::keep_freed_memory();
    let args = Args::read();
    let (executions, epochs) = (args.get(0, 300), args.get(1, 3));
    let config = BaselineConfig { max_epochs: epochs, patience: epochs, ..BaselineConfig::default() };
    config.check()?;
    let channels = ChannelSet::raw17();
    let train: Vec<RawWindow> = (0..executions as u32).map(|id| execution(id, 160)).collect();
    let test: Vec<RawWindow> = (0..100).map(|id| execution(100_000 + id, 160)).collect();
    println!("{executions} executions of 140 steps, raw17, {epochs} epochs, 100 executions scored");
    let timed =
        |name: &str, fit: &dyn Fn() -> Result<Box<dyn Baseline>, Box<dyn std::error::Error>>| -> Result<(), Box<dyn std::error::Error>> {
            let started = Instant::now();
            let model = fit()?;
            let fit_secs = started.elapsed().as_secs_f64();
            let started = Instant::now();
            std::hint::black_box(model.margins(&test)?);
            println!("{name}: fit {fit_secs:.2} s, scoring {:.2} s", started.elapsed().as_secs_f64());
            Ok(())
        };
    timed("AE", &|| Ok(Box::new(Autoencoder::fit(&train, &[], &channels, &config)?)))?;
    timed("EncDec-AD", &|| Ok(Box::new(EncDecAd::fit(&train, &[], &channels, &config)?)))?;
    Ok(())
}
