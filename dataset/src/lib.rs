//! The feedlab dataset format, shared by the simulator, importers and every detector
//! command, and free of MuJoCo.
//!
//! A dataset is a folder:
//! - `steps/`: one row per 20 Hz sample: `execution_id`, `participant_id`, `set`,
//!   `time_s`, `phase`, the 17 raw signals, the 4 hand-engineered features (null outside
//!   the feeding window) and the labels `anomalous`, `anomaly_type`, `anomaly_onset_s`,
//!   `anomaly_end_s`;
//! - `executions/`: one row per execution, with its food, utensil, labels and
//!   ground-truth diagnostics;
//! - `manifest.json`: source, seed, versions, channel names and units, counts, and the
//!   SHA-256 of every file of both tables.
//!
//! Each table is a folder of Parquet parts of 32 executions ([`parts`]), so a generation
//! writes as it goes and can be split into shards ([`shards`]);
//! `pandas.read_parquet("DIR/steps")` reads a table as is.
//!
//! Imported data (`feedlab import`: CSV or Parquet files of any channels, labelled per
//! row) is a second kind of dataset folder, described in [`series`]; [`import`] reads
//! the files and [`series_store`] writes and reads the folder.
//!
//! # Example
//!
//! Read a dataset that `feedlab generate` wrote (every part's SHA-256 is checked
//! against the manifest):
//!
//! ```no_run
//! let dataset = feedlab_dataset::store::read("out/quick".as_ref())?;
//! for execution in &dataset.executions {
//!     if let Some(kind) = &execution.label.anomaly_type {
//!         println!("execution {}: {kind} from {:?} s", execution.info.execution_id, execution.label.onset_s);
//!     }
//! }
//! # Ok::<(), feedlab_dataset::DatasetError>(())
//! ```

pub mod atomic;
pub mod channels;
pub mod error;
pub mod external_scores;
pub mod features;
pub mod folds_file;
pub mod import;
pub mod manifest;
pub mod parquet_io;
pub mod parts;
pub mod record;
pub mod selection;
pub mod series;
pub mod series_store;
pub mod shards;
pub mod staging;
pub mod store;

pub use error::DatasetError;
pub use manifest::{Manifest, Source};
pub use record::{Execution, ExecutionInfo, Label, Phase, Sample};
pub use store::Dataset;

/// The message of a caught panic (`&str` or `String` payloads), for turning a panic into
/// an error; shared by every place that catches one (the Parquet decoder, the
/// simulator's workers, a study's jobs).
///
/// # Examples
/// ```
/// let caught = std::panic::catch_unwind(|| panic!("bad {}", 1)).unwrap_err();
/// assert_eq!(feedlab_dataset::panic_message(caught.as_ref()).as_deref(), Some("bad 1"));
/// ```
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> Option<String> {
    payload.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| payload.downcast_ref::<String>().cloned())
}
