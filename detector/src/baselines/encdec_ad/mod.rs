//! EncDec-AD (Malhotra et al. 2016): an LSTM encoder-decoder reconstructs each sliding
//! window (in reverse order, from the encoder's final state); the error vector of the
//! newest step is scored under a Gaussian with diagonal covariance fitted on normal
//! validation windows.
//!
//! The network's reconstruction error is one burn operation with its own backward pass
//! (`op`), over host arithmetic (`reconstruction`) that runs both LSTMs through the fused
//! kernel; `Net::reference_error` is the same network in burn's tensor operations, which
//! the tests hold it to.

mod op;
mod reconstruction;
#[cfg(test)]
mod tests;

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;

use super::nn::{Samples, batch, train};
use super::{Baseline, BaselineConfig, prepare, sequences, sliding_windows, window_split};
use crate::backend::{self, to_vec};
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::lstm::FusedLstm;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;
use crate::window_source::WindowSource;

#[derive(Module, Debug)]
struct Net {
    encoder: FusedLstm,
    decoder: FusedLstm,
    output: Linear,
    window: usize,
    channels: usize,
}

impl Net {
    fn new(window: usize, channels: usize, hidden: usize, device: &Device) -> Net {
        Net {
            encoder: FusedLstm::new(channels, hidden, device),
            decoder: FusedLstm::new(channels, hidden, device),
            output: LinearConfig::new(hidden, channels).init(device),
            window,
            channels,
        }
    }

    /// `[batch, window * channels]` → reconstruction − input, `[batch, window, channels]`
    /// in the input's time order: one fused operation (`op`).
    fn error(&self, flat: Tensor<2>) -> Tensor<3> {
        let [b, _] = flat.dims();
        let x = flat.reshape([b, self.window, self.channels]);
        op::reconstruction_error(x, &self.encoder, &self.decoder, &self.output)
    }

    /// The absolute reconstruction error, what the scores are made of.
    fn abs_error(&self, flat: Tensor<2>) -> Tensor<3> {
        self.error(flat).abs()
    }

    /// [`Net::error`] with burn's tensor operations around the two LSTM nodes: the
    /// reference the fused operation is tested against.
    #[cfg(test)]
    fn reference_error(&self, flat: Tensor<2>) -> Tensor<3> {
        let [b, _] = flat.dims();
        let x = flat.reshape([b, self.window, self.channels]);
        let units = self.encoder.hidden();
        let device = x.device();
        let encoded = self.encoder.states(x.clone(), Tensor::zeros([b, 2 * units], &device));
        let summary = encoded.narrow(1, self.window - 1, 1).reshape([b, 2 * units]);
        // The decoder sees zeros and unrolls from the encoder's summary, newest step first.
        let zeros = Tensor::zeros([b, self.window, self.channels], &device);
        let h = self.decoder.states(zeros, summary).narrow(2, 0, units);
        self.output.forward(h).flip([1]) - x
    }
}

/// A fitted EncDec-AD.
pub struct EncDecAd {
    preprocessor: Preprocessor,
    net: Net,
    mean: Vec<f64>,
    variance: Vec<f64>,
}

impl EncDecAd {
    /// Fits on the normal windows of the training and pre-training data.
    pub fn fit(
        train_set: &[RawWindow],
        pretrain: &dyn WindowSource,
        channels: &ChannelSet,
        config: &BaselineConfig,
    ) -> Result<EncDecAd, DetectorError> {
        let prepared = prepare(train_set, pretrain, channels, config)?;
        let (train_w, valid_w) = window_split(&prepared, config);
        let d = channels.len();
        let device = backend::device().autodiff();
        let net = backend::seeded(&device, config.seed, || Net::new(config.window, d, config.encdec_hidden, &device));
        let net = train(net, &train_w, &valid_w, config, &device, |m: &Net, x| m.error(x).powi_scalar(2).mean())?;
        // Two passes over the validation windows (the mean, then the spread about it), so
        // their errors are never all held.
        let plain = backend::device();
        let n = valid_w.len().max(1) as f64;
        let mut sum = vec![0.0; d];
        each_newest_error(&net, &valid_w, &plain, &mut |e| sum.iter_mut().zip(e).for_each(|(s, v)| *s += v))?;
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let mut spread = vec![0.0; d];
        each_newest_error(&net, &valid_w, &plain, &mut |e| {
            spread.iter_mut().zip(e).zip(&mean).for_each(|((s, v), m)| *s += (v - m).powi(2))
        })?;
        let variance = spread.iter().map(|s| (s / n).max(1e-8)).collect();
        Ok(EncDecAd { preprocessor: prepared.preprocessor, net, mean, variance })
    }
}

/// The error vector of each window's newest step, in order.
fn each_newest_error(net: &Net, windows: &dyn Samples, device: &Device, each: &mut dyn FnMut(&[f64])) -> Result<(), DetectorError> {
    let (l, d) = (net.window, net.channels);
    let idx: Vec<usize> = (0..windows.len()).collect();
    for chunk in idx.chunks(4096) {
        let e = to_vec(net.abs_error(batch(windows, chunk, device)?))?;
        for row in e.chunks(l * d) {
            let newest: Vec<f64> = row[(l - 1) * d..].iter().map(|&v| v as f64).collect();
            each(&newest);
        }
    }
    Ok(())
}

/// The error vector of each window's newest step.
fn newest_errors(net: &Net, windows: &dyn Samples, device: &Device) -> Result<Vec<Vec<f64>>, DetectorError> {
    let mut out = Vec::with_capacity(windows.len());
    each_newest_error(net, windows, device, &mut |e| out.push(e.to_vec()))?;
    Ok(out)
}

impl Baseline for EncDecAd {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        let device = backend::device();
        let mut out = Vec::with_capacity(inputs.len());
        for ((time_s, rows), e) in sequences(&self.preprocessor, inputs)?.into_iter().zip(inputs) {
            let errors = newest_errors(&self.net, &sliding_windows(&rows, self.net.window), &device)?;
            let margin =
                errors.iter().map(|v| v.iter().enumerate().map(|(c, x)| (x - self.mean[c]).powi(2) / self.variance[c]).sum()).collect();
            out.push(StepMargins { execution_id: e.id, time_s, margin });
        }
        Ok(out)
    }
}
