//! HMM-GP (after Park et al. 2016): a left-to-right hidden Markov model with diagonal
//! Gaussian emissions over the whole execution. The score is the log-likelihood of the
//! observations so far; its threshold follows the filtered distribution over hidden
//! states: expected log-likelihood and spread there, regressed (RBF kernel regression,
//! standing in for the original's Gaussian process) from normal validation executions.
//! Margin: (expected - observed) / spread.
//!
//! Everything is in log space with per-step offsets, so 17 signals do not underflow
//! (they did in the paper).

use super::{Baseline, BaselineConfig, Prepared, prepare, sequences};
use crate::channels::{ChannelSet, RawWindow};
use crate::error::DetectorError;
use crate::lstm_vae::training::split;
use crate::method::StepMargins;
use crate::preprocess::Preprocessor;
use crate::sampling::subsample;
use crate::window_source::WindowSource;

const MIN_VARIANCE: f64 = 1e-4;
const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// A Gaussian HMM.
#[derive(Debug, Clone)]
struct Hmm {
    initial: Vec<f64>,
    transition: Vec<Vec<f64>>,
    mean: Vec<Vec<f64>>,
    variance: Vec<Vec<f64>>,
}

type Sequence = Vec<Vec<f64>>;

/// Some of a [`Prepared`]'s sequences, read one at a time (the pre-training ones may be
/// in a file), as `f64`.
struct Fitting<'a> {
    prepared: &'a Prepared,
    indices: &'a [usize],
}

impl Fitting<'_> {
    fn each(&self, f: &mut dyn FnMut(&Sequence)) -> Result<(), DetectorError> {
        for &i in self.indices {
            f(&to_f64(&self.prepared.rows(i)?));
        }
        Ok(())
    }
}

impl Hmm {
    /// Left-to-right start: state k takes the k-th segment of every sequence.
    fn left_to_right(sequences: &Fitting, states: usize, d: usize, steps: usize) -> Result<Hmm, DetectorError> {
        let mut mean = vec![vec![0.0; d]; states];
        let mut variance = vec![vec![0.0; d]; states];
        let mut counts = vec![0.0f64; states];
        sequences.each(&mut |s| {
            for (t, x) in s.iter().enumerate() {
                let k = (t * states / s.len()).min(states - 1);
                counts[k] += 1.0;
                for c in 0..d {
                    mean[k][c] += x[c];
                    variance[k][c] += x[c] * x[c];
                }
            }
        })?;
        for k in 0..states {
            for c in 0..d {
                mean[k][c] /= counts[k].max(1.0);
                variance[k][c] = (variance[k][c] / counts[k].max(1.0) - mean[k][c] * mean[k][c]).max(MIN_VARIANCE);
            }
        }
        let stay = 1.0 - states as f64 / steps as f64;
        let transition = (0..states)
            .map(|i| {
                (0..states)
                    .map(|j| {
                        if i == states - 1 {
                            f64::from(u8::from(j == i))
                        } else if j == i {
                            stay
                        } else if j == i + 1 {
                            1.0 - stay
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let mut initial = vec![0.0; states];
        initial[0] = 1.0;
        Ok(Hmm { initial, transition, mean, variance })
    }

    fn states(&self) -> usize {
        self.initial.len()
    }

    fn log_emission(&self, x: &[f64]) -> Vec<f64> {
        (0..self.states())
            .map(|k| {
                -0.5 * x
                    .iter()
                    .enumerate()
                    .map(|(c, v)| (v - self.mean[k][c]).powi(2) / self.variance[k][c] + self.variance[k][c].ln() + LN_2PI)
                    .sum::<f64>()
            })
            .collect()
    }

    /// Emissions scaled by their per-step maximum, and those maxima.
    fn scaled_emissions(&self, s: &Sequence) -> (Vec<Vec<f64>>, Vec<f64>) {
        s.iter()
            .map(|x| {
                let log_b = self.log_emission(x);
                let m = log_b.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                (log_b.iter().map(|l| (l - m).exp()).collect(), m)
            })
            .unzip()
    }

    /// Filtered state distributions, their normalisers, and the cumulative
    /// log-likelihood per step.
    fn filter(&self, s: &Sequence) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>) {
        let (b, offsets) = self.scaled_emissions(s);
        self.filter_emissions(&b, &offsets)
    }

    /// [`Hmm::filter`] from emissions already scaled by [`Hmm::scaled_emissions`].
    fn filter_emissions(&self, b: &[Vec<f64>], offsets: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>) {
        let k = self.states();
        let mut alphas: Vec<Vec<f64>> = Vec::with_capacity(b.len());
        let mut scales = Vec::with_capacity(b.len());
        let mut cumulative = Vec::with_capacity(b.len());
        let mut log_likelihood = 0.0;
        for t in 0..b.len() {
            let mut a: Vec<f64> = if t == 0 {
                (0..k).map(|j| self.initial[j] * b[t][j]).collect()
            } else {
                let prev: &Vec<f64> = &alphas[t - 1];
                (0..k).map(|j| (0..k).map(|i| prev[i] * self.transition[i][j]).sum::<f64>() * b[t][j]).collect()
            };
            let c = a.iter().sum::<f64>().max(f64::MIN_POSITIVE);
            a.iter_mut().for_each(|v| *v /= c);
            log_likelihood += c.ln() + offsets[t];
            alphas.push(a);
            scales.push(c);
            cumulative.push(log_likelihood);
        }
        (alphas, scales, cumulative)
    }

    /// Baum-Welch re-estimation, one iteration over all sequences.
    fn reestimate(&mut self, sequences: &Fitting) -> Result<(), DetectorError> {
        let (k, d) = (self.states(), self.mean[0].len());
        let mut initial = vec![0.0; k];
        let mut xi_sum = vec![vec![0.0; k]; k];
        let mut weight = vec![0.0; k];
        let mut first = vec![vec![0.0; d]; k];
        let mut second = vec![vec![0.0; d]; k];
        sequences.each(&mut |s| {
            let (b, offsets) = self.scaled_emissions(s);
            let (alphas, scales, _) = self.filter_emissions(&b, &offsets);
            let n = s.len();
            let mut beta = vec![vec![1.0; k]; n];
            for t in (0..n - 1).rev() {
                for i in 0..k {
                    beta[t][i] = (0..k).map(|j| self.transition[i][j] * b[t + 1][j] * beta[t + 1][j]).sum::<f64>() / scales[t + 1];
                }
            }
            for t in 0..n {
                let mut g: Vec<f64> = (0..k).map(|i| alphas[t][i] * beta[t][i]).collect();
                let total = g.iter().sum::<f64>().max(f64::MIN_POSITIVE);
                g.iter_mut().for_each(|v| *v /= total);
                if t == 0 {
                    initial.iter_mut().zip(&g).for_each(|(a, v)| *a += v);
                }
                for i in 0..k {
                    weight[i] += g[i];
                    for c in 0..d {
                        first[i][c] += g[i] * s[t][c];
                        second[i][c] += g[i] * s[t][c] * s[t][c];
                    }
                    if t + 1 < n {
                        for j in 0..k {
                            xi_sum[i][j] += alphas[t][i] * self.transition[i][j] * b[t + 1][j] * beta[t + 1][j] / scales[t + 1];
                        }
                    }
                }
            }
        })?;
        let total: f64 = initial.iter().sum();
        self.initial = initial.iter().map(|v| v / total.max(f64::MIN_POSITIVE)).collect();
        for i in 0..k {
            let row: f64 = xi_sum[i].iter().sum();
            if row > 0.0 {
                self.transition[i] = xi_sum[i].iter().map(|v| v / row).collect();
            }
            if weight[i] > 0.0 {
                for c in 0..d {
                    let m = first[i][c] / weight[i];
                    self.mean[i][c] = m;
                    self.variance[i][c] = (second[i][c] / weight[i] - m * m).max(MIN_VARIANCE);
                }
            }
        }
        Ok(())
    }
}

/// A fitted HMM-GP.
pub struct HmmGp {
    preprocessor: Preprocessor,
    hmm: Hmm,
    /// (filtered state distribution, cumulative log-likelihood) of normal validation steps.
    points: Vec<(Vec<f64>, f64)>,
    bandwidth: f64,
}

fn to_f64(rows: &[Vec<f32>]) -> Sequence {
    rows.iter().map(|r| r.iter().map(|&v| v as f64).collect()).collect()
}

impl HmmGp {
    /// Fits the HMM on 70% of the normal training and pre-training executions and the
    /// threshold regression on the other 30%.
    pub fn fit(
        train: &[RawWindow],
        pretrain: &dyn WindowSource,
        channels: &ChannelSet,
        config: &BaselineConfig,
    ) -> Result<HmmGp, DetectorError> {
        let prepared = prepare(train, pretrain, channels, config)?;
        let (tr, va) = split(prepared.len(), config.validation_fraction, config.seed);
        let fit_set = Fitting { prepared: &prepared, indices: &tr };
        let mut hmm = Hmm::left_to_right(&fit_set, config.hmm_states.clamp(1, config.steps), channels.len(), config.steps)?;
        for _ in 0..config.hmm_iterations {
            hmm.reestimate(&fit_set)?;
        }
        // The regression's points are chosen among the validation steps before they are
        // made (every sequence has `steps` steps), so only the chosen ones are held.
        let chosen = subsample(va.len() * config.steps, config.hmm_regression_points, config.seed);
        let mut next = chosen.iter().peekable();
        let mut points: Vec<(Vec<f64>, f64)> = Vec::with_capacity(chosen.len());
        let mut step = 0;
        Fitting { prepared: &prepared, indices: &va }.each(&mut |s| {
            let (alphas, _, cumulative) = hmm.filter(s);
            for point in alphas.into_iter().zip(cumulative) {
                if next.next_if_eq(&&step).is_some() {
                    points.push(point);
                }
                step += 1;
            }
        })?;
        Ok(HmmGp { preprocessor: prepared.preprocessor, hmm, points, bandwidth: config.hmm_bandwidth })
    }

    /// Expected log-likelihood and its spread at state distribution `g`.
    fn expected(&self, g: &[f64]) -> (f64, f64) {
        let h2 = 2.0 * self.bandwidth * self.bandwidth;
        let weights: Vec<f64> =
            self.points.iter().map(|(p, _)| (-p.iter().zip(g).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / h2).exp()).collect();
        let total: f64 = weights.iter().sum();
        if total < 1e-300 {
            // Far from every normal state distribution: compare with the nearest point's.
            let nearest = self.points.iter().min_by(|a, b| dist(&a.0, g).total_cmp(&dist(&b.0, g)));
            return (nearest.map_or(0.0, |p| p.1), 1.0);
        }
        let mean = self.points.iter().zip(&weights).map(|((_, l), w)| w * l).sum::<f64>() / total;
        let var = self.points.iter().zip(&weights).map(|((_, l), w)| w * (l - mean).powi(2)).sum::<f64>() / total;
        (mean, var.sqrt().max(1.0))
    }
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

impl Baseline for HmmGp {
    fn margins(&self, inputs: &[RawWindow]) -> Result<Vec<StepMargins>, DetectorError> {
        Ok(sequences(&self.preprocessor, inputs)?
            .into_iter()
            .zip(inputs)
            .map(|((time_s, rows), e)| {
                let (alphas, _, cumulative) = self.hmm.filter(&to_f64(&rows));
                let margin = alphas
                    .iter()
                    .zip(&cumulative)
                    .map(|(g, l)| {
                        let (mean, spread) = self.expected(g);
                        (mean - l) / spread
                    })
                    .collect();
                StepMargins { execution_id: e.id, time_s, margin }
            })
            .collect())
    }
}
