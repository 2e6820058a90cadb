//! The arm hits an obstacle that appears on its path.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment, Span, WorldEdit, unit};
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Half size of the obstacle box in the scene, m.
const OBSTACLE_HALF_M: f64 = 0.05;

/// The type.
pub struct EnvironmentalCollision;

struct Obstacle {
    intrusion_m: f64,
    direction: [f64; 3],
    placed: bool,
}

impl AnomalyType for EnvironmentalCollision {
    fn name(&self) -> &'static str {
        "environmental_collision"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "obstacle_intrusion_m"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.5, 4.0], [0.0, 0.0], [0.005, 0.04])
    }
    fn span(&self) -> Span {
        Span::ToEndOfRun
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.001
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        let direction = unit([0.0, rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0)]);
        Box::new(Obstacle { intrusion_m: magnitude, direction, placed: false })
    }
}

impl Anomaly for Obstacle {
    /// The obstacle appears once, on the forearm's path, just ahead of where it is going.
    fn world(&mut self, now: Moment, world: &mut WorldEdit<'_, '_>) {
        if self.placed || !now.active() {
            return;
        }
        let (ids, data) = (world.ids, &mut *world.data);
        let forearm = Vector3::from(data.geom_xpos()[ids.forearm_geom]);
        let v = data.object_velocity(MjtObjBase::mjOBJ_GEOM, ids.forearm_geom, false);
        let mut heading = Vector3::new(v[3], v[4], v[5]);
        if heading.norm() < 1e-3 {
            heading = Vector3::x();
        }
        let heading = (heading.normalize() + Vector3::from(self.direction) * 0.3).normalize();
        let distance = data.model().geom_size()[ids.forearm_geom][0] + OBSTACLE_HALF_M - self.intrusion_m;
        data.mocap_pos_mut()[ids.obstacle_mocap] = (forearm + heading * distance).into();
        self.placed = true;
    }
}
