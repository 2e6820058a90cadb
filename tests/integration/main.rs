//! The end-to-end tests of the `feedlab` binary and the simulator, one test binary with a
//! module per area: linked once instead of once per file (each linked the whole workspace,
//! burn, arrow and Rerun included). Run one area with `cargo test --test integration NAME::`.

mod common;

mod ablation;
mod anomalies;
mod bad_input;
mod contacts;
mod cross_robot;
mod detector;
mod docs;
mod docs_numbers;
mod docs_reference;
mod experiment;
mod fuzz;
mod generate_cli;
mod honesty;
mod import;
mod killed;
mod nominal;
mod paper_scenario;
mod reader_hygiene;
mod realism;
mod recording;
mod robots;
mod scene;
mod series_stream;
mod shards;
mod slurm;
mod web_viewer;
