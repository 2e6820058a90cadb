//! One interface over every detector of the study: fit on normal executions, then give
//! per-step margins whose crossing of a constant c raises the alarm. Sweeping c traces
//! a method's ROC curve.

use std::str::FromStr;

use feedlab_dataset::Execution;
use serde::{Deserialize, Serialize};

use crate::baselines;
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::lstm_vae::{LstmVaeConfig, LstmVaeDetector};
use crate::threshold::ThresholdKind;
use crate::window_source::WindowSource;

/// Per-step margins of one execution's feeding window: the alarm is raised at the
/// `min_alarm_steps`-th step whose margin exceeds c.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepMargins {
    /// Execution id.
    pub execution_id: u32,
    /// Time of each step, s, on the execution's clock.
    pub time_s: Vec<f64>,
    /// Margin per step (score minus its c-free threshold; -inf where a method never
    /// alarms, kept as such in JSON so cached folds read back).
    #[serde(with = "crate::json_f64::vec")]
    pub margin: Vec<f64>,
}

/// The methods of the paper's Table I.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Flags a random share of executions.
    Random,
    /// Per-step mean and spread of the normal training executions, largest |z|: the bar to clear.
    NominalBand,
    /// One-class SVM on sliding windows.
    Osvm,
    /// Gaussian HMM with a state-dependent likelihood threshold.
    HmmGp,
    /// Dense autoencoder on sliding windows.
    Ae,
    /// LSTM encoder-decoder with a Gaussian model of reconstruction errors.
    #[serde(rename = "encdec_ad")]
    EncDecAd,
    /// The LSTM-VAE with the state-based threshold.
    LstmVae,
    /// The LSTM-VAE with a fixed threshold (the paper's Fig. 8 comparison).
    LstmVaeFixed,
    /// Hotelling's T² of each step (process monitoring's classic).
    #[serde(rename = "hotelling_t2")]
    HotellingT2,
    /// PCA T² + Q (squared prediction error) of each step.
    #[serde(rename = "pca_t2q")]
    PcaT2Q,
}

impl Method {
    /// All methods, in the paper's column order.
    pub const ALL: [Method; 10] = [
        Method::Random,
        Method::NominalBand,
        Method::Osvm,
        Method::HmmGp,
        Method::Ae,
        Method::EncDecAd,
        Method::LstmVae,
        Method::LstmVaeFixed,
        Method::HotellingT2,
        Method::PcaT2Q,
    ];

    /// The five learnt methods of the paper's comparison.
    pub const LEARNT: [Method; 5] = [Method::Osvm, Method::HmmGp, Method::Ae, Method::EncDecAd, Method::LstmVae];

    /// The name used in configs and results.
    pub fn name(self) -> &'static str {
        match self {
            Method::Random => "random",
            Method::NominalBand => "nominal_band",
            Method::Osvm => "osvm",
            Method::HmmGp => "hmm_gp",
            Method::Ae => "ae",
            Method::EncDecAd => "encdec_ad",
            Method::LstmVae => "lstm_vae",
            Method::LstmVaeFixed => "lstm_vae_fixed",
            Method::HotellingT2 => "hotelling_t2",
            Method::PcaT2Q => "pca_t2q",
        }
    }

    /// The name in the paper's table.
    pub fn title(self) -> &'static str {
        match self {
            Method::Random => "RANDOM",
            Method::NominalBand => "Nominal band",
            Method::Osvm => "OSVM",
            Method::HmmGp => "HMM-GP",
            Method::Ae => "AE",
            Method::EncDecAd => "EncDec-AD",
            Method::LstmVae => "LSTM-VAE",
            Method::LstmVaeFixed => "LSTM-VAE (fixed threshold)",
            Method::HotellingT2 => "Hotelling T2",
            Method::PcaT2Q => "PCA T2+Q",
        }
    }
}

impl FromStr for Method {
    type Err = DetectorError;
    fn from_str(s: &str) -> Result<Method, DetectorError> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
            DetectorError::param("method", format!("unknown method `{s}` (known: {})", names.join(", ")))
        })
    }
}

/// Settings of every method, with defaults.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MethodSettings {
    /// The LSTM-VAE's hyperparameters.
    pub lstm_vae: LstmVaeConfig,
    /// The baselines' hyperparameters.
    pub baselines: baselines::BaselineConfig,
}

/// A fitted detector of any method.
pub enum Fitted {
    /// The LSTM-VAE, with the threshold kind its margins use.
    LstmVae(Box<LstmVaeDetector>, ThresholdKind),
    /// A baseline.
    Baseline(Box<dyn baselines::Baseline>),
}

impl Fitted {
    /// Per-step margins of `inputs` (feeding windows, or chunks of a series).
    pub fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        match self {
            Fitted::LstmVae(detector, kind) => Ok(detector.score_windows(inputs)?.iter().map(|s| s.step_margins(*kind)).collect()),
            Fitted::Baseline(b) => b.margins(inputs),
        }
    }

    /// How the LSTM-VAE's last training stage ended (None for the baselines).
    pub fn training(&self) -> Option<crate::lstm_vae::Trained> {
        match self {
            Fitted::LstmVae(detector, _) => detector.report.stages.last().map(|s| s.outcome()),
            Fitted::Baseline(_) => None,
        }
    }

    /// Per-step margins of the feeding windows of `executions`.
    pub fn margins_of(&self, executions: &[Execution], channels: &ChannelSet) -> Result<Vec<StepMargins>, DetectorError> {
        self.margins(&channels.windows(executions)?)
    }
}

/// Fits `method` on the normal executions of `train` (after pre-training on the windows
/// of `pretrain`, for the methods that pre-train). `LstmVae` and `LstmVaeFixed` fit the
/// same model.
pub fn fit(
    method: Method,
    train: &[Execution],
    pretrain: &dyn WindowSource,
    channels: &ChannelSet,
    settings: &MethodSettings,
) -> Result<Fitted, DetectorError> {
    fit_windows(method, &channels.normal_windows(train)?, pretrain, channels, settings)
}

/// Fits `method` on normal sequences (and pre-trains on `pretrain`, for the methods that
/// do). Pre-training windows stream: the LSTM-VAE holds them within its memory budget,
/// the baselines that pre-train hold their preprocessed steps.
pub fn fit_windows(
    method: Method,
    train: &[RawWindow],
    pretrain: &dyn WindowSource,
    channels: &ChannelSet,
    settings: &MethodSettings,
) -> Result<Fitted, DetectorError> {
    let b = &settings.baselines;
    b.check()?;
    Ok(match method {
        Method::LstmVae | Method::LstmVaeFixed => {
            let kind = if method == Method::LstmVae { ThresholdKind::StateBased } else { ThresholdKind::Fixed };
            let detector = LstmVaeDetector::fit_windows(train, pretrain, channels, settings.lstm_vae.clone(), &mut |_| {})?;
            Fitted::LstmVae(Box::new(detector), kind)
        }
        Method::Random => Fitted::Baseline(Box::new(baselines::random::Random::new(b.seed, b.min_alarm_steps, b.random_per_step))),
        Method::NominalBand => Fitted::Baseline(Box::new(baselines::nominal_band::NominalBand::fit(train, channels, b)?)),
        Method::HotellingT2 => Fitted::Baseline(Box::new(baselines::hotelling::HotellingT2::fit(train, channels, b)?)),
        Method::PcaT2Q => Fitted::Baseline(Box::new(baselines::hotelling::PcaT2Q::fit(train, channels, b)?)),
        Method::Osvm => Fitted::Baseline(Box::new(baselines::osvm::Osvm::fit(train, pretrain, channels, b)?)),
        Method::HmmGp => Fitted::Baseline(Box::new(baselines::hmm_gp::HmmGp::fit(train, pretrain, channels, b)?)),
        Method::Ae => Fitted::Baseline(Box::new(baselines::autoencoder::Autoencoder::fit(train, pretrain, channels, b)?)),
        Method::EncDecAd => Fitted::Baseline(Box::new(baselines::encdec_ad::EncDecAd::fit(train, pretrain, channels, b)?)),
    })
}
