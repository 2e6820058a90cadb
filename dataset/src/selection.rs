//! Some executions of a dataset, picked in one pass and read again part by part each
//! time they are needed: what a study pre-trains on, which can be far larger than
//! memory should hold. Only a few numbers per execution stay in memory.

use crate::error::DatasetError;
use crate::record::Execution;
use crate::store::Reader;
use std::sync::Arc;

/// What a [`Selection`] keeps of each of its executions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Member {
    /// Execution id.
    pub execution_id: u32,
    /// Its participant.
    pub participant_id: u32,
    /// Whether it is anomalous.
    pub anomalous: bool,
    /// Its part (on disk) or its position (in memory).
    at: usize,
}

#[derive(Debug, Clone)]
enum Source {
    Disk(Arc<Reader>),
    Memory(Arc<Vec<Execution>>),
}

/// Executions of a dataset, read when they are visited ([`Selection::for_each`]).
///
/// # Examples
/// ```no_run
/// use feedlab_dataset::selection::Selection;
/// use feedlab_dataset::store::Reader;
///
/// let reader = Reader::open("out/quick".as_ref())?;
/// let pretrain = Selection::of(reader, |e| e.info.set == "pretrain")?;
/// let without_10 = pretrain.filter(|m| m.participant_id != 10);
/// let mut samples = 0;
/// without_10.for_each(|e| -> Result<(), feedlab_dataset::DatasetError> {
///     samples += e.samples.len();
///     Ok(())
/// })?;
/// # Ok::<(), feedlab_dataset::DatasetError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Selection {
    source: Source,
    members: Vec<Member>,
}

impl Selection {
    /// The executions of `reader`'s dataset that `keep` accepts, found in one pass.
    pub fn of(reader: Reader, mut keep: impl FnMut(&Execution) -> bool) -> Result<Selection, DatasetError> {
        let mut members = Vec::new();
        for (part, executions) in reader.parts().enumerate() {
            members.extend(executions?.iter().filter(|e| keep(e)).map(|e| member(e, part)));
        }
        Ok(Selection { source: Source::Disk(Arc::new(reader)), members })
    }

    /// `executions`, held in memory.
    pub fn in_memory(executions: Vec<Execution>) -> Selection {
        let members = executions.iter().enumerate().map(|(i, e)| member(e, i)).collect();
        Selection { source: Source::Memory(Arc::new(executions)), members }
    }

    /// Nothing.
    pub fn empty() -> Selection {
        Selection::in_memory(Vec::new())
    }

    /// Its executions, in order.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// Number of executions.
    pub fn len(&self) -> usize {
        self.members.len()
    }

    /// Whether it has none.
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// What names these executions without reading them, for memoising what is fitted
    /// on them: the dataset's content hashes and the selected ids. `None` for executions
    /// held in memory, which have no content hash.
    pub fn identity(&self) -> Option<String> {
        use sha2::{Digest, Sha256};
        let Source::Disk(reader) = &self.source else { return None };
        let mut h = Sha256::new();
        for (file, hash) in &reader.manifest.content_sha256 {
            h.update(file.as_bytes());
            h.update([0]);
            h.update(hash.as_bytes());
            h.update([0]);
        }
        for m in &self.members {
            h.update(m.execution_id.to_le_bytes());
        }
        Some(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
    }

    /// The executions of this selection that `keep` accepts (nothing is read).
    pub fn filter(&self, keep: impl Fn(&Member) -> bool) -> Selection {
        Selection { source: self.source.clone(), members: self.members.iter().filter(|m| keep(m)).copied().collect() }
    }

    /// Calls `f` with each execution in order, reading (and checking) one part of the
    /// dataset at a time; stops at the first error.
    pub fn for_each<E: From<DatasetError>>(&self, mut f: impl FnMut(&Execution) -> Result<(), E>) -> Result<(), E> {
        match &self.source {
            Source::Memory(all) => self.members.iter().try_for_each(|m| f(&all[m.at])),
            Source::Disk(reader) => {
                let mut i = 0;
                while i < self.members.len() {
                    let part = self.members[i].at;
                    let executions = reader.part(part)?;
                    while i < self.members.len() && self.members[i].at == part {
                        let id = self.members[i].execution_id;
                        let e = executions.iter().find(|e| e.info.execution_id == id).ok_or_else(|| {
                            DatasetError::invalid(
                                &reader.dir,
                                format!("execution {id} is no longer in part {part}: the dataset changed while it was read"),
                            )
                        })?;
                        f(e)?;
                        i += 1;
                    }
                }
                Ok(())
            }
        }
    }
}

fn member(e: &Execution, at: usize) -> Member {
    Member { execution_id: e.info.execution_id, participant_id: e.info.participant_id, anomalous: e.label.is_anomalous(), at }
}
