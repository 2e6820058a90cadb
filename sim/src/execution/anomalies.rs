//! The anomaly of an execution (if any) at the pipeline's hook points: the seat, the
//! person's commands, the props and forces in the world, the camera's view, the sounds,
//! and the faults of the robot's own loop. Each hook asks the drawn anomaly, whose type
//! decides what it does (sim/src/anomaly/).

use super::world::World;
use crate::anomaly::{Drawn, WorldEdit};
use crate::controller::Faults;
use crate::microphone::Sound;
use feedlab_dataset::Label;
use nalgebra::Vector3;

/// The execution's anomaly, or none.
pub struct Anomalies {
    drawn: Option<Drawn>,
}

impl Anomalies {
    /// The hooks of `drawn`.
    pub fn new(drawn: Option<Drawn>) -> Self {
        Anomalies { drawn }
    }

    /// Extra seat offset of the person, m.
    pub fn seat_offset_m(&self) -> [f64; 3] {
        self.drawn.as_ref().map_or([0.0; 3], |d| d.anomaly.seat_offset_m())
    }

    /// Changes the person's head and lip commands at `t_s`.
    pub fn person(&self, t_s: f64, head: &mut [f64; 6], lips: &mut [f64; 2]) {
        let Some(d) = &self.drawn else { return };
        for (h, o) in head.iter_mut().zip(d.anomaly.head_offset(d.at(t_s))) {
            *h += o;
        }
        if let Some(bite) = d.anomaly.lip_override(d.at(t_s)) {
            *lips = bite;
        }
    }

    /// Moves props in the world at the control tick at `t_s`.
    pub fn world(&mut self, t_s: f64, world: &mut World<'_>) {
        if let Some(d) = &mut self.drawn {
            let now = d.at(t_s);
            d.anomaly.world(now, &mut WorldEdit { data: &mut world.data, ids: &world.ids });
        }
    }

    /// Adds the anomaly's forces before the physics step at `t_s`.
    pub fn forces(&mut self, t_s: f64, world: &mut World<'_>) {
        if let Some(d) = &mut self.drawn {
            let now = d.at(t_s);
            d.anomaly.forces(now, &mut WorldEdit { data: &mut world.data, ids: &world.ids });
        }
    }

    /// Whether the face is occluded at `t_s`, and if the estimate jumps, by how much (m).
    pub fn occlusion(&self, t_s: f64) -> Option<Option<Vector3<f64>>> {
        self.drawn.as_ref().and_then(|d| d.anomaly.occlusion(d.at(t_s))).map(|jump| jump.map(Vector3::from))
    }

    /// Adds the anomaly's sounds during the buffer at `t_s`.
    pub fn sounds(&self, t_s: f64, out: &mut Vec<Sound>) {
        out.extend(self.drawn.as_ref().and_then(|d| d.anomaly.sound(d.at(t_s))));
    }

    /// Ends the anomaly by the end of the run (for runs whose end was not known when it was drawn).
    pub fn finish(&mut self, end_of_run_s: f64) {
        if let Some(d) = &mut self.drawn {
            d.finish(end_of_run_s);
        }
    }

    /// The execution's label: the type, its window, its magnitude under the type's name
    /// for it, its duration and the type's own drawn values.
    pub fn label(&self) -> Label {
        let Some(d) = &self.drawn else {
            return Label::default();
        };
        let w = d.window;
        let mut params = d.anomaly.params();
        if d.kind.magnitude_meaning() != "unused" {
            params.insert(d.kind.magnitude_meaning().to_string(), d.magnitude);
        }
        params.insert("duration_s".into(), w.end_s - w.onset_s);
        Label { anomaly_type: Some(d.kind.name().to_string()), onset_s: Some(w.onset_s), end_s: Some(w.end_s), params }
    }
}

impl Faults for Anomalies {
    fn frozen(&self, t_s: f64) -> bool {
        self.drawn.as_ref().is_some_and(|d| d.anomaly.frozen(d.at(t_s)))
    }

    fn target_offset_m(&self) -> [f64; 3] {
        self.drawn.as_ref().map_or([0.0; 3], |d| d.anomaly.target_offset_m())
    }

    fn feeding_moved(&mut self, by_s: f64) {
        if let Some(d) = &mut self.drawn {
            d.retime(by_s);
        }
    }
}
