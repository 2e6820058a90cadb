//! The F/T sensor's measurement chain: the true force, plus a bias at the start and a
//! drift over the run, white noise, quantised to the sensor's resolution, published at
//! the driver's rate and read by the 20 Hz logger as the latest message.

use crate::realism::ForceTorqueSpec;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// One execution's F/T sensor.
#[derive(Debug, Clone)]
pub struct ForceTorque {
    spec: ForceTorqueSpec,
    bias_n: [f64; 3],
    drift_n_per_s: [f64; 3],
    next_publish_s: f64,
    published_n: Option<[f64; 3]>,
    rng: ChaCha8Rng,
}

fn gauss(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    let n: f64 = StandardNormal.sample(rng);
    n * sd
}

impl ForceTorque {
    /// A sensor with this execution's bias, drift and publishing phase drawn from `rng`.
    pub fn new(spec: ForceTorqueSpec, mut rng: ChaCha8Rng) -> Self {
        use rand::Rng;
        let bias_n = [0; 3].map(|_| gauss(&mut rng, spec.bias_n));
        let drift_n_per_s = [0; 3].map(|_| gauss(&mut rng, spec.drift_n_per_s));
        let next_publish_s = rng.random::<f64>() / spec.publish_hz;
        ForceTorque { spec, bias_n, drift_n_per_s, next_publish_s, published_n: None, rng }
    }

    /// Called at every physics step; when a publishing instant has come, reads the true
    /// force (sensor frame) from `true_n`, measures and publishes.
    pub fn step(&mut self, t_s: f64, true_n: impl FnOnce() -> [f64; 3]) {
        if self.published_n.is_some() && t_s < self.next_publish_s {
            return;
        }
        self.published_n = Some(self.measure(t_s, true_n()));
        while self.next_publish_s <= t_s {
            self.next_publish_s += 1.0 / self.spec.publish_hz;
        }
    }

    /// One measurement at `t_s`.
    fn measure(&mut self, t_s: f64, true_n: [f64; 3]) -> [f64; 3] {
        let s = self.spec;
        let resolution = [s.resolution_xy_n, s.resolution_xy_n, s.resolution_z_n];
        std::array::from_fn(|i| {
            let v = true_n[i] + self.bias_n[i] + self.drift_n_per_s[i] * t_s + gauss(&mut self.rng, s.noise_n);
            quantise(v, resolution[i])
        })
    }

    /// The latest published force, N (zero before the first message).
    pub fn latest_n(&self) -> [f64; 3] {
        self.published_n.unwrap_or([0.0; 3])
    }
}

/// Rounds to the nearest multiple of `step` (no rounding for a zero step).
pub fn quantise(v: f64, step: f64) -> f64 {
    if step > 0.0 { (v / step).round() * step } else { v }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::population::stream_rng;

    #[test]
    fn a_constant_force_reads_back_with_the_specified_noise_quantisation_drift_and_rate() {
        let spec = ForceTorqueSpec { bias_n: 0.0, drift_n_per_s: 0.0, noise_n: 0.05, ..ForceTorqueSpec::default() };
        let mut ft = ForceTorque::new(spec, stream_rng(1, 2));
        let (mut reads, mut changes, mut last) = (Vec::new(), 0, None);
        let dt = 0.002;
        for step in 0..100_000 {
            let t = step as f64 * dt;
            ft.step(t, || [1.0, -2.0, 3.0]);
            let v = ft.latest_n();
            if last != Some(v) {
                changes += 1;
                last = Some(v);
            }
            if step % 25 == 0 {
                reads.push(v);
            }
        }
        // Quantised: every value is a multiple of the axis' resolution.
        for v in &reads {
            assert!(((v[0] * 48.0) - (v[0] * 48.0).round()).abs() < 1e-9);
            assert!(((v[2] * 16.0) - (v[2] * 16.0).round()).abs() < 1e-9);
        }
        let x: Vec<f64> = reads.iter().map(|v| v[0]).collect();
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
        assert!((mean - 1.0).abs() < 0.005, "mean {mean}");
        // Noise 0.05 N plus uniform quantisation error (step²/12).
        let expected = (0.05f64.powi(2) + (1.0f64 / 48.0).powi(2) / 12.0).sqrt();
        assert!((sd - expected).abs() < 0.05 * expected, "sd {sd} vs {expected}");
        // 10 Hz publishing: over 200 s about 2,000 messages, so a 20 Hz logger reads each twice.
        assert!((1900..=2001).contains(&changes), "{changes} messages");
    }

    #[test]
    fn drift_and_bias_are_drawn_per_execution_at_their_specified_sizes() {
        let spec = ForceTorqueSpec { noise_n: 0.0, resolution_xy_n: 0.0, resolution_z_n: 0.0, ..ForceTorqueSpec::default() };
        let (mut bias, mut drift) = (Vec::new(), Vec::new());
        for e in 0..2000 {
            let mut ft = ForceTorque::new(spec, stream_rng(3, e));
            ft.step(0.0, || [0.0; 3]);
            let start = ft.latest_n()[1];
            ft.step(30.0, || [0.0; 3]);
            bias.push(start);
            drift.push(ft.latest_n()[1] - start);
        }
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        assert!((rms(&bias) - spec.bias_n).abs() < 0.05 * spec.bias_n, "bias rms {}", rms(&bias));
        let drift_30s = spec.drift_n_per_s * 30.0;
        assert!((rms(&drift) - drift_30s).abs() < 0.05 * drift_30s, "drift over 30 s {}", rms(&drift));
    }
}
