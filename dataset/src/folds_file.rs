//! The folds file `feedlab folds` writes for external detectors: which executions (or
//! imported series) each fold of a study trains on, pre-trains on and tests, one row per
//! (fold, execution). The data stays in the dataset's own Parquet tables.
//!
//! Columns: `fold` (from 0), `held_out_participant` (the participant a feeding fold
//! tests; null in a point-wise study), `role` (`train`, `pretrain` or `test`),
//! `execution_id` (or the series id), `participant_id` (null for series), `calibrates`
//! (null for a fold of the study; for a *cross-fit* fold, the study fold whose c its
//! test scores choose). A fold's `train` and `pretrain` rows are exactly the normal
//! executions feedlab's own methods fit on, so an external detector needs no labels at
//! all.
//!
//! A feeding study's folds come first (0 to P − 1, one per participant); then, for each
//! in turn, one cross-fit fold per group of its training people: it trains on the
//! fold's training people outside the group and tests the group's normal executions.
//! An external detector treats every fold alike (fit on `train`, score `test`); feedlab
//! pools a study fold's cross-fit scores to choose that fold's c, as it does for its own
//! methods, so the held-out participant is in none of them.

use crate::error::DatasetError;
use crate::parquet_io::write_columns;
use arrow_array::{ArrayRef, StringArray, UInt32Array};
use arrow_schema::{DataType, Field};
use std::path::Path;
use std::sync::Arc;

/// What a fold does with an execution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    /// Fitted on (normal executions of the other participants).
    Train,
    /// Pre-trained on (normal executions of the pre-training set, without the held-out
    /// participant).
    Pretrain,
    /// Scored (every execution of the held-out participant).
    Test,
}

impl Role {
    /// The name in the `role` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Train => "train",
            Role::Pretrain => "pretrain",
            Role::Test => "test",
        }
    }
}

/// One row of the folds file.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct FoldRow {
    /// The fold, from 0.
    pub fold: u32,
    /// The participant the fold holds out (`None` in a point-wise study).
    pub held_out_participant: Option<u32>,
    /// What the fold does with the execution.
    pub role: Role,
    /// The execution (or series) id.
    pub execution_id: u32,
    /// Its participant (`None` for imported series).
    pub participant_id: Option<u32>,
    /// For a cross-fit fold, the study fold whose c it chooses (`None` for a study fold).
    pub calibrates: Option<u32>,
}

/// Writes `rows` to `path` atomically.
pub fn write(path: &Path, rows: &[FoldRow]) -> Result<(), DatasetError> {
    let u32s = |f: fn(&FoldRow) -> u32| -> ArrayRef { Arc::new(UInt32Array::from(rows.iter().map(f).collect::<Vec<u32>>())) };
    let opt_u32s =
        |f: fn(&FoldRow) -> Option<u32>| -> ArrayRef { Arc::new(UInt32Array::from(rows.iter().map(f).collect::<Vec<Option<u32>>>())) };
    let columns = vec![
        (Field::new("fold", DataType::UInt32, false), u32s(|r| r.fold)),
        (Field::new("held_out_participant", DataType::UInt32, true), opt_u32s(|r| r.held_out_participant)),
        (
            Field::new("role", DataType::Utf8, false),
            Arc::new(StringArray::from(rows.iter().map(|r| r.role.as_str()).collect::<Vec<&str>>())) as ArrayRef,
        ),
        (Field::new("execution_id", DataType::UInt32, false), u32s(|r| r.execution_id)),
        (Field::new("participant_id", DataType::UInt32, true), opt_u32s(|r| r.participant_id)),
        (Field::new("calibrates", DataType::UInt32, true), opt_u32s(|r| r.calibrates)),
    ];
    write_columns(path, columns)
}
