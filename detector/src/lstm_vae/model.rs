//! The LSTM-VAE of Park et al. (2018): an LSTM encoder to a per-step Gaussian latent,
//! an LSTM decoder to a per-step diagonal Gaussian over the observation.

use super::config::ModelConfig;
use super::gaussian_op::{gaussian_nll_of_raw, softplus_variance};
use crate::lstm::{FusedLstm, LstmCarry};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;

/// ln(2π), of the Gaussian NLL (here and on the host path).
pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// The LSTM-VAE.
#[derive(Module, Debug)]
pub struct LstmVae {
    encoder: FusedLstm,
    z_mean: Linear,
    z_variance: Linear,
    decoder: FusedLstm,
    x_mean: Linear,
    x_variance: Linear,
    min_variance: f64,
}

/// Distributions of a forward pass, `[batch, steps, ·]` each.
#[derive(Debug, Clone)]
pub struct VaeOutput {
    /// Latent mean.
    pub z_mean: Tensor<3>,
    /// Latent variance.
    pub z_variance: Tensor<3>,
    /// Reconstruction mean.
    pub x_mean: Tensor<3>,
    /// The reconstruction variance's head output before softplus and the floor: the loss
    /// takes the NLL from it in one operation ([`VaeOutput::x_variance`] gives the variance).
    pub x_raw_variance: Tensor<3>,
    /// The variance floor.
    pub min_variance: f32,
}

impl VaeOutput {
    /// Reconstruction variance.
    pub fn x_variance(&self) -> Tensor<3> {
        softplus_variance(self.x_raw_variance.clone(), self.min_variance)
    }
}

/// The carried state of both LSTMs for step-by-step scoring.
#[derive(Debug, Clone)]
pub struct StepState {
    encoder: LstmCarry,
    decoder: LstmCarry,
}

/// One step's distributions, `[batch, ·]` each.
#[derive(Debug, Clone)]
pub struct StepOutput {
    /// Latent mean.
    pub z_mean: Tensor<2>,
    /// Reconstruction mean.
    pub x_mean: Tensor<2>,
    /// Reconstruction variance.
    pub x_variance: Tensor<2>,
}

impl LstmVae {
    /// A freshly initialised model for `channels` inputs.
    pub fn new(config: &ModelConfig, channels: usize, device: &Device) -> LstmVae {
        let (h, l) = (config.hidden, config.latent);
        LstmVae {
            encoder: FusedLstm::new(channels, h, device),
            z_mean: LinearConfig::new(h, l).init(device),
            z_variance: LinearConfig::new(h, l).init(device),
            decoder: FusedLstm::new(l, h, device),
            x_mean: LinearConfig::new(h, channels).init(device),
            x_variance: LinearConfig::new(h, channels).init(device),
            min_variance: config.min_variance,
        }
    }

    fn variance<const D: usize>(&self, raw: Tensor<D>) -> Tensor<D> {
        softplus_variance(raw, self.min_variance as f32)
    }

    /// A whole batch of sequences. `latent_noise` (standard normal, `[batch, steps,
    /// latent]`) draws z by reparameterisation; without it z is the latent mean, as at
    /// test time.
    pub fn forward(&self, x: Tensor<3>, latent_noise: Option<Tensor<3>>) -> VaeOutput {
        let h = self.encoder.forward(x);
        let z_mean = self.z_mean.forward(h.clone());
        let z_variance = self.variance(self.z_variance.forward(h));
        let z = match latent_noise {
            Some(eps) => z_mean.clone() + z_variance.clone().sqrt() * eps,
            None => z_mean.clone(),
        };
        let hd = self.decoder.forward(z);
        let x_mean = self.x_mean.forward(hd.clone());
        let x_raw_variance = self.x_variance.forward(hd);
        VaeOutput { z_mean, z_variance, x_mean, x_raw_variance, min_variance: self.min_variance as f32 }
    }

    /// The model on the host, for streaming and batch scoring.
    pub(crate) fn host(&self) -> Result<super::host_step::HostModel, crate::DetectorError> {
        super::host_step::HostModel::read(&self.encoder, &self.z_mean, &self.decoder, &self.x_mean, &self.x_variance, self.min_variance)
    }

    /// The zero state for `batch` streams.
    pub fn initial_state(&self, batch: usize, device: &Device) -> StepState {
        StepState {
            encoder: LstmCarry::zeros(batch, self.encoder.hidden(), device),
            decoder: LstmCarry::zeros(batch, self.decoder.hidden(), device),
        }
    }

    /// One step `[batch, channels]` with the latent mean, carrying the state, through
    /// burn tensors. The streaming detector runs `LstmVae::host`'s step instead; this
    /// one is the benchmark's tensor-path comparison.
    pub fn step(&self, x: Tensor<2>, state: StepState) -> (StepOutput, StepState) {
        let encoder = self.encoder.step(x, state.encoder);
        let z_mean = self.z_mean.forward(encoder.hidden());
        let decoder = self.decoder.step(z_mean.clone(), state.decoder);
        let hd = decoder.hidden();
        let x_mean = self.x_mean.forward(hd.clone());
        let x_variance = self.variance(self.x_variance.forward(hd));
        (StepOutput { z_mean, x_mean, x_variance }, StepState { encoder, decoder })
    }
}

/// Per-step negative log-likelihood of `x` under N(mean, diag(variance)), summed over
/// the last dimension: the anomaly score. `[b, s, d]` in, `[b, s]` out. In burn tensor
/// operations; training and scoring compute it in one fused pass from the raw variance
/// (`gaussian_op`, `gaussian`), which the tests hold to this.
pub fn gaussian_nll<const D: usize, const R: usize>(x: Tensor<D>, mean: Tensor<D>, variance: Tensor<D>) -> Tensor<R> {
    let squared = (x - mean).powi_scalar(2) / variance.clone();
    let per_channel = (squared + variance.log()).add_scalar(LN_2PI).mul_scalar(0.5);
    per_channel.sum_dim(D - 1).squeeze_dim(D - 1)
}

/// The denoising variational lower bound, negated: Gaussian NLL of the clean `x` plus
/// the KL divergence to the progress prior `N(prior, I)` (`prior` `[1, steps, latent]`),
/// summed over steps, averaged over the batch. Returns (loss, nll, kl) as scalars.
pub fn loss(x: Tensor<3>, out: &VaeOutput, prior: Tensor<3>) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let batch = x.dims()[0] as f64;
    let nll: Tensor<2> = gaussian_nll_of_raw(x, out.x_mean.clone(), out.x_raw_variance.clone(), out.min_variance);
    let nll = nll.sum().div_scalar(batch);
    let v = out.z_variance.clone();
    let kl = (v.clone() + (out.z_mean.clone() - prior).powi_scalar(2) - v.log()).sub_scalar(1.0).mul_scalar(0.5);
    let kl = kl.sum().div_scalar(batch);
    (nll.clone() + kl.clone(), nll, kl)
}

/// The progress prior's means `[1, steps, latent]`, moving linearly from `start` at the
/// first step to `end` at the last.
pub fn progress_prior(config: &ModelConfig, device: &Device) -> Tensor<3> {
    let (t, l) = (config.steps, config.latent);
    let mut values = Vec::with_capacity(t * l);
    for k in 0..t {
        let progress = k as f64 / (t - 1) as f64;
        for d in 0..l {
            let (a, b) = (config.prior_start[d], config.prior_end[d]);
            values.push((a + (b - a) * progress) as f32);
        }
    }
    Tensor::from_data(TensorData::new(values, [1, t, l]), device)
}
