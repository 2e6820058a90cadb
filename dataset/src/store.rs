//! Writing a dataset folder atomically and reading it back with its checks.

use crate::atomic::{Artifact, write_dir};
use crate::channels::{FEATURES, SIGNALS};
use crate::error::DatasetError;
use crate::manifest::{Counts, FORMAT_VERSION, Manifest};
use crate::record::Execution;
use bytes::Bytes;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

/// File name of an imported series dataset's table.
pub const STEPS_FILE: &str = "steps.parquet";
/// File name of the manifest.
pub const MANIFEST_FILE: &str = "manifest.json";

/// A dataset read back from disk.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The folder it was read from.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    /// Its executions, in id order.
    pub executions: Vec<Execution>,
}

pub(crate) fn sha256_hex(path: &Path) -> Result<String, DatasetError> {
    let bytes = fs::read(path).map_err(DatasetError::io(path))?;
    Ok(hex_digest(&bytes))
}

/// SHA-256 of `bytes`, hex.
pub(crate) fn hex_digest(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Reads every file of `dir` that `hashes` lists and checks its SHA-256; returns the
/// checked bytes by path, so the tables are decoded from what was checked, read once.
pub(crate) fn read_verified(dir: &Path, hashes: &BTreeMap<String, String>) -> Result<BTreeMap<PathBuf, Bytes>, DatasetError> {
    let mut files = BTreeMap::new();
    for (file, expected) in hashes {
        let path = dir.join(file);
        let bytes = fs::read(&path).map_err(DatasetError::io(&path))?;
        if &hex_digest(&bytes) != expected {
            return Err(DatasetError::invalid(&path, "content hash differs from manifest.json: the file is truncated or was changed"));
        }
        files.insert(path, Bytes::from(bytes));
    }
    Ok(files)
}

/// The checked bytes of `path`, or (a file the manifest has no hash for) its bytes now.
pub(crate) fn take(files: &mut BTreeMap<PathBuf, Bytes>, path: &Path) -> Result<Bytes, DatasetError> {
    match files.remove(path) {
        Some(bytes) => Ok(bytes),
        None => Ok(Bytes::from(fs::read(path).map_err(DatasetError::io(path))?)),
    }
}

/// A dataset of simulated feeding executions: what `generate --force` may replace.
pub const FEEDING_DATASET: Artifact = Artifact {
    what: "a feedlab dataset of simulated executions",
    recognise: |dir| matches!(kind(dir), Ok(Kind::Feeding)) || crate::shards::is_generation(dir),
};

/// An imported series dataset: what `import --force` may replace.
pub const SERIES_DATASET: Artifact =
    Artifact { what: "an imported feedlab series dataset", recognise: |dir| matches!(kind(dir), Ok(Kind::Series)) };

/// Writes `executions` as a dataset folder at `dir`, in parts ([`crate::parts`]).
///
/// Everything is written to a hidden sibling folder first and renamed into place at
/// the end, so an interrupted run never leaves a folder that looks complete. An
/// existing `dir` is an error unless `replace` is set.
pub fn write(dir: &Path, manifest: Manifest, executions: &[Execution], replace: bool) -> Result<Manifest, DatasetError> {
    let mut manifest = manifest;
    write_dir(dir, replace, &FEEDING_DATASET, |staging: &Path| -> Result<(), DatasetError> {
        for (part, chunk) in executions.chunks(crate::parts::EXECUTIONS_PER_PART).enumerate() {
            manifest.content_sha256.extend(crate::parts::write(staging, part, chunk)?.content_sha256);
        }
        write_manifest(staging, &manifest)
    })?;
    Ok(manifest)
}

/// Writes `manifest` as `manifest.json` into `dir` (a staging folder).
pub(crate) fn write_manifest(dir: &Path, manifest: &impl serde::Serialize) -> Result<(), DatasetError> {
    let path = dir.join(MANIFEST_FILE);
    let json = serde_json::to_string_pretty(manifest).map_err(|error| DatasetError::Manifest { path: path.clone(), error })?;
    fs::write(&path, json + "\n").map_err(DatasetError::io(&path))
}

/// What a dataset folder holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Simulated feeding executions (17 signals, 4 features, phases).
    Feeding,
    /// Imported labelled time series of any channels.
    Series,
}

fn kind_of(path: &Path, text: &str) -> Result<Kind, DatasetError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|error| DatasetError::Manifest { path: path.to_path_buf(), error })?;
    match value.get("kind").and_then(|k| k.as_str()) {
        None | Some("feeding") => Ok(Kind::Feeding),
        Some(crate::series::SERIES_KIND) => Ok(Kind::Series),
        Some(other) => Err(DatasetError::invalid(path, format!("unknown dataset kind `{other}`"))),
    }
}

/// Tells a feeding dataset from an imported series dataset by its manifest.
pub fn kind(dir: &Path) -> Result<Kind, DatasetError> {
    let path = dir.join(MANIFEST_FILE);
    kind_of(&path, &manifest_text(dir)?)
}

/// The text of `dir`'s manifest; a generation in shards that was not merged yet says so.
fn manifest_text(dir: &Path) -> Result<String, DatasetError> {
    let path = dir.join(MANIFEST_FILE);
    if !path.exists()
        && let Some(why) = crate::shards::incomplete(dir)
    {
        return Err(DatasetError::invalid(dir, why));
    }
    fs::read_to_string(&path).map_err(DatasetError::io(&path))
}

/// Reads the manifest of the dataset at `dir`, checking its version and channels.
pub fn read_manifest(dir: &Path) -> Result<Manifest, DatasetError> {
    let path = dir.join(MANIFEST_FILE);
    let text = manifest_text(dir)?;
    if kind_of(&path, &text)? == Kind::Series {
        return Err(DatasetError::invalid(
            &path,
            "an imported series dataset, not simulated feeding executions (this command reads feeding datasets)",
        ));
    }
    let manifest: Manifest = serde_json::from_str(&text).map_err(|error| DatasetError::Manifest { path: path.clone(), error })?;
    if manifest.format_version != FORMAT_VERSION {
        return Err(DatasetError::invalid(
            &path,
            format!(
                "format version {} (this build reads {FORMAT_VERSION}, whose tables are folders of parts): regenerate it (`feedlab generate --scenario ... --out {} --force`)",
                manifest.format_version,
                dir.display()
            ),
        ));
    }
    let names = |specs: &[crate::manifest::ChannelSpec]| specs.iter().map(|c| c.name.clone()).collect::<Vec<_>>();
    let expected = |chs: &[crate::channels::Channel]| chs.iter().map(|c| c.name.to_string()).collect::<Vec<_>>();
    if names(&manifest.signals) != expected(&SIGNALS) || names(&manifest.features) != expected(&FEATURES) {
        return Err(DatasetError::invalid(
            &path,
            format!(
                "channels do not match the 17 signals and 4 features this build knows ({} signals, {} features listed)",
                manifest.signals.len(),
                manifest.features.len()
            ),
        ));
    }
    Ok(manifest)
}

/// Reads the dataset at `dir` whole: manifest, content hashes, every part of both
/// tables, counts. Holds every execution: a command that can take them part by part
/// reads through [`Reader`] instead, in memory that does not grow with the dataset.
pub fn read(dir: &Path) -> Result<Dataset, DatasetError> {
    let reader = Reader::open(dir)?;
    let mut executions = Vec::with_capacity(reader.manifest.counts.executions);
    for part in reader.parts() {
        executions.extend(part?);
    }
    let Reader { dir, manifest, .. } = reader;
    Ok(Dataset { dir, manifest, executions })
}

/// A feeding dataset opened to be read part by part ([`crate::parts`]): the manifest is
/// checked when it is opened, each part's two files against their SHA-256 when that
/// part is read, and the counts of all parts against the manifest after the last one.
///
/// # Examples
/// ```no_run
/// let reader = feedlab_dataset::store::Reader::open("out/quick".as_ref())?;
/// let mut normal = 0;
/// for part in reader.parts() {
///     normal += part?.iter().filter(|e| !e.label.is_anomalous()).count();
/// }
/// println!("{normal} of {} executions are normal", reader.manifest.counts.executions);
/// # Ok::<(), feedlab_dataset::DatasetError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Reader {
    /// The folder.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
    parts: usize,
}

impl Reader {
    /// Opens the dataset at `dir`: reads and checks its manifest and the list of parts.
    pub fn open(dir: &Path) -> Result<Reader, DatasetError> {
        let manifest = read_manifest(dir)?;
        let parts = crate::parts::listed(dir, &manifest.content_sha256)?;
        Ok(Reader { dir: dir.to_path_buf(), manifest, parts })
    }

    /// Number of parts.
    pub fn part_count(&self) -> usize {
        self.parts
    }

    /// Part `part`'s executions, in id order, from files checked against the manifest.
    pub fn part(&self, part: usize) -> Result<Vec<Execution>, DatasetError> {
        let (steps, table) = crate::parts::files(part);
        let hashes: BTreeMap<String, String> =
            [steps, table].into_iter().filter_map(|f| self.manifest.content_sha256.get(&f).map(|h| (f, h.clone()))).collect();
        let mut files = read_verified(&self.dir, &hashes)?;
        crate::parts::read(&self.dir, part, &mut files)
    }

    /// Every part in order; after the last, an error if the parts' counts differ from
    /// the manifest's.
    pub fn parts(&self) -> Parts<'_> {
        Parts { reader: self, next: 0, counts: Counts::default(), checked: false }
    }

    /// The executions `keep` accepts, in id order, reading one part at a time: only they
    /// are held.
    pub fn select(&self, mut keep: impl FnMut(&Execution) -> bool) -> Result<Vec<Execution>, DatasetError> {
        let mut chosen = Vec::new();
        for part in self.parts() {
            chosen.extend(part?.into_iter().filter(|e| keep(e)));
        }
        Ok(chosen)
    }
}

/// The parts of a [`Reader`]'s dataset, one `Vec` of executions each.
#[derive(Debug)]
pub struct Parts<'a> {
    reader: &'a Reader,
    next: usize,
    counts: Counts,
    checked: bool,
}

impl Iterator for Parts<'_> {
    type Item = Result<Vec<Execution>, DatasetError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next < self.reader.parts {
            let part = self.reader.part(self.next);
            self.next += 1;
            match &part {
                Ok(executions) => self.counts.add(&Counts::of(executions)),
                // An error ends the parts: nothing after it is counted or checked.
                Err(_) => (self.next, self.checked) = (self.reader.parts, true),
            }
            return Some(part);
        }
        if self.checked {
            return None;
        }
        self.checked = true;
        (self.counts != self.reader.manifest.counts)
            .then(|| Err(DatasetError::invalid(&self.reader.dir, "the tables' counts differ from manifest.json")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels::N_SIGNALS;
    use crate::manifest::Source;
    use crate::record::{ExecutionInfo, Label, Phase, Sample};

    fn execution(id: u32, value: f64) -> Execution {
        let samples = (0..6)
            .map(|i| Sample {
                time_s: i as f64 * 0.05,
                phase: if i < 2 { Phase::Pause } else { Phase::Approach },
                signals: [value + i as f64; N_SIGNALS],
                features: (i >= 2).then_some([1.0, 2.0, 3.0, 4.0]),
            })
            .collect();
        Execution {
            info: ExecutionInfo {
                execution_id: id,
                participant_id: id % 2,
                set: "train".into(),
                food: "yogurt".into(),
                utensil: "silicone_spoon".into(),
                min_tip_mouth_distance_m: 0.004,
                max_contact_force_n: 2.0,
                lip_contact: true,
                max_ik_residual_m: 1e-4,
                mujoco_warnings: 0,
                behaviour: Default::default(),
            },
            label: if id == 1 {
                Label {
                    anomaly_type: Some("system_freeze".into()),
                    onset_s: Some(0.1),
                    end_s: Some(0.2),
                    params: [("duration_s".to_string(), 0.1)].into(),
                }
            } else {
                Label::default()
            },
            samples,
        }
    }

    fn source() -> Source {
        Source {
            scenario: "test".into(),
            scenario_toml: String::new(),
            seed: 1,
            scenario_path: "test.toml".into(),
            generator: "test".into(),
            mujoco_version: "3.17.0".into(),
        }
    }

    #[test]
    fn a_dataset_reads_back_as_written() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("d");
        let executions = vec![execution(0, 0.5), execution(1, -2.0)];
        write(&dir, Manifest::new(source(), &executions), &executions, false).expect("written");
        let back = read(&dir).expect("read back");
        assert_eq!(back.executions, executions);
        assert_eq!(back.manifest.counts.anomalous, 1);
        let names: Vec<_> = fs::read_dir(tmp.path()).expect("list").map(|e| e.expect("entry").file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("d")], "no staging folder is left behind");
    }

    #[test]
    fn a_nan_signal_is_reported_with_its_column_and_row() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("d");
        let mut executions = vec![execution(0, 0.5)];
        executions[0].samples[3].signals[5] = f64::NAN;
        write(&dir, Manifest::new(source(), &executions), &executions, false).expect("written");
        let message = read(&dir).expect_err("NaN rejected").to_string();
        assert!(message.contains("torque_j2_nm") && message.contains("row 3"), "{message}");
    }

    #[test]
    fn replacing_needs_permission_and_keeps_the_old_data_until_done() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("d");
        let first = vec![execution(0, 0.5)];
        write(&dir, Manifest::new(source(), &first), &first, false).expect("written");
        let second = vec![execution(0, 9.0)];
        assert!(matches!(write(&dir, Manifest::new(source(), &second), &second, false), Err(DatasetError::Exists { .. })));
        assert_eq!(read(&dir).expect("old data intact").executions, first);
        write(&dir, Manifest::new(source(), &second), &second, true).expect("replaced");
        assert_eq!(read(&dir).expect("new data").executions, second);
    }

    /// Enough executions for three parts, with people 0, 1, 2 in turn.
    fn three_parts() -> Vec<Execution> {
        (0..70)
            .map(|id| {
                let mut e = execution(id, id as f64);
                e.info.participant_id = id % 3;
                e
            })
            .collect()
    }

    /// `executions` written as a dataset (with `manifest`) in a temporary folder.
    fn written(executions: &[Execution], manifest: Manifest) -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path().join("d");
        write(&dir, manifest, executions, false).expect("written");
        (tmp, dir)
    }

    #[test]
    fn a_reader_gives_the_parts_in_order_and_checks_each_part_and_the_counts() {
        let executions = three_parts();
        let (_tmp, dir) = written(&executions, Manifest::new(source(), &executions));
        let reader = Reader::open(&dir).expect("opens");
        assert_eq!(reader.part_count(), 3);
        let parts: Vec<Vec<Execution>> = reader.parts().collect::<Result<_, _>>().expect("parts");
        assert_eq!(parts.iter().map(Vec::len).collect::<Vec<_>>(), vec![32, 32, 6]);
        assert_eq!(parts.concat(), executions);

        // A changed part fails when that part is read, naming its file.
        let path = dir.join(crate::parts::files(1).0);
        let mut bytes = fs::read(&path).expect("part");
        let last = bytes.len() - 1;
        bytes[last] ^= 1;
        fs::write(&path, bytes).expect("changed");
        let results: Vec<_> = reader.parts().collect();
        assert!(results[0].is_ok());
        let message = results[1].as_ref().expect_err("changed part refused").to_string();
        assert!(message.contains("part-00001") && message.contains("hash"), "{message}");
        assert_eq!(results.len(), 2, "an error ends the parts");
    }

    #[test]
    fn a_reader_refuses_parts_whose_counts_differ_from_the_manifest() {
        let executions = three_parts();
        let mut manifest = Manifest::new(source(), &executions);
        manifest.counts.anomalous += 1;
        let (_tmp, dir) = written(&executions, manifest);
        let reader = Reader::open(&dir).expect("opens");
        let last = reader.parts().last().expect("a result after the parts");
        assert!(last.expect_err("counts checked").to_string().contains("counts differ"));
    }

    #[test]
    fn a_selection_reads_back_what_it_picked_from_disk_as_from_memory() {
        use crate::selection::Selection;
        let executions = three_parts();
        let (_tmp, dir) = written(&executions, Manifest::new(source(), &executions));
        let keep = |e: &Execution| !e.info.execution_id.is_multiple_of(5);
        let on_disk = Selection::of(Reader::open(&dir).expect("opens"), keep).expect("selected");
        let in_memory = Selection::in_memory(executions.iter().filter(|e| keep(e)).cloned().collect());
        let ids = |s: &Selection| s.members().iter().map(|m| (m.execution_id, m.participant_id, m.anomalous)).collect::<Vec<_>>();
        assert_eq!(ids(&on_disk), ids(&in_memory));
        assert_eq!(on_disk.len(), 56);
        let visit = |s: &Selection| {
            let mut seen = Vec::new();
            s.for_each(|e| -> Result<(), DatasetError> {
                seen.push(e.clone());
                Ok(())
            })
            .expect("visited");
            seen
        };
        let without_1 = |s: &Selection| s.filter(|m| m.participant_id != 1);
        let expected: Vec<Execution> = executions.iter().filter(|e| keep(e) && e.info.participant_id != 1).cloned().collect();
        assert_eq!(visit(&without_1(&on_disk)), expected);
        assert_eq!(visit(&without_1(&in_memory)), expected);
    }
}
