//! The PR2's joint effort: the motor current, measured with noise and a finite
//! resolution, times the torque constant and the reduction. Coulomb friction is part
//! of the simulated joints (`Scene::configure`), so the motors work against it and the
//! effort carries it, as a current-based estimate does.

use crate::realism::JointEffortSpec;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// One execution's effort sensing on the 7 arm joints.
#[derive(Debug, Clone)]
pub struct JointEffort {
    spec: JointEffortSpec,
    rng: ChaCha8Rng,
}

impl JointEffort {
    /// Effort sensing drawing its noise from `rng`.
    pub fn new(spec: JointEffortSpec, rng: ChaCha8Rng) -> Self {
        JointEffort { spec, rng }
    }

    /// The measured effort of the motors' true torques, N m.
    pub fn measure(&mut self, motor_nm: [f64; 7]) -> [f64; 7] {
        std::array::from_fn(|i| {
            let k = self.spec.torque_per_amp_nm[i];
            let n: f64 = StandardNormal.sample(&mut self.rng);
            let current_a = (motor_nm[i] + n * self.spec.noise_nm) / k;
            super::force_torque::quantise(current_a, self.spec.current_resolution_a) * k
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::population::stream_rng;

    #[test]
    fn effort_has_the_specified_noise_and_current_resolution() {
        let spec = JointEffortSpec::default();
        let mut sensor = JointEffort::new(spec, stream_rng(5, 6));
        let reads: Vec<[f64; 7]> = (0..50_000).map(|_| sensor.measure([2.0; 7])).collect();
        for j in 0..7 {
            let step = spec.current_resolution_a * spec.torque_per_amp_nm[j];
            let v: Vec<f64> = reads.iter().map(|r| r[j]).collect();
            assert!(v.iter().all(|x| ((x / step) - (x / step).round()).abs() < 1e-6), "joint {j} not quantised");
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
            let expected = (spec.noise_nm.powi(2) + step * step / 12.0).sqrt();
            assert!((mean - 2.0).abs() < 0.005, "joint {j} mean {mean}");
            assert!((sd - expected).abs() < 0.03 * expected, "joint {j} sd {sd} vs {expected}");
        }
    }
}
