//! A feeding dataset's tables in parts: part `p` holds executions `32p .. 32p + 32` as
//! `steps/part-PPPPP.parquet` and `executions/part-PPPPP.parquet`. A part is the unit
//! that is written (so a generation streams, whatever its size), assigned to a shard and
//! resumed; the same executions always give the same part files, whoever writes them.

use crate::error::DatasetError;
use crate::manifest::Counts;
use crate::parquet_io::{self, Columns};
use crate::record::Execution;
use crate::store::hex_digest;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

/// Executions per part (the last part of a dataset may hold fewer).
pub const EXECUTIONS_PER_PART: usize = 32;
/// Folder of the per-sample table's parts.
pub const STEPS_DIR: &str = "steps";
/// Folder of the per-execution table's parts.
pub const EXECUTIONS_DIR: &str = "executions";

/// How many parts `executions` executions make.
///
/// # Examples
/// ```
/// use feedlab_dataset::parts::part_count;
/// assert_eq!((part_count(0), part_count(1), part_count(32), part_count(33)), (0, 1, 1, 2));
/// ```
pub fn part_count(executions: usize) -> usize {
    executions.div_ceil(EXECUTIONS_PER_PART)
}

/// The execution positions part `part` holds, of a dataset of `executions`.
pub fn executions_of(part: usize, executions: usize) -> std::ops::Range<usize> {
    let start = (part * EXECUTIONS_PER_PART).min(executions);
    start..((part + 1) * EXECUTIONS_PER_PART).min(executions)
}

/// The relative paths of part `part`'s two files: (steps, executions).
pub fn files(part: usize) -> (String, String) {
    (format!("{STEPS_DIR}/part-{part:05}.parquet"), format!("{EXECUTIONS_DIR}/part-{part:05}.parquet"))
}

/// A part written to disk: its files' SHA-256 by relative path, and its counts.
#[derive(Debug, Clone, PartialEq)]
pub struct WrittenPart {
    /// Part number.
    pub part: usize,
    /// SHA-256 of its two files, hex, by path relative to the dataset folder.
    pub content_sha256: BTreeMap<String, String>,
    /// What it holds.
    pub counts: Counts,
}

/// Writes part `part` (`executions`, in id order) into the dataset folder `dir`, each file
/// atomically (a killed writer leaves no file under a final name).
pub fn write(dir: &Path, part: usize, executions: &[Execution]) -> Result<WrittenPart, DatasetError> {
    let (steps, table) = files(part);
    let mut content_sha256 = BTreeMap::new();
    for (relative, write) in
        [(steps, parquet_io::write_steps as fn(&Path, &[Execution]) -> Result<(), DatasetError>), (table, parquet_io::write_executions)]
    {
        let path = dir.join(&relative);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent).map_err(DatasetError::io(parent))?;
        }
        crate::atomic::write_with(&path, |partial| write(partial, executions))?;
        content_sha256.insert(relative, crate::store::sha256_hex(&path)?);
    }
    Ok(WrittenPart { part, content_sha256, counts: Counts::of(executions) })
}

/// Reads part `part` of `dir` from its checked bytes (`files`, by absolute path).
pub(crate) fn read(dir: &Path, part: usize, files: &mut BTreeMap<PathBuf, bytes::Bytes>) -> Result<Vec<Execution>, DatasetError> {
    let (steps, table) = files_of(dir, part);
    let steps_columns = Columns::from_bytes(&steps, crate::store::take(files, &steps)?)?;
    let table_columns = Columns::from_bytes(&table, crate::store::take(files, &table)?)?;
    parquet_io::read(&steps_columns, &table_columns)
}

fn files_of(dir: &Path, part: usize) -> (PathBuf, PathBuf) {
    let (steps, table) = files(part);
    (dir.join(steps), dir.join(table))
}

/// Part `part` as it is on disk, if both its files are there and decode into exactly the
/// executions `expected_ids`: a part a killed run finished, which a rerun keeps.
pub fn existing(dir: &Path, part: usize, expected_ids: std::ops::Range<usize>) -> Option<WrittenPart> {
    let (steps, table) = files(part);
    let mut checked = BTreeMap::new();
    let mut content_sha256 = BTreeMap::new();
    for relative in [steps, table] {
        let path = dir.join(&relative);
        let bytes = fs::read(&path).ok()?;
        content_sha256.insert(relative, hex_digest(&bytes));
        checked.insert(path, bytes::Bytes::from(bytes));
    }
    let executions = read(dir, part, &mut checked).ok()?;
    let ids: Vec<usize> = executions.iter().map(|e| e.info.execution_id as usize).collect();
    (ids == expected_ids.collect::<Vec<_>>() && executions.iter().all(|e| !e.samples.is_empty())).then(|| WrittenPart {
        part,
        content_sha256,
        counts: Counts::of(&executions),
    })
}

/// The part numbers whose files `content_sha256` lists, in order, checking that they are
/// exactly `0 .. n` with both tables each.
pub(crate) fn listed(dir: &Path, content_sha256: &BTreeMap<String, String>) -> Result<usize, DatasetError> {
    let parts = content_sha256.len() / 2;
    for part in 0..parts {
        let (steps, table) = files(part);
        if !content_sha256.contains_key(&steps) || !content_sha256.contains_key(&table) {
            return Err(DatasetError::invalid(
                dir.join(crate::store::MANIFEST_FILE),
                format!("content_sha256 does not list parts 0..{parts} of both tables (part {part} is missing)"),
            ));
        }
    }
    if content_sha256.len() != 2 * parts {
        return Err(DatasetError::invalid(
            dir.join(crate::store::MANIFEST_FILE),
            "content_sha256 lists files that are not parts of the two tables",
        ));
    }
    Ok(parts)
}
