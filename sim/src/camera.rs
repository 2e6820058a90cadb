//! The wrist camera's mouth estimate: ground truth plus noise, with stale values when
//! the face is outside the field of view or too far away.

use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Parameters of the mouth detector.
#[derive(Debug, Clone, Copy)]
pub struct CameraParams {
    /// Half of the field of view, rad.
    pub half_fov_rad: f64,
    /// Farthest distance at which a face is detected, m.
    pub max_range_m: f64,
    /// Closest distance at which a face is detected (too close, the face fills the view), m.
    pub min_range_m: f64,
    /// Noise per axis at 1 m, m (grows linearly with distance).
    pub noise_at_1m_m: f64,
}

impl Default for CameraParams {
    fn default() -> Self {
        CameraParams { half_fov_rad: 0.6, max_range_m: 1.3, min_range_m: 0.12, noise_at_1m_m: 0.004 }
    }
}

/// The estimate the robot holds of the mouth position.
#[derive(Debug, Clone)]
pub struct Camera {
    params: CameraParams,
    last_m: Option<Vector3<f64>>,
}

impl Camera {
    /// A camera with `params` and no estimate yet.
    pub fn new(params: CameraParams) -> Self {
        Camera { params, last_m: None }
    }

    /// Looks at the true mouth from the camera pose; returns a fresh estimate when the
    /// mouth is detected, and keeps the old one otherwise.
    pub fn observe(
        &mut self,
        camera_m: Vector3<f64>,
        camera_axis: Vector3<f64>,
        mouth_m: Vector3<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Option<Vector3<f64>> {
        let to_mouth = mouth_m - camera_m;
        let distance = to_mouth.norm();
        let p = &self.params;
        let cos_angle = to_mouth.dot(&camera_axis) / (distance * camera_axis.norm()).max(1e-12);
        let visible = distance <= p.max_range_m && distance >= p.min_range_m && cos_angle >= p.half_fov_rad.cos();
        // Draw the noise either way so that visibility does not shift the random stream.
        let noise = Vector3::from_fn(|_, _| {
            let n: f64 = StandardNormal.sample(rng);
            n * p.noise_at_1m_m * distance
        });
        if visible {
            let estimate = mouth_m + noise;
            self.last_m = Some(estimate);
            Some(estimate)
        } else {
            None
        }
    }

    /// An occluded view: the mouth detector either finds nothing (the estimate goes
    /// stale) or locks onto the hand, `jump` away from the mouth. The nominal noise draw
    /// is kept so that the main random stream does not shift.
    pub fn occluded(
        &mut self,
        jump: Option<Vector3<f64>>,
        mouth_m: Vector3<f64>,
        rng: &mut ChaCha8Rng,
        anomaly_rng: &mut ChaCha8Rng,
    ) -> Option<Vector3<f64>> {
        for _ in 0..3 {
            let _: f64 = StandardNormal.sample(rng);
        }
        let jump = jump?;
        let wobble = Vector3::from_fn(|_, _| {
            let n: f64 = StandardNormal.sample(anomaly_rng);
            n * 0.005
        });
        let estimate = mouth_m + jump + wobble;
        self.last_m = Some(estimate);
        Some(estimate)
    }

    /// The latest estimate (stale while the face is not seen).
    pub fn estimate(&self) -> Option<Vector3<f64>> {
        self.last_m
    }
}
