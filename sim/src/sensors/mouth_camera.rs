//! The wrist camera's mouth estimate as the study computed it: a face-landmark detector
//! running at its own rate on frames that arrive after an exposure-to-output latency,
//! with pixel jitter, depth noise growing with the square of the distance, dropouts
//! (more of them while the spoon hides the lips) and occasional false detections, then
//! a per-axis median of the last few poses, held between updates.

use crate::realism::CameraSpec;
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

/// What the scene looks like to the camera at one frame.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    /// Camera position, world, m.
    pub camera_m: Vector3<f64>,
    /// Camera viewing axis, world (unit).
    pub axis: Vector3<f64>,
    /// True mouth, world, m.
    pub mouth_m: Vector3<f64>,
    /// True spoon tip, world, m.
    pub tip_m: Vector3<f64>,
    /// A face occlusion: `Some(None)` hides the face, `Some(Some(jump))` makes the
    /// detector lock onto a hand `jump` away from the mouth.
    pub occlusion: Option<Option<Vector3<f64>>>,
}

/// One execution's mouth camera.
#[derive(Debug, Clone)]
pub struct MouthCamera {
    spec: CameraSpec,
    rng: ChaCha8Rng,
    next_frame_s: f64,
    in_flight: VecDeque<(f64, Option<Vector3<f64>>)>,
    recent: VecDeque<Vector3<f64>>,
    estimate_m: Option<Vector3<f64>>,
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl MouthCamera {
    /// A camera whose detector loop starts at a random phase drawn from `rng`.
    pub fn new(spec: CameraSpec, mut rng: ChaCha8Rng) -> Self {
        let next_frame_s = rng.random::<f64>() / spec.detector_hz;
        MouthCamera { spec, rng, next_frame_s, in_flight: VecDeque::new(), recent: VecDeque::new(), estimate_m: None }
    }

    /// Advances to `t_s`: exposes a frame if one is due (what `frame` shows then, seen
    /// `latency_s` later) and takes in every pose that has arrived. Returns the filtered
    /// estimate when it changed.
    pub fn step(&mut self, t_s: f64, frame: impl FnOnce() -> Frame) -> Option<Vector3<f64>> {
        if t_s >= self.next_frame_s {
            let pose = self.detect(&frame());
            self.in_flight.push_back((t_s + self.spec.latency_s, pose));
            while self.next_frame_s <= t_s {
                self.next_frame_s += 1.0 / self.spec.detector_hz;
            }
        }
        let mut fresh = None;
        while self.in_flight.front().is_some_and(|(at, _)| *at <= t_s) {
            if let Some((_, Some(pose))) = self.in_flight.pop_front() {
                self.recent.push_back(pose);
                if self.recent.len() > self.spec.median_of {
                    self.recent.pop_front();
                }
                let m = Vector3::from_fn(|i, _| median(self.recent.iter().map(|p| p[i]).collect()));
                self.estimate_m = Some(m);
                fresh = Some(m);
            }
        }
        fresh
    }

    /// One detection on a frame: a pose, or nothing.
    fn detect(&mut self, f: &Frame) -> Option<Vector3<f64>> {
        let s = self.spec;
        let ray = f.mouth_m - f.camera_m;
        let d = ray.norm().max(1e-9);
        let u = ray / d;
        let visible = d >= s.min_range_m && d <= s.max_range_m && u.dot(&f.axis.normalize()) >= s.half_fov_rad.cos();
        // Every draw is made on every frame, so visibility does not shift the stream.
        let (n1, n2, n3) = (gauss(&mut self.rng), gauss(&mut self.rng), gauss(&mut self.rng));
        let (drop_draw, false_draw) = (self.rng.random::<f64>(), self.rng.random::<f64>());
        let wrong = Vector3::new(gauss(&mut self.rng), gauss(&mut self.rng), gauss(&mut self.rng)).normalize()
            * s.false_offset_m
            * (0.5 + self.rng.random::<f64>());
        let hidden = (f.tip_m - f.mouth_m).norm() < s.occlusion_radius_m;
        let dropout = if hidden { s.occluded_dropout } else { s.dropout };
        let mouth = match f.occlusion {
            Some(None) => return None,
            Some(Some(jump)) => f.mouth_m + jump,
            None => f.mouth_m,
        };
        if !visible || drop_draw < dropout {
            return None;
        }
        if false_draw < s.false_detection {
            return Some(mouth + wrong);
        }
        let reference = if u.z.abs() < 0.9 { Vector3::z() } else { Vector3::x() };
        let e1 = u.cross(&reference).normalize();
        let e2 = u.cross(&e1);
        let lateral = s.landmark_px * d / s.focal_px;
        let depth = s.depth_noise_per_m * d * d;
        Some(mouth + e1 * (n1 * lateral) + e2 * (n2 * lateral) + u * (n3 * depth))
    }

    /// The latest filtered estimate (held while no new pose arrives).
    pub fn estimate(&self) -> Option<Vector3<f64>> {
        self.estimate_m
    }
}

/// Median of a non-empty list (mean of the middle two for an even count).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::population::stream_rng;

    fn frame(mouth_m: Vector3<f64>, tip_m: Vector3<f64>) -> Frame {
        Frame { camera_m: Vector3::zeros(), axis: Vector3::x(), mouth_m, tip_m, occlusion: None }
    }

    #[test]
    fn a_step_in_the_mouth_shows_after_the_latency_and_the_median_delay() {
        let spec = CameraSpec { dropout: 0.0, false_detection: 0.0, landmark_px: 0.0, depth_noise_per_m: 0.0, ..CameraSpec::default() };
        let mut cam = MouthCamera::new(spec, stream_rng(1, 1));
        let far = Vector3::new(10.0, 10.0, 10.0);
        let dt = 0.002;
        let mut moved_at = None;
        for step in 0..5_000 {
            let t = step as f64 * dt;
            let mouth = if t < 5.0 { Vector3::new(0.4, 0.0, 0.0) } else { Vector3::new(0.4, 0.02, 0.0) };
            cam.step(t, || frame(mouth, far));
            if moved_at.is_none() && cam.estimate().is_some_and(|e| e.y > 0.01) {
                moved_at = Some(t);
            }
        }
        // A 4-pose median moves once 3 of the new poses are in (the middle pair's mean
        // passes half way with the 2nd... and reaches it with the 3rd): 2–3 frames of
        // 0.1 s after the move, plus the 0.1 s latency.
        let lag = moved_at.expect("estimate moves") - 5.0;
        assert!((0.2..=0.4).contains(&lag), "lag {lag} s");
    }

    #[test]
    fn noise_dropouts_and_false_detections_match_their_parameters() {
        let spec = CameraSpec { median_of: 1, latency_s: 0.0, ..CameraSpec::default() };
        let mut cam = MouthCamera::new(spec, stream_rng(2, 2));
        let mouth = Vector3::new(0.5, 0.0, 0.0);
        let far = Vector3::new(10.0, 10.0, 10.0);
        let (mut frames, mut seen, mut wrong) = (0usize, 0usize, 0usize);
        let (mut ys, mut xs) = (Vec::new(), Vec::new());
        for k in 0..200_000 {
            // One frame per call: step at exactly the detector's rate.
            let t = k as f64 / spec.detector_hz + 1.0;
            frames += 1;
            if let Some(e) = cam.step(t, || frame(mouth, far)) {
                seen += 1;
                if (e - mouth).norm() > 0.015 {
                    wrong += 1;
                } else {
                    ys.push(e.y);
                    xs.push(e.x - mouth.x);
                }
            }
        }
        let rate = 1.0 - seen as f64 / frames as f64;
        assert!((rate - spec.dropout).abs() < 0.005, "dropout {rate}");
        let false_rate = wrong as f64 / seen as f64;
        assert!((false_rate - spec.false_detection).abs() < 0.002, "false detections {false_rate}");
        let sd = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let lateral = spec.landmark_px * 0.5 / spec.focal_px;
        let depth = spec.depth_noise_per_m * 0.25;
        assert!((sd(&ys) - lateral).abs() < 0.03 * lateral, "lateral {} vs {lateral}", sd(&ys));
        assert!((sd(&xs) - depth).abs() < 0.03 * depth, "depth {} vs {depth}", sd(&xs));
    }

    #[test]
    fn the_spoon_at_the_lips_hides_them_more_often() {
        let spec = CameraSpec { median_of: 1, latency_s: 0.0, false_detection: 0.0, ..CameraSpec::default() };
        let mut cam = MouthCamera::new(spec, stream_rng(3, 3));
        let mouth = Vector3::new(0.4, 0.0, 0.0);
        let n = 100_000;
        let seen = (0..n).filter(|&k| cam.step(k as f64 / spec.detector_hz + 1.0, || frame(mouth, mouth)).is_some()).count();
        let rate = 1.0 - seen as f64 / n as f64;
        assert!((rate - spec.occluded_dropout).abs() < 0.01, "dropout with the spoon at the lips {rate}");
    }
}
