//! Preprocessed sequences of one shape held within a memory budget: what a method keeps
//! of a pre-training set that may be far larger than memory.

use crate::error::DetectorError;
use crate::preprocess::Preprocessor;
use crate::window_source::WindowSource;

/// Preprocessed sequences of one shape, added one at a time: held in memory up to a
/// budget of bytes, and past it in an anonymous temporary file (which the system removes
/// when the process ends, however it ends). Both give the same batches, bit for bit, so
/// the budget bounds memory without changing a result.
#[derive(Debug)]
pub struct SequenceStore {
    steps: usize,
    width: usize,
    budget_bytes: usize,
    memory: Vec<f32>,
    file: Option<std::fs::File>,
    len: usize,
}

impl SequenceStore {
    /// An empty store of sequences of `steps` x `width`, holding at most `budget_bytes`.
    pub fn new(steps: usize, width: usize, budget_bytes: usize) -> SequenceStore {
        SequenceStore { steps, width, budget_bytes, memory: Vec::new(), file: None, len: 0 }
    }

    /// The windows of `source`, read in one pass and preprocessed by `preprocessor` as
    /// they come (its first `steps` steps each), held within `budget_mib` MiB.
    pub fn preprocessed(source: &dyn WindowSource, preprocessor: &Preprocessor, budget_mib: usize) -> Result<SequenceStore, DetectorError> {
        let mut store = SequenceStore::new(preprocessor.steps, preprocessor.width(), budget_mib.saturating_mul(1 << 20));
        source.each(&mut |w| store.push(&preprocessor.window(&w)?))?;
        Ok(store)
    }

    /// Adds one sequence (`steps` rows of `width` values).
    pub fn push(&mut self, rows: &[Vec<f32>]) -> Result<(), DetectorError> {
        let flat: Vec<f32> = rows.iter().flatten().copied().collect();
        if flat.len() != self.steps * self.width {
            return Err(DetectorError::Backend(format!(
                "a sequence of {} values, the store holds {} x {}",
                flat.len(),
                self.steps,
                self.width
            )));
        }
        if self.file.is_none() && (self.memory.len() + flat.len()) * std::mem::size_of::<f32>() > self.budget_bytes {
            let mut file = tempfile::tempfile().map_err(DetectorError::io(std::env::temp_dir()))?;
            write_floats(&mut file, &self.memory)?;
            self.memory = Vec::new();
            self.file = Some(file);
        }
        match &mut self.file {
            Some(file) => write_floats(file, &flat)?,
            None => self.memory.extend_from_slice(&flat),
        }
        self.len += 1;
        Ok(())
    }

    /// Number of sequences.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether it went past its budget into a file.
    pub fn spilled(&self) -> bool {
        self.file.is_some()
    }

    /// Steps of each sequence.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Values per step.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Sequence `i`, one `Vec` per step.
    pub fn rows(&self, i: usize) -> Result<Vec<Vec<f32>>, DetectorError> {
        let mut flat = Vec::with_capacity(self.steps * self.width);
        self.extend_with(i, &mut flat)?;
        Ok(flat.chunks_exact(self.width).map(<[f32]>::to_vec).collect())
    }

    /// Appends sequence `i`, flattened row-major, to `values`.
    pub fn extend_with(&self, i: usize, values: &mut Vec<f32>) -> Result<(), DetectorError> {
        self.extend_steps(i, 0..self.steps, values)
    }

    /// Appends rows `steps` of sequence `i`, flattened row-major, to `values`.
    pub fn extend_steps(&self, i: usize, steps: std::ops::Range<usize>, values: &mut Vec<f32>) -> Result<(), DetectorError> {
        if i >= self.len || steps.end > self.steps || steps.start > steps.end {
            return Err(DetectorError::Backend(format!(
                "steps {steps:?} of sequence {i}: the store holds {} sequences of {} steps",
                self.len, self.steps
            )));
        }
        let (from, to) = ((i * self.steps + steps.start) * self.width, (i * self.steps + steps.end) * self.width);
        match &self.file {
            None => values.extend_from_slice(&self.memory[from..to]),
            Some(file) => {
                use std::os::unix::fs::FileExt;
                let size = std::mem::size_of::<f32>();
                let mut bytes = vec![0u8; (to - from) * size];
                file.read_exact_at(&mut bytes, (from * size) as u64).map_err(DetectorError::io(std::env::temp_dir()))?;
                values.extend(bytes.chunks_exact(size).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])));
            }
        }
        Ok(())
    }
}

fn write_floats(file: &mut std::fs::File, values: &[f32]) -> Result<(), DetectorError> {
    use std::io::Write;
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    file.write_all(&bytes).map_err(DetectorError::io(std::env::temp_dir()))
}
