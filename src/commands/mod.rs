//! One module per subcommand.

pub mod anomaly_grid;
pub mod generate;
pub mod inspect;
pub mod view;
