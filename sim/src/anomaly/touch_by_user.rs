//! The person's hand touches or pushes the spoon or the arm.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment, WorldEdit, unit};
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// Radius of the hand capsule in the scene, m.
const HAND_RADIUS_M: f64 = 0.035;

/// The type.
pub struct TouchByUser;

struct Touch {
    push_depth_m: f64,
    direction: [f64; 3],
    touches_arm: bool,
}

impl AnomalyType for TouchByUser {
    fn name(&self) -> &'static str {
        "touch_by_user"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "push_depth_m"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([0.5, 5.0], [0.6, 1.6], [0.004, 0.03])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.001
    }
    fn draw(&self, magnitude: f64, _at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly> {
        // The hand comes from the person's side of the spoon: from below or from the side.
        let side = super::sign(rng);
        let up = rng.random_range(-1.0..=0.3);
        let direction = unit([0.0, side, up]);
        let touches_arm = rng.random::<bool>();
        Box::new(Touch { push_depth_m: magnitude, direction, touches_arm })
    }
}

impl Anomaly for Touch {
    fn params(&self) -> BTreeMap<String, f64> {
        BTreeMap::from([("touches_arm".to_string(), if self.touches_arm { 1.0 } else { 0.0 })])
    }
    /// The hand closes in on the spoon's handle (or the forearm), aims the push depth into
    /// it (pressing with the hand's stiffness), and withdraws to the lap.
    fn world(&mut self, now: Moment, world: &mut WorldEdit<'_, '_>) {
        let (ids, data) = (world.ids, &mut *world.data);
        let target_geom = if self.touches_arm { ids.forearm_geom } else { ids.utensil_geoms[0] };
        let target_radius = data.model().geom_size()[target_geom][0];
        let e = now.envelope(0.3);
        let rest = Vector3::from(ids.hand_rest_m);
        let goal = if e > 0.0 {
            let target = Vector3::from(data.geom_xpos()[target_geom]);
            let gap = HAND_RADIUS_M + target_radius - self.push_depth_m;
            let at_target = target + Vector3::from(self.direction) * gap;
            rest + (at_target - rest) * e
        } else {
            rest
        };
        let ctrl = data.ctrl_mut();
        for (a, v) in ids.hand_actuators.iter().zip((goal - rest).iter()) {
            ctrl[*a] = *v;
        }
    }
}
