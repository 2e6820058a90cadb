//! Studies: leave-one-person-out comparisons of detectors on a simulated dataset (the
//! paper's Table I) and point-wise comparisons on imported series, their reports, and
//! the regression gate on their results.

pub mod ablation;
pub mod calibration_report;
pub mod code;
pub mod config;
pub(crate) mod cross_fits;
pub mod difficulty_report;
pub mod folds;
pub mod pool;
pub mod report;
pub mod results;
pub mod series_report;
pub mod series_study;
