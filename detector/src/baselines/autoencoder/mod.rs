//! AE: a dense autoencoder on sliding windows of normal data; score = squared
//! reconstruction error of the window, normalised per channel by its mean on normal
//! validation windows.
//!
//! The network's squared error is one burn operation with its own backward pass (`op`,
//! over the dense layers of `dense`); `Net::reference_squared_error` is the same network
//! in burn's tensor operations, which the tests hold it to.

mod dense;
mod op;
#[cfg(test)]
mod tests;

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;

use super::nn::{Samples, batch, train};
use super::{Baseline, BaselineConfig, prepare, sequences, sliding_windows, window_split};
use crate::backend::{self, to_vec};
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;
use crate::window_source::WindowSource;

#[derive(Module, Debug)]
struct Net {
    encode: Linear,
    latent: Linear,
    decode: Linear,
    output: Linear,
}

impl Net {
    fn new(width: usize, hidden: usize, latent: usize, device: &Device) -> Net {
        Net {
            encode: LinearConfig::new(width, hidden).init(device),
            latent: LinearConfig::new(hidden, latent).init(device),
            decode: LinearConfig::new(latent, hidden).init(device),
            output: LinearConfig::new(hidden, width).init(device),
        }
    }

    /// (AE(x) − x)², element-wise: one fused operation.
    fn squared_error(&self, x: Tensor<2>) -> Tensor<2> {
        op::squared_error(x, [&self.encode, &self.latent, &self.decode, &self.output])
    }

    /// [`Net::squared_error`] with burn's tensor operations, for tests.
    #[cfg(test)]
    fn reference_squared_error(&self, x: Tensor<2>) -> Tensor<2> {
        let h = self.encode.forward(x.clone()).tanh();
        let z = self.latent.forward(h);
        let h = self.decode.forward(z).tanh();
        (self.output.forward(h) - x).powi_scalar(2)
    }
}

/// A fitted AE.
pub struct Autoencoder {
    preprocessor: Preprocessor,
    net: Net,
    window: usize,
    /// Mean squared error per window element on normal validation windows.
    scale: Vec<f64>,
}

impl Autoencoder {
    /// Fits on the normal windows of the training and pre-training data.
    pub fn fit(
        train_set: &[RawWindow],
        pretrain: &dyn WindowSource,
        channels: &ChannelSet,
        config: &BaselineConfig,
    ) -> Result<Autoencoder, DetectorError> {
        let prepared = prepare(train_set, pretrain, channels, config)?;
        let (train_w, valid_w) = window_split(&prepared, config);
        let width = train_w.width();
        let device = backend::device().autodiff();
        let net = backend::seeded(&device, config.seed, || Net::new(width, config.ae_hidden, config.ae_latent, &device));
        let net = train(net, &train_w, &valid_w, config, &device, |m: &Net, x| m.squared_error(x).mean())?;
        let scale = mean_squared_error(&net, &valid_w)?.iter().map(|&e| e.max(1e-6)).collect();
        Ok(Autoencoder { preprocessor: prepared.preprocessor, net, window: config.window, scale })
    }
}

/// Mean squared error per window element over `samples`, in chunks so that a large
/// validation set is never one tensor.
fn mean_squared_error(net: &Net, samples: &dyn Samples) -> Result<Vec<f64>, DetectorError> {
    let device = backend::device();
    let mut sum = vec![0.0f64; samples.width()];
    let idx: Vec<usize> = (0..samples.len()).collect();
    for chunk in idx.chunks(4096) {
        let errors = to_vec(net.squared_error(batch(samples, chunk, &device)?))?;
        for row in errors.chunks_exact(sum.len()) {
            sum.iter_mut().zip(row).for_each(|(s, &e)| *s += e as f64);
        }
    }
    let n = samples.len().max(1) as f64;
    Ok(sum.into_iter().map(|s| s / n).collect())
}

impl Baseline for Autoencoder {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        let device = backend::device();
        let mut out = Vec::with_capacity(inputs.len());
        for ((time_s, rows), e) in sequences(&self.preprocessor, inputs)?.into_iter().zip(inputs) {
            let windows = sliding_windows(&rows, self.window);
            let width = windows[0].len();
            let idx: Vec<usize> = (0..windows.len()).collect();
            let errors = to_vec(self.net.squared_error(batch(&windows, &idx, &device)?))?;
            let margin = errors
                .chunks(width)
                .map(|row| row.iter().zip(&self.scale).map(|(&e, s)| e as f64 / s).sum::<f64>() / width as f64)
                .collect();
            out.push(StepMargins { execution_id: e.id, time_s, margin });
        }
        Ok(out)
    }
}
