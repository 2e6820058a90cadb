//! The LSTM-VAE detector (Park, Hoshi & Kemp 2018): model, data, training, inference,
//! and the checkpoint that holds it all.

pub mod across_people;
pub mod checkpoint;
pub mod config;
pub mod data;
pub mod detector;
mod gaussian;
pub mod gaussian_op;
mod host_step;
pub mod inference;
pub mod model;
pub mod pretrained;
pub mod training;

pub use across_people::AcrossPeople;
pub use config::{CheckedConfig, LstmVaeConfig, ModelConfig, Pretraining, ThresholdConfig, TrainingConfig};
pub use detector::{Calibration, ExecutionScores, FitReport, LstmVaeDetector};
pub use inference::{StreamStep, StreamingDetector};
pub use pretrained::Pretrained;
pub use training::Trained;
