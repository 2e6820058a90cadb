//! The 20 Hz logger: each sample's 17 signals, the execution's diagnostics, the side
//! channel that sees every sample, and the finished [`Execution`].

use super::Observer;
use super::SampleView;
use super::world::{UtensilContact, World};
use crate::error::SimError;
use crate::ik::site_rotation;
use feedlab_dataset::channels::N_SIGNALS;
use feedlab_dataset::{Execution, ExecutionInfo, Label, Phase, Sample, features};
use nalgebra::{Isometry3, Point3, Vector3};
use std::collections::BTreeMap;

/// Running record of facts about the execution that are not signals.
#[derive(Debug)]
pub struct Diagnostics {
    min_tip_mouth_m: f64,
    max_contact_n: f64,
    lip_contact: bool,
    max_ik_residual_m: f64,
}

/// The samples and diagnostics of one execution so far.
pub struct Recorder {
    execution_id: u32,
    world_from_base: Isometry3<f64>,
    nominal_mouth_m: Vector3<f64>,
    samples: Vec<Sample>,
    diag: Diagnostics,
}

impl Recorder {
    /// A recorder for `execution_id`, logging positions in the arm's base frame, with the
    /// IK residual of settling on the start pose, m.
    pub fn new(
        execution_id: u32,
        world_from_base: Isometry3<f64>,
        nominal_mouth_m: Vector3<f64>,
        settle_residual_m: f64,
        capacity: usize,
    ) -> Self {
        let diag =
            Diagnostics { min_tip_mouth_m: f64::INFINITY, max_contact_n: 0.0, lip_contact: false, max_ik_residual_m: settle_residual_m };
        Recorder { execution_id, world_from_base, nominal_mouth_m, samples: Vec::with_capacity(capacity), diag }
    }

    /// Notes a control tick's IK residual, m.
    pub fn ik_residual(&mut self, residual_m: Option<f64>) {
        if let Some(r) = residual_m {
            self.diag.max_ik_residual_m = self.diag.max_ik_residual_m.max(r);
        }
    }

    /// Notes a control tick's contacts, and during the feeding motion how near the tip came.
    pub fn contacts(&mut self, contact: UtensilContact, phase: Phase, tip_to_mouth_m: f64) {
        self.diag.max_contact_n = self.diag.max_contact_n.max(contact.total_n);
        if phase.is_feeding() {
            self.diag.min_tip_mouth_m = self.diag.min_tip_mouth_m.min(tip_to_mouth_m);
            self.diag.lip_contact |= contact.lips;
        }
    }

    /// The signals the ideal sensors give now with `sound` and the robot's mouth estimate.
    pub fn ideal_signals(&self, world: &World<'_>, sound: f64, estimate_m: Option<Vector3<f64>>) -> [f64; N_SIGNALS] {
        let in_base = |p: Vector3<f64>| self.world_from_base.inverse_transform_point(&Point3::from(p)).coords;
        world.signals(sound, in_base(world.tip_m()), in_base(estimate_m.unwrap_or(self.nominal_mouth_m)))
    }

    /// Records a sample at `t_s` in `phase`, showing it to `observer`.
    pub fn record<'o>(
        &mut self,
        t_s: f64,
        phase: Phase,
        signals: [f64; N_SIGNALS],
        world: &World<'_>,
        estimate_m: Option<Vector3<f64>>,
        observer: Option<&mut (dyn Observer + 'o)>,
    ) -> Result<(), SimError> {
        if let Some(bad) = signals.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Diverged {
                execution_id: self.execution_id,
                time_s: t_s,
                what: format!("signal {} is {}", feedlab_dataset::channels::SIGNALS[bad].name, signals[bad]),
            });
        }
        self.samples.push(Sample { time_s: t_s, phase, signals, features: None });
        if let (Some(observer), Some(sample)) = (observer, self.samples.last()) {
            let sensor = site_rotation(&world.data.site_xmat()[world.ids.ft_site]);
            let force_world = sensor * Vector3::new(signals[1], signals[2], signals[3]);
            observer.sample(&SampleView {
                sample,
                data: &world.data,
                ids: &world.ids,
                true_mouth_m: world.mouth_m().into(),
                estimate_m: estimate_m.unwrap_or(self.nominal_mouth_m).into(),
                ft_force_world_n: force_world.into(),
            });
        }
        Ok(())
    }

    /// The finished execution: the features over the feeding window, the diagnostics and
    /// `label`.
    pub fn finish(mut self, world: &World<'_>, mut info: ExecutionInfo, behaviour: BTreeMap<String, f64>, label: Label) -> Execution {
        add_features(&mut self.samples);
        let warnings: i32 = world.data.warning().iter().map(|w| w.number).sum();
        info.min_tip_mouth_distance_m = self.diag.min_tip_mouth_m;
        info.max_contact_force_n = self.diag.max_contact_n;
        info.lip_contact = self.diag.lip_contact;
        info.max_ik_residual_m = self.diag.max_ik_residual_m;
        info.mujoco_warnings = warnings.max(0) as u32;
        info.behaviour = behaviour;
        Execution { info, label, samples: self.samples }
    }
}

/// Fills in the 4 features over the feeding window.
fn add_features(samples: &mut [Sample]) {
    let window: Vec<usize> = (0..samples.len()).filter(|&i| samples[i].phase.is_feeding()).collect();
    let times: Vec<f64> = window.iter().map(|&i| samples[i].time_s).collect();
    let signals: Vec<[f64; N_SIGNALS]> = window.iter().map(|&i| samples[i].signals).collect();
    for (&i, f) in window.iter().zip(features::compute(&times, &signals)) {
        samples[i].features = Some(f);
    }
}
