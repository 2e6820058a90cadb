//! The feedlab anomaly detectors. They read datasets through `feedlab-dataset` and
//! never link MuJoCo: the LSTM-VAE of Park, Hoshi & Kemp (2018) with its state-based
//! threshold and online scoring, its baselines, and the metrics to compare detectors:
//! per execution (the study's protocol) and per step (imported continuous series).

pub mod backend;
pub mod baselines;
pub mod bootstrap;
pub mod channels;
pub mod difficulty;
pub mod error;
pub mod evaluation;
pub mod json_f64;
mod vector_math;
pub mod lstm;
pub mod lstm_vae;
pub mod method;
mod multiversion;
pub mod metrics;
pub mod normalise;
pub mod pointwise;
pub mod preprocess;
pub mod rbf_sum;
pub mod sampling;
pub mod series;
pub mod small_data;
pub mod scores_file;
pub mod threshold;

pub use error::DetectorError;
