//! One module per subcommand.

pub mod anomaly_grid;
pub mod detect;
pub mod generate;
pub mod inspect;
pub mod score;
pub mod train;
pub mod view;
