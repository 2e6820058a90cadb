//! Writing so that nothing half-written is ever left under the final name: into a
//! temporary sibling first, renamed into place once complete. Shared by the dataset
//! store and every command that writes results.

use crate::error::DatasetError;
use crate::staging::{self, WriteLock};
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
    // A killed run's half-written copy of this file goes first (silently: the final
    // name was never touched).
    staging::remove_stale_files(path);
    staging::register(&partial);
    let result = write(&partial).and_then(|()| fs::rename(&partial, path).map_err(DatasetError::io(path)));
    if result.is_err() {
        // Best effort: the name marks it as incomplete either way.
        let _ = fs::remove_file(&partial);
    }
    staging::unregister(&partial);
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

impl Staging {
    fn new(dir: PathBuf) -> Staging {
        staging::register(&dir);
        Staging { dir, keep: false }
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.keep {
            // Best effort: the folder's name and marker mark it as incomplete either way.
            let _ = fs::remove_dir_all(&self.dir);
        }
        staging::unregister(&self.dir);
    }
}

/// A kind of folder feedlab writes: `--force` replaces an existing folder only when it is
/// one of these, so a mistyped `--out` never deletes a user's own files.
#[derive(Clone, Copy)]
pub struct Artifact {
    /// What it is, for messages ("a feedlab dataset").
    pub what: &'static str,
    /// Whether the folder at the path is one (reads its marker file).
    pub recognise: fn(&Path) -> bool,
}

/// A few of the entries of `dir`, for a message saying what is there.
fn describe(dir: &Path) -> String {
    let Ok(entries) = fs::read_dir(dir) else { return "it cannot be listed".into() };
    let mut names: Vec<String> = entries.filter_map(Result::ok).map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    let shown: Vec<&str> = names.iter().take(3).map(String::as_str).collect();
    match names.len() {
        n if n > 3 => format!("it holds {} (and {} more)", shown.join(", "), n - 3),
        _ => format!("it holds {}", shown.join(", ")),
    }
}

/// Checks that `dir` may be written: it does not exist, or `force` is given and it is an
/// empty folder or an `artifact` (which is then replaced).
///
/// # Examples
/// ```
/// use feedlab_dataset::atomic::{Artifact, check_target};
/// let dir = tempfile::tempdir().unwrap();
/// std::fs::write(dir.path().join("chapter1.tex"), "thesis").unwrap();
/// let dataset = Artifact { what: "a feedlab dataset", recognise: |d| d.join("manifest.json").is_file() };
/// let err = check_target(dir.path(), true, &dataset).unwrap_err().to_string();
/// assert!(err.contains("not a feedlab dataset") && err.contains("chapter1.tex"), "{err}");
/// ```
pub fn check_target(dir: &Path, force: bool, artifact: &Artifact) -> Result<(), DatasetError> {
    let Ok(meta) = fs::symlink_metadata(dir) else { return Ok(()) };
    if !force {
        return Err(DatasetError::Exists { path: dir.to_path_buf() });
    }
    let found = if !meta.is_dir() {
        "it is a file, not a folder".to_string()
    } else if fs::read_dir(dir).map_err(DatasetError::io(dir))?.next().is_none() || (artifact.recognise)(dir) {
        return Ok(());
    } else {
        describe(dir)
    };
    Err(DatasetError::NotOurs { path: dir.to_path_buf(), what: artifact.what, found })
}

/// Writes a folder with `fill` (given a fresh temporary sibling) and puts it in place of
/// `dir`, replacing an existing one (with `force`, and only an `artifact` of the same
/// kind, see [`check_target`]) once the new one is complete.
///
/// While it writes, it holds the output's [`WriteLock`] (a second run writing the same
/// output is refused) and marks its staging folder with its owner, so a later run
/// removes a crashed run's staging (saying so) and never a live one's.
pub fn write_dir<E: From<DatasetError>>(
    dir: &Path,
    force: bool,
    artifact: &Artifact,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    check_target(dir, force, artifact)?;
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(DatasetError::io(parent))?;
    }
    let _lock = WriteLock::acquire(dir)?;
    for stale in staging::remove_stale(dir) {
        eprintln!("removed {}: the staging folder of a run that is gone", stale.display());
    }
    let mut staging = Staging::new(sibling(dir, "partial")?);
    if staging.dir.exists() {
        fs::remove_dir_all(&staging.dir).map_err(DatasetError::io(&staging.dir))?;
    }
    fs::create_dir(&staging.dir).map_err(DatasetError::io(&staging.dir))?;
    staging::mark(&staging.dir)?;
    fill(&staging.dir)?;
    let marker = staging.dir.join(staging::MARKER);
    fs::remove_file(&marker).map_err(DatasetError::io(&marker))?;
    // Checked again: the folder may have changed while the new one was being written.
    check_target(dir, force, artifact)?;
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
