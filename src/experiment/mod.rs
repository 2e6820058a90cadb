//! Studies: leave-one-person-out comparisons of detectors on a simulated dataset (the
//! paper's Table I), their report, and the regression gate on their results.

pub mod config;
pub mod folds;
pub mod report;
pub mod results;
