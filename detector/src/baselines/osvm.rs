//! OSVM: a one-class SVM (RBF) on sliding windows of normal data. Margin: the negated
//! decision function, so outliers are positive. The paper swept nu; refitting per point of
//! the sweep is costly, so this sweeps the decision offset of one fit at `osvm_nu`.

use linfa::Dataset;
use linfa::traits::Fit;
use linfa_svm::Svm;
use ndarray::{Array1, Array2, ArrayView1};

use super::nn::{Samples, gather};
use super::{Baseline, BaselineConfig, WindowSamples, prepare, sequences, sliding_windows};
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;
use crate::sampling::subsample;
use crate::window_source::WindowSource;

/// A fitted OSVM.
pub struct Osvm {
    preprocessor: Preprocessor,
    svm: Svm<f64, bool>,
    window: usize,
}

impl Osvm {
    /// Fits on the pre-training set's normal windows when there is one (as the paper did
    /// for the 17 signals), otherwise on the training set's.
    pub fn fit(
        train: &[RawWindow],
        pretrain: &dyn WindowSource,
        channels: &ChannelSet,
        config: &BaselineConfig,
    ) -> Result<Osvm, DetectorError> {
        let prepared = prepare(train, pretrain, channels, config)?;
        let (n_train, n) = (prepared.train.len(), prepared.len());
        let source: Vec<usize> = if n == n_train { (0..n).collect() } else { (n_train..n).collect() };
        // Only the chosen windows are made: the pre-training set may be far larger.
        let windows = WindowSamples::new(&prepared, source, config);
        let chosen = subsample(windows.len(), config.osvm_max_points, config.seed);
        let width = windows.width();
        let records = Array2::from_shape_vec((chosen.len(), width), gather(&windows, &chosen)?.into_iter().map(f64::from).collect())
            .map_err(|e| DetectorError::Backend(format!("OSVM training windows: {e}")))?;
        let gamma = if config.osvm_gamma > 0.0 { config.osvm_gamma } else { 1.0 / width as f64 };
        let targets = Array1::from_elem(chosen.len(), ());
        let svm = Svm::<f64, linfa::dataset::Pr>::params()
            .nu_weight(config.osvm_nu)
            .gaussian_kernel(1.0 / gamma)
            .fit(&Dataset::new(records, targets))
            .map_err(|e| DetectorError::Svr(format!("one-class SVM: {e}")))?;
        Ok(Osvm { preprocessor: prepared.preprocessor, svm, window: config.window })
    }
}

impl Baseline for Osvm {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        Ok(sequences(&self.preprocessor, inputs)?
            .into_iter()
            .zip(inputs)
            .map(|((time_s, rows), e)| {
                let margin = sliding_windows(&rows, self.window)
                    .iter()
                    .map(|w| {
                        let x: Vec<f64> = w.iter().map(|&v| v as f64).collect();
                        self.svm.rho - self.svm.weighted_sum(&ArrayView1::from(&x[..]))
                    })
                    .collect();
                StepMargins { execution_id: e.id, time_s, margin }
            })
            .collect())
    }
}
