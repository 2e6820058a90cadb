//! Errors of reading and writing datasets.

use std::path::PathBuf;

/// What went wrong with a dataset, and where.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error (shown in the message, so not a `source`).
        error: std::io::Error,
    },
    /// A Parquet file could not be decoded (truncated or not Parquet).
    #[error("{path}: not a readable Parquet file ({error})")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The underlying error (shown in the message, so not a `source`).
        error: parquet::errors::ParquetError,
    },
    /// Building or reading Arrow arrays failed.
    #[error("{path}: {error}")]
    Arrow {
        /// The file.
        path: PathBuf,
        /// The underlying error (shown in the message, so not a `source`).
        error: arrow_schema::ArrowError,
    },
    /// The manifest is missing fields or is not JSON.
    #[error("{path}: malformed manifest ({error})")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// The underlying error (shown in the message, so not a `source`).
        error: serde_json::Error,
    },
    /// A column is missing or has the wrong type.
    #[error("{path}: column `{column}`: {problem}")]
    Column {
        /// The file.
        path: PathBuf,
        /// The column name.
        column: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The data contradicts itself or the manifest.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A value of an imported file is missing or malformed.
    #[error("{path}: {location}, column `{column}`: {problem}")]
    Cell {
        /// The file.
        path: PathBuf,
        /// Where in it: `line 7` (CSV) or `row 7` (Parquet).
        location: String,
        /// The column name.
        column: String,
        /// What is wrong.
        problem: String,
    },
    /// Import options that cannot work together or with the files.
    #[error("{0}")]
    Options(String),
    /// The output folder exists and replacing it was not asked for.
    #[error("{path} already exists (pass --force to replace it)")]
    Exists {
        /// The folder.
        path: PathBuf,
    },
    /// Another run is writing the same output.
    #[error("another feedlab run is writing {path} right now; wait for it or choose another --out")]
    Busy {
        /// The output.
        path: PathBuf,
    },
    /// `--force` was given for a folder that feedlab did not write.
    #[error("{path} is not {what}, so --force will not replace it ({found}); choose another --out or remove it yourself")]
    NotOurs {
        /// The folder.
        path: PathBuf,
        /// What would have replaced it.
        what: &'static str,
        /// What is there.
        found: String,
    },
}

impl DatasetError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> DatasetError {
        let path = path.into();
        move |error| DatasetError::Io { path, error }
    }

    pub(crate) fn invalid(path: impl Into<PathBuf>, problem: impl Into<String>) -> DatasetError {
        DatasetError::Invalid { path: path.into(), problem: problem.into() }
    }
}
