//! Preprocessed sequences and their mini-batches as tensors.

use burn::prelude::*;
use rand::Rng;
use rand_distr::StandardNormal;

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
