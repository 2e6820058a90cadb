//! Preprocessed sequences and their mini-batches as tensors.

use burn::prelude::*;
use rand::Rng;
use rand_distr::StandardNormal;

use crate::error::DetectorError;
pub use crate::sequence_store::SequenceStore;

/// Preprocessed sequences of one shape, each flattened row-major (`steps * width`).
#[derive(Debug, Clone, PartialEq)]
pub struct Sequences {
    /// Steps per sequence.
    pub steps: usize,
    /// Channels per step.
    pub width: usize,
    /// The sequences.
    pub data: Vec<Vec<f32>>,
}

impl Sequences {
    /// Flattens `rows` (one `Vec` per step) of each sequence.
    pub fn from_rows(steps: usize, width: usize, sequences: Vec<Vec<Vec<f32>>>) -> Sequences {
        let data = sequences.into_iter().map(|rows| rows.into_iter().flatten().collect()).collect();
        Sequences { steps, width, data }
    }

    /// Number of sequences.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The sequences at `indices` as one `[batch, steps, width]` tensor.
    pub fn batch(&self, indices: &[usize], device: &Device) -> Tensor<3> {
        let mut values = Vec::with_capacity(indices.len() * self.steps * self.width);
        for &i in indices {
            values.extend_from_slice(&self.data[i]);
        }
        Tensor::from_data(TensorData::new(values, [indices.len(), self.steps, self.width]), device)
    }
}

/// Standard normal noise of `shape`, times `scale`, from `rng` (ours, so a seed fixes
/// training whatever burn's own generator does).
pub fn normal_noise<R: Rng>(rng: &mut R, shape: [usize; 3], scale: f64, device: &Device) -> Tensor<3> {
    let n = shape.iter().product();
    let values: Vec<f32> = (0..n).map(|_| (rng.sample::<f64, _>(StandardNormal) * scale) as f32).collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// Sequences a training stage draws mini-batches from.
pub trait Batches {
    /// Number of sequences.
    fn len(&self) -> usize;
    /// Whether there is none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The sequences at `indices` as one `[batch, steps, width]` tensor.
    fn batch(&self, indices: &[usize], device: &Device) -> Result<Tensor<3>, DetectorError>;
}

impl Batches for Sequences {
    fn len(&self) -> usize {
        self.data.len()
    }

    fn batch(&self, indices: &[usize], device: &Device) -> Result<Tensor<3>, DetectorError> {
        Ok(Sequences::batch(self, indices, device))
    }
}

/// Some sequences of a [`SequenceStore`].
#[derive(Debug)]
pub struct StoreView<'a> {
    store: &'a SequenceStore,
    indices: Vec<usize>,
}

impl SequenceStore {
    /// The sequences at `indices` (positions in the store), as batches.
    pub fn view(&self, indices: Vec<usize>) -> StoreView<'_> {
        StoreView { store: self, indices }
    }
}

impl Batches for StoreView<'_> {
    fn len(&self) -> usize {
        self.indices.len()
    }

    fn batch(&self, indices: &[usize], device: &Device) -> Result<Tensor<3>, DetectorError> {
        let s = self.store;
        let mut values = Vec::with_capacity(indices.len() * s.steps() * s.width());
        for &i in indices {
            s.extend_with(self.indices[i], &mut values)?;
        }
        Ok(Tensor::from_data(TensorData::new(values, [indices.len(), s.steps(), s.width()]), device))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence_store::SequenceStore;

    /// The same sequences in memory and past the budget in a file give the same batches.
    #[test]
    fn a_store_past_its_budget_gives_the_batches_it_gives_in_memory() {
        let (steps, width) = (3, 2);
        let sequence = |k: usize| -> Vec<Vec<f32>> {
            (0..steps).map(|t| (0..width).map(|c| (k * 100 + t * 10 + c) as f32 + 0.25).collect()).collect()
        };
        let mut held = SequenceStore::new(steps, width, 1 << 20);
        let row_bytes = steps * width * 4;
        let mut spilled = SequenceStore::new(steps, width, 2 * row_bytes);
        for k in 0..7 {
            held.push(&sequence(k)).expect("push");
            spilled.push(&sequence(k)).expect("push");
        }
        assert!(!held.spilled() && spilled.spilled(), "two sequences fit the small budget, seven do not");
        assert_eq!((held.len(), spilled.len()), (7, 7));
        let device = crate::backend::device();
        let pick = vec![6, 0, 3, 5];
        let (a, b) = (held.view(pick.clone()), spilled.view(pick));
        let values = |v: &StoreView| crate::backend::to_vec(v.batch(&[3, 1, 0], &device).expect("batch")).expect("values");
        assert_eq!(values(&a), values(&b));
        let expected: Vec<f32> = [5, 0, 6].iter().flat_map(|&k| sequence(k).into_iter().flatten()).collect();
        assert_eq!(values(&a), expected);
        assert!(spilled.push(&sequence(0)[..2]).is_err(), "a sequence of the wrong length is refused");
    }
}
