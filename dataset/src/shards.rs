//! A dataset generated in shards, by separate processes or machines, into one folder:
//!
//! - `generation.json`: what is being generated (the manifest's source, the program's
//!   identity, the execution count, the shard count N). The first shard to start writes
//!   it; every later one checks that it is the same generation, so shards of another
//!   seed, scenario text, program or N are refused before they write anything.
//! - `steps/`, `executions/`: the parts ([`crate::parts`]); shard K of N writes parts
//!   the K-th of N contiguous runs of parts (contiguous, so a planning robot's sessions,
//!   whose executions carry on from each other, cross a shard's edge only once: the
//!   simulator re-simulates, unrecorded, the executions before that edge a session needs).
//! - `shards/K-of-N.json`: shard K's record, written last: its parts and their SHA-256.
//! - `manifest.json`: written by [`merge`] once all N records are there, the same
//!   bytes as a dataset generated in one process, since it is made from the same parts.

use crate::atomic;
use crate::error::DatasetError;
use crate::manifest::{Counts, FORMAT_VERSION, Manifest, Source};
use crate::parts::{self, EXECUTIONS_PER_PART, WrittenPart};
use crate::store::{MANIFEST_FILE, hex_digest};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

/// The generation's description in a dataset folder under construction.
pub const GENERATION_FILE: &str = "generation.json";
/// The folder of the shards' records.
pub const SHARDS_DIR: &str = "shards";

/// Shard `index` of `count`: `--shard K/N`, K counted from 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// Parses `K/N`.
    ///
    /// # Examples
    /// ```
    /// use feedlab_dataset::shards::Shard;
    /// assert_eq!("2/4".parse::<Shard>(), Ok(Shard { index: 2, count: 4 }));
    /// assert!("4/4".parse::<Shard>().unwrap_err().contains("0 to 3"));
    /// assert!("0/0".parse::<Shard>().is_err() && "1".parse::<Shard>().is_err());
    /// ```
    fn from_str(text: &str) -> Result<Shard, String> {
        let (k, n) = text.split_once('/').ok_or_else(|| format!("`{text}` is not K/N (e.g. 0/4: the first of 4 shards)"))?;
        let number = |s: &str, what: &str| s.trim().parse::<usize>().map_err(|_| format!("`{text}`: {what} `{s}` is not a whole number"));
        let (index, count) = (number(k, "K")?, number(n, "N")?);
        if count == 0 {
            return Err(format!("`{text}`: N must be at least 1"));
        }
        if index >= count {
            return Err(format!("`{text}`: K counts from 0, so with N = {count} it is 0 to {}", count - 1));
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// All N shards of `count`.
    pub fn all(count: usize) -> impl Iterator<Item = Shard> {
        (0..count).map(move |index| Shard { index, count })
    }

    /// The parts this shard writes, of a dataset of `parts` parts.
    ///
    /// # Examples
    /// ```
    /// use feedlab_dataset::shards::Shard;
    /// assert_eq!(Shard { index: 1, count: 3 }.parts(8), vec![2, 3, 4]);
    /// ```
    pub fn parts(&self, parts: usize) -> Vec<usize> {
        (self.index * parts / self.count..(self.index + 1) * parts / self.count).collect()
    }

    /// Whether this shard takes the item at `position` of a list (round robin; used for a
    /// study's folds).
    pub fn takes(&self, position: usize) -> bool {
        position % self.count == self.index
    }

    fn record_name(&self) -> String {
        format!("{}-of-{}.json", self.index, self.count)
    }

    /// Where this shard's record is in `dir`.
    pub fn record_path(&self, dir: &Path) -> PathBuf {
        dir.join(SHARDS_DIR).join(self.record_name())
    }

    /// The path this shard's writers lock (so two runs of one shard cannot both write it).
    pub fn lock_path(&self, dir: &Path) -> PathBuf {
        dir.join(SHARDS_DIR).join(format!("{}-of-{}", self.index, self.count))
    }
}

/// What is being generated into a folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Generation {
    /// Layout version of the dataset being made.
    pub format_version: u32,
    /// Where the data comes from (becomes the manifest's).
    pub source: Source,
    /// The generating program's identity (the executable's SHA-256): shards of another
    /// build could differ in content, so they are refused.
    pub program: String,
    /// Executions in the whole dataset.
    pub executions: usize,
    /// Executions per part.
    pub executions_per_part: usize,
    /// N, the number of shards.
    pub shards: usize,
}

impl Generation {
    /// The generation of `executions` executions from `source` by `program` in `shards` shards.
    pub fn new(source: Source, program: String, executions: usize, shards: usize) -> Generation {
        Generation { format_version: FORMAT_VERSION, source, program, executions, executions_per_part: EXECUTIONS_PER_PART, shards }
    }

    /// The number of parts.
    pub fn parts(&self) -> usize {
        parts::part_count(self.executions)
    }

    /// The generation recorded in `dir`, if any.
    pub fn read(dir: &Path) -> Result<Option<Generation>, DatasetError> {
        let path = dir.join(GENERATION_FILE);
        let text = match fs::read_to_string(&path) {
            Ok(text) => text,
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(error) => return Err(DatasetError::Io { path, error }),
        };
        serde_json::from_str(&text).map(Some).map_err(|error| DatasetError::Manifest { path, error })
    }

    fn to_json(&self) -> Result<String, DatasetError> {
        serde_json::to_string_pretty(self).map(|j| j + "\n").map_err(|error| DatasetError::Manifest { path: GENERATION_FILE.into(), error })
    }

    fn sha256(&self) -> Result<String, DatasetError> {
        Ok(hex_digest(self.to_json()?.as_bytes()))
    }

    /// Records this generation in `dir`, or checks that the one recorded there is the same
    /// (`who` names the writer in the message: "shard 1/4").
    pub fn claim(&self, dir: &Path, who: &str) -> Result<(), DatasetError> {
        let path = dir.join(GENERATION_FILE);
        // A shard killed between writing its private copy and removing it (before or
        // after linking it) left that copy: it goes whether or not the record exists.
        crate::staging::remove_stale_files(&path);
        if !path.exists() {
            // Written to a private file, then linked under the final name: linking fails if
            // another shard got there first, and then its claim is the one checked.
            let partial = atomic::sibling(&path, "partial")?;
            fs::write(&partial, self.to_json()?).map_err(DatasetError::io(&partial))?;
            let linked = fs::hard_link(&partial, &path);
            let _ = fs::remove_file(&partial);
            match linked {
                Ok(()) => return Ok(()),
                Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(error) => return Err(DatasetError::Io { path, error }),
            }
        }
        let theirs = Generation::read(dir)?.ok_or_else(|| DatasetError::invalid(&path, "vanished while being read"))?;
        match self.difference(&theirs) {
            None => Ok(()),
            Some(what) => Err(DatasetError::invalid(
                &path,
                format!(
                    "{} is being generated with {what}, so {who} does not belong to it; nothing was written (use another --out)",
                    dir.display()
                ),
            )),
        }
    }

    /// How `theirs` differs from this generation, in words, if it does.
    fn difference(&self, theirs: &Generation) -> Option<String> {
        let (a, b) = (&self.source, &theirs.source);
        let differs =
            |what: &str, mine: &dyn std::fmt::Display, other: &dyn std::fmt::Display| Some(format!("{what} {other} (this run: {mine})"));
        if theirs.format_version != self.format_version {
            return differs("format version", &self.format_version, &theirs.format_version);
        }
        if a.scenario_toml != b.scenario_toml {
            return Some(format!("another scenario text (`{}`, this run: `{}`)", b.scenario, a.scenario));
        }
        if a.seed != b.seed {
            return differs("seed", &a.seed, &b.seed);
        }
        if theirs.program != self.program || a.generator != b.generator || a.mujoco_version != b.mujoco_version {
            return Some(format!(
                "another build of feedlab ({} with MuJoCo {}, program {}; this run: program {})",
                b.generator,
                b.mujoco_version,
                short(&theirs.program),
                short(&self.program)
            ));
        }
        if theirs.shards != self.shards {
            return differs("N =", &self.shards, &theirs.shards);
        }
        if (theirs.executions, theirs.executions_per_part) != (self.executions, self.executions_per_part) {
            return differs("executions", &self.executions, &theirs.executions);
        }
        None
    }
}

/// The first 12 characters (a hand-edited generation.json may hold any text).
fn short(sha: &str) -> String {
    sha.chars().take(12).collect()
}

/// A shard's record: which parts it wrote, with their hashes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardRecord {
    /// Which shard.
    pub shard: Shard,
    /// SHA-256 of the generation it belongs to.
    pub generation_sha256: String,
    /// Its parts.
    pub parts: Vec<usize>,
    /// SHA-256 of its parts' files, by path relative to the dataset folder.
    pub content_sha256: BTreeMap<String, String>,
    /// What its parts hold.
    pub counts: Counts,
}

impl ShardRecord {
    /// Writes the record of `shard`, whose parts are `written`, into `dir` (atomically:
    /// it is the mark that the shard is complete).
    pub fn write(dir: &Path, shard: Shard, generation: &Generation, written: &[WrittenPart]) -> Result<ShardRecord, DatasetError> {
        let mut counts = Counts::default();
        let mut content_sha256 = BTreeMap::new();
        for part in written {
            counts.add(&part.counts);
            content_sha256.extend(part.content_sha256.clone());
        }
        let record = ShardRecord {
            shard,
            generation_sha256: generation.sha256()?,
            parts: written.iter().map(|p| p.part).collect(),
            content_sha256,
            counts,
        };
        let path = shard.record_path(dir);
        let json = serde_json::to_string_pretty(&record).map_err(|error| DatasetError::Manifest { path: path.clone(), error })?;
        fs::create_dir_all(dir.join(SHARDS_DIR)).map_err(DatasetError::io(dir.join(SHARDS_DIR)))?;
        atomic::write_file(&path, (json + "\n").as_bytes())?;
        Ok(record)
    }

    /// The record of `shard` in `dir`, checked against `generation`; `None` if the shard
    /// has not finished.
    pub fn read(dir: &Path, shard: Shard, generation: &Generation) -> Result<Option<ShardRecord>, DatasetError> {
        let path = shard.record_path(dir);
        let text = match fs::read_to_string(&path) {
            Ok(text) => text,
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(error) => return Err(DatasetError::Io { path, error }),
        };
        let record: ShardRecord = serde_json::from_str(&text).map_err(|error| DatasetError::Manifest { path: path.clone(), error })?;
        if record.shard != shard || record.generation_sha256 != generation.sha256()? {
            return Err(DatasetError::invalid(
                &path,
                format!("the record of shard {shard} is from another generation than {GENERATION_FILE}: rerun shard {shard}"),
            ));
        }
        if record.parts != shard.parts(generation.parts()) {
            return Err(DatasetError::invalid(
                &path,
                format!("shard {shard} lists parts {:?}, not its own {:?}", record.parts, shard.parts(generation.parts())),
            ));
        }
        Ok(Some(record))
    }
}

/// Completes the dataset being generated in `dir`: checks that all N shards' records are
/// there, of this generation, and that every part is as its record says, then writes
/// `manifest.json`. Changes nothing else, so an interrupted merge is simply rerun; a
/// dataset that is already complete is checked and returned.
pub fn merge(dir: &Path) -> Result<Manifest, DatasetError> {
    let generation = Generation::read(dir)?.ok_or_else(|| {
        DatasetError::invalid(
            dir,
            format!("no {GENERATION_FILE}: not a dataset generated in shards (`feedlab generate --shard K/N --out {}`)", dir.display()),
        )
    })?;
    let _lock = crate::staging::WriteLock::acquire(&dir.join(MANIFEST_FILE))?;
    let mut records = Vec::new();
    let mut missing = Vec::new();
    for shard in Shard::all(generation.shards) {
        match ShardRecord::read(dir, shard, &generation)? {
            Some(record) => records.push(record),
            None => missing.push(shard.to_string()),
        }
    }
    if !missing.is_empty() {
        return Err(DatasetError::invalid(
            dir,
            format!(
                "{} of {} shards are not finished (shard {}): run them (a killed or failed one is simply rerun), then merge again; nothing was changed",
                missing.len(),
                generation.shards,
                missing.join(", ")
            ),
        ));
    }
    let mut counts = Counts::default();
    let mut content_sha256 = BTreeMap::new();
    for record in &records {
        for (file, expected) in &record.content_sha256 {
            let path = dir.join(file);
            let bytes = fs::read(&path).map_err(DatasetError::io(&path))?;
            if &hex_digest(&bytes) != expected {
                return Err(DatasetError::invalid(
                    &path,
                    format!(
                        "differs from the record of shard {} (half-written or changed since): rerun shard {}",
                        record.shard, record.shard
                    ),
                ));
            }
        }
        counts.add(&record.counts);
        content_sha256.extend(record.content_sha256.clone());
    }
    if counts.executions != generation.executions {
        return Err(DatasetError::invalid(
            dir,
            format!("the shards hold {} executions, the generation {}", counts.executions, generation.executions),
        ));
    }
    let mut manifest = Manifest::of_counts(generation.source, counts);
    manifest.content_sha256 = content_sha256;
    let path = dir.join(MANIFEST_FILE);
    let json = serde_json::to_string_pretty(&manifest).map_err(|error| DatasetError::Manifest { path: path.clone(), error })?;
    atomic::write_file(&path, (json + "\n").as_bytes())?;
    Ok(manifest)
}

/// Why `dir`, which has no manifest, is not readable yet, if it is a generation in progress.
pub(crate) fn incomplete(dir: &Path) -> Option<String> {
    let generation = Generation::read(dir).ok()??;
    let finished = Shard::all(generation.shards).filter(|s| s.record_path(dir).is_file()).count();
    Some(format!(
        "{} is a dataset still being generated: {finished} of its {} shards are finished and it has not been merged (run the missing shards, then `feedlab merge {}`)",
        dir.display(),
        generation.shards,
        dir.display()
    ))
}

/// Whether `dir` is a feeding dataset, complete or being generated in shards.
pub(crate) fn is_generation(dir: &Path) -> bool {
    matches!(Generation::read(dir), Ok(Some(_)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifest::Source;

    fn generation() -> Generation {
        let source = Source {
            scenario: "s".into(),
            scenario_toml: "name = \"s\"\n".into(),
            seed: 1,
            scenario_path: "s.toml".into(),
            generator: "test".into(),
            mujoco_version: "3".into(),
        };
        Generation::new(source, "program".into(), 10, 2)
    }

    #[test]
    fn a_claim_removes_the_private_copy_a_killed_shard_left_beside_the_record_it_linked() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        generation().claim(dir, "shard 0/2").unwrap();
        // Killed after linking its record, before removing its private copy.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let gone = child.id();
        child.wait().unwrap();
        let left = dir.join(format!("{GENERATION_FILE}.partial-{gone}"));
        fs::copy(dir.join(GENERATION_FILE), &left).unwrap();
        generation().claim(dir, "shard 1/2").unwrap();
        assert!(!left.exists(), "the dead shard's private copy stayed");
        assert_eq!(Generation::read(dir).unwrap(), Some(generation()));
    }
}
