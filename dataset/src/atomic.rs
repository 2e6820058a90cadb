//! Writing so that nothing half-written is ever left under the final name: into a
//! temporary sibling first, renamed into place once complete. Shared by the dataset
//! store and every command that writes results.

use crate::error::DatasetError;
use std::fs;
use std::path::{Path, PathBuf};

/// The sibling `NAME.TAG-PID` of `path`, where work in progress is written.
///
/// # Examples
/// ```
/// use feedlab_dataset::atomic::sibling;
/// let s = sibling(std::path::Path::new("out/model"), "partial").unwrap();
/// assert_eq!(s, std::path::PathBuf::from(format!("out/model.partial-{}", std::process::id())));
/// ```
pub fn sibling(path: &Path, tag: &str) -> Result<PathBuf, DatasetError> {
    let name = path.file_name().ok_or_else(|| DatasetError::invalid(path, "the output path has no file or folder name"))?;
    let mut name = name.to_os_string();
    name.push(format!(".{tag}-{}", std::process::id()));
    Ok(path.with_file_name(name))
}

/// Writes a file with `write` (given the temporary path) and renames it to `path`; on
/// failure the temporary file is removed.
pub fn write_with(path: &Path, write: impl FnOnce(&Path) -> Result<(), DatasetError>) -> Result<(), DatasetError> {
    let partial = sibling(path, "partial")?;
    let result = write(&partial).and_then(|()| fs::rename(&partial, path).map_err(DatasetError::io(path)));
    if result.is_err() {
        // Best effort: the name marks it as incomplete either way.
        let _ = fs::remove_file(&partial);
    }
    result
}

/// Writes `bytes` to `path` atomically.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    write_with(path, |partial| fs::write(partial, bytes).map_err(DatasetError::io(partial)))
}

/// Removes a half-written folder unless it was handed over (also when a writer panics).
struct Staging {
    dir: PathBuf,
    keep: bool,
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.keep {
            // Best effort: the folder's name marks it as incomplete either way.
            let _ = fs::remove_dir_all(&self.dir);
        }
    }
}

/// Writes a folder with `fill` (given a fresh temporary sibling) and puts it in place of
/// `dir`, replacing an existing one only once the new one is complete.
pub fn write_dir<E: From<DatasetError>>(dir: &Path, fill: impl FnOnce(&Path) -> Result<(), E>) -> Result<(), E> {
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(DatasetError::io(parent))?;
    }
    let mut staging = Staging { dir: sibling(dir, "partial")?, keep: false };
    if staging.dir.exists() {
        fs::remove_dir_all(&staging.dir).map_err(DatasetError::io(&staging.dir))?;
    }
    fs::create_dir(&staging.dir).map_err(DatasetError::io(&staging.dir))?;
    fill(&staging.dir)?;
    if dir.exists() {
        let old = sibling(dir, "old")?;
        fs::rename(dir, &old).map_err(DatasetError::io(dir))?;
        fs::rename(&staging.dir, dir).map_err(DatasetError::io(dir))?;
        staging.keep = true;
        fs::remove_dir_all(&old).map_err(DatasetError::io(&old))?;
    } else {
        fs::rename(&staging.dir, dir).map_err(DatasetError::io(dir))?;
        staging.keep = true;
    }
    Ok(())
}
