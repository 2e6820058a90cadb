//! One module per subcommand.

pub mod anomaly_grid;
pub mod detect;
pub mod evaluate;
pub mod experiment;
pub mod folds;
pub mod generate;
pub mod generate_parts;
pub mod import;
pub mod inspect;
pub mod inspect_series;
pub mod merge;
pub mod regress;
pub mod report;
pub mod score;
pub mod score_plot;
pub mod score_series;
pub mod train;
pub mod view;
