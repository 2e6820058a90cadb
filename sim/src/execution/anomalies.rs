//! The anomaly of an execution (if any) at the pipeline's hook points: the seat, the
//! person's commands, the props in the world, the camera's view, the sounds, and the
//! faults of the robot's own loop.

use super::world::World;
use crate::anomaly::{AnomalyKind, Injection};
use crate::controller::Faults;
use crate::microphone::Sound;
use feedlab_dataset::Label;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use nalgebra::Vector3;

/// Radius of the hand capsule in the scene, m.
const HAND_RADIUS_M: f64 = 0.035;
/// Half size of the obstacle box in the scene, m.
const OBSTACLE_HALF_M: f64 = 0.05;

/// The execution's injection, or none.
#[derive(Debug)]
pub struct Anomalies {
    injection: Option<Injection>,
    obstacle_placed: bool,
}

impl Anomalies {
    /// The hooks of `injection`.
    pub fn new(injection: Option<Injection>) -> Self {
        Anomalies {
            injection,
            obstacle_placed: false,
        }
    }

    /// Extra seat offset of the person, m.
    pub fn seat_offset_m(&self) -> [f64; 3] {
        self.injection
            .as_ref()
            .map_or([0.0; 3], Injection::seat_offset_m)
    }

    /// Changes the person's head and lip commands at `t_s`.
    pub fn person(&self, t_s: f64, head: &mut [f64; 6], lips: &mut [f64; 2]) {
        let Some(injection) = &self.injection else {
            return;
        };
        for (h, o) in head.iter_mut().zip(injection.head_offset(t_s)) {
            *h += o;
        }
        if let Some(bite) = injection.lip_override(t_s) {
            *lips = bite;
        }
    }

    /// Moves the hand and the obstacle where the anomaly needs them at `t_s`.
    pub fn world(&mut self, t_s: f64, world: &mut World<'_>) {
        let Some(injection) = &self.injection else {
            return;
        };
        match injection.kind {
            AnomalyKind::TouchByUser => touch(injection, t_s, world),
            AnomalyKind::EnvironmentalCollision
                if injection.active(t_s) && !self.obstacle_placed =>
            {
                place_obstacle(injection, world);
                self.obstacle_placed = true;
            }
            _ => {}
        }
    }

    /// Whether the face is occluded at `t_s`, and if the estimate jumps, by how much (m).
    pub fn occlusion(&self, t_s: f64) -> Option<Option<Vector3<f64>>> {
        self.injection
            .as_ref()
            .and_then(|i| i.occlusion(t_s))
            .map(|jump| jump.map(Vector3::from))
    }

    /// Adds the anomaly's sounds during the buffer at `t_s`.
    pub fn sounds(&self, t_s: f64, out: &mut Vec<Sound>) {
        out.extend(self.injection.as_ref().and_then(|i| i.sounds(t_s)));
    }

    /// Ends the anomaly by the end of the run (for runs whose end was not known when it was drawn).
    pub fn finish(&mut self, end_of_run_s: f64) {
        if let Some(injection) = &mut self.injection {
            injection.finish(end_of_run_s);
        }
    }

    /// The execution's label.
    pub fn label(&self) -> Label {
        self.injection
            .as_ref()
            .map_or_else(Label::default, |i| Label {
                anomaly_type: Some(i.kind.name().to_string()),
                onset_s: Some(i.onset_s),
                end_s: Some(i.end_s),
                params: i.params(),
            })
    }
}

impl Faults for Anomalies {
    fn frozen(&self, t_s: f64) -> bool {
        self.injection.as_ref().is_some_and(|i| i.freezes(t_s))
    }

    fn target_offset_m(&self) -> [f64; 3] {
        self.injection
            .as_ref()
            .map_or([0.0; 3], Injection::target_offset)
    }

    fn feeding_moved(&mut self, by_s: f64) {
        if let Some(injection) = &mut self.injection {
            injection.delay(by_s);
        }
    }
}

/// The hand closes in on the spoon's handle (or the forearm) from the person's side,
/// aims `magnitude` into it (pressing with the hand's stiffness), and withdraws to the lap.
fn touch(injection: &Injection, t_s: f64, world: &mut World<'_>) {
    let ids = &world.ids;
    let data = &mut world.data;
    let target_geom = if injection.extra > 0.5 {
        ids.forearm_geom
    } else {
        ids.utensil_geoms[0]
    };
    let target_radius = data.model().geom_size()[target_geom][0];
    let e = injection.envelope(t_s, 0.3);
    let rest = Vector3::from(ids.hand_rest_m);
    let goal = if e > 0.0 {
        let target = Vector3::from(data.geom_xpos()[target_geom]);
        let gap = HAND_RADIUS_M + target_radius - injection.magnitude;
        let at_target = target + Vector3::from(injection.direction) * gap;
        rest + (at_target - rest) * e
    } else {
        rest
    };
    let ctrl = data.ctrl_mut();
    for (a, v) in ids.hand_actuators.iter().zip((goal - rest).iter()) {
        ctrl[*a] = *v;
    }
}

/// An obstacle appears on the forearm's path, just ahead of where it is going.
fn place_obstacle(injection: &Injection, world: &mut World<'_>) {
    let ids = &world.ids;
    let data = &mut world.data;
    let forearm = Vector3::from(data.geom_xpos()[ids.forearm_geom]);
    let v = data.object_velocity(MjtObjBase::mjOBJ_GEOM, ids.forearm_geom, false);
    let mut heading = Vector3::new(v[3], v[4], v[5]);
    if heading.norm() < 1e-3 {
        heading = Vector3::x();
    }
    let heading = heading.normalize() + Vector3::from(injection.direction) * 0.3;
    let heading = heading.normalize();
    let distance =
        data.model().geom_size()[ids.forearm_geom][0] + OBSTACLE_HALF_M - injection.magnitude;
    data.mocap_pos_mut()[ids.obstacle_mocap] = (forearm + heading * distance).into();
}
