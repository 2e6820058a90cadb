//! The feedlab anomaly detectors. They read datasets through `feedlab-dataset` and
//! never link MuJoCo: the LSTM-VAE of Park, Hoshi & Kemp (2018) with its state-based
//! threshold and online scoring, its baselines, and the metrics to compare detectors:
//! per execution (the study's protocol) and per step (imported continuous series).
//!
//! # Example
//!
//! Load a checkpoint that `feedlab train` wrote and run it online, one step at a time,
//! as `feedlab detect` does in a robot's loop:
//!
//! ```no_run
//! use feedlab_detector::lstm_vae::LstmVaeDetector;
//! use feedlab_detector::threshold::ThresholdKind;
//!
//! let detector = LstmVaeDetector::load("out/quick-model".as_ref(), None)?;
//! let mut stream = detector.stream(ThresholdKind::StateBased);
//! let step = vec![0.0; detector.channels().names.len()]; // one value per channel, in order
//! let out = stream.push(&step)?;
//! println!("score {:.2} against threshold {:.2}: alarm {}", out.score, out.threshold, out.alarm);
//! # Ok::<(), feedlab_detector::DetectorError>(())
//! ```

pub mod backend;
pub mod baselines;
pub mod bootstrap;
pub mod calibration;
pub mod channels;
pub mod difficulty;
pub mod drift;
pub mod error;
pub mod evaluation;
pub mod json_f64;
pub mod lstm;
pub mod lstm_vae;
pub mod method;
pub mod metrics;
mod multiversion;
pub mod normalise;
pub mod pointwise;
pub mod preprocess;
pub mod rbf_sum;
pub mod sampling;
pub mod scales;
pub mod scores_file;
pub mod sequence_store;
pub mod series;
pub mod series_pipeline;
pub mod small_data;
pub mod threshold;
mod vector_math;
pub mod window_source;

pub use error::DetectorError;
