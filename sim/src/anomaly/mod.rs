//! Anomaly types. Each type is one file: it draws its onset, duration and size, and the
//! drawn anomaly acts through the execution's named hooks (the seat, the person's
//! commands, the props in the world, forces on the spoon, the camera, the sounds, the
//! robot's own loop), each doing nothing unless the type overrides it.
//!
//! The 12 types of the study's fault tree are registered in the paper's order; a program
//! adds its own with [`register`] (see `sim/examples/custom_anomaly.rs`). Every draw and
//! every random effect of an anomaly comes from the execution's own anomaly stream, so an
//! execution with an anomaly is identical to the same execution without it until the onset.

mod aggressive_eating;
mod draws;
mod environmental_collision;
mod environmental_noise;
mod face_occlusion;
mod ranges;
mod registry;
mod sound_from_user;
mod system_fault_offset;
mod system_freeze;
mod touch_by_user;
mod unreachable_location;
mod utensil_collision_by_user;
mod utensil_miss_by_user;
mod window;

pub use draws::{draw_in, normal, sign, unit};
pub use ranges::{AnomalyOverrides, AnomalyRanges};
pub use registry::{AnomalyKind, Drawn, builtin, lookup, register, registered};
pub use window::{Moment, Span, Window};

use crate::microphone::Sound;
use crate::realism::AnomalyMagnitudes;
use crate::scenario::Range;
use crate::scene::SceneIds;
use mujoco_rs::prelude::*;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// What an anomaly's draw is anchored to.
#[derive(Debug, Clone, Copy)]
pub struct DrawContext {
    /// When the feeding motion (the approach) is planned to start, s.
    pub feeding_start_s: f64,
    /// When the run ends, s (infinite while a planning robot has not decided).
    pub end_of_run_s: f64,
}

/// The world as an anomaly may change it at a hook: the simulation state and the
/// scene's ids (world-side only: the robot never sees this).
pub struct WorldEdit<'a, 'm> {
    /// The simulation state.
    pub data: &'a mut MjData<&'m MjModel>,
    /// The scene's ids.
    pub ids: &'a SceneIds,
}

/// A type of anomaly: its name, its ranges, and how to draw one.
pub trait AnomalyType: Send + Sync {
    /// The name used in scenarios and in the `anomaly_type` column.
    fn name(&self) -> &'static str;
    /// What `magnitude` means, with its unit (`"unused"` when it means nothing).
    fn magnitude_meaning(&self) -> &'static str;
    /// The ideal simulator's ranges, every anomaly gross: onset in seconds after the start
    /// of the feeding motion, duration in seconds, and the magnitude.
    fn gross_ranges(&self) -> AnomalyRanges;
    /// The smallest magnitude of the graded ranges: where the signature is comparable to
    /// nominal variation.
    fn graded_magnitude_lo(&self) -> f64;
    /// The ranges under `magnitudes`: graded ranges keep the gross ones' upper bounds and
    /// reach down to [`AnomalyType::graded_magnitude_lo`].
    fn ranges(&self, magnitudes: AnomalyMagnitudes) -> AnomalyRanges {
        let gross = self.gross_ranges();
        match magnitudes {
            AnomalyMagnitudes::Gross => gross,
            AnomalyMagnitudes::Graded => {
                AnomalyRanges { magnitude: Range { lo: self.graded_magnitude_lo(), hi: gross.magnitude.hi }, ..gross }
            }
        }
    }
    /// How long its anomalies last: the drawn window unless said otherwise.
    fn span(&self) -> Span {
        Span::Drawn
    }
    /// Draws its own values (after the shared onset, duration and `magnitude`) from `rng`.
    fn draw(&self, magnitude: f64, at: &DrawContext, rng: &mut ChaCha8Rng) -> Box<dyn Anomaly>;
}

/// One drawn anomaly of an execution: its own values and how it acts. Its window (when
/// it is under way) is kept for it and handed to every timed hook in a [`Moment`]. Every
/// hook does nothing unless overridden.
pub trait Anomaly: Send {
    /// Its drawn values beyond the magnitude and duration, named, for the label.
    fn params(&self) -> BTreeMap<String, f64> {
        BTreeMap::new()
    }
    /// Extra seat offset of the person, torso frame, m (a scene edit before the run).
    fn seat_offset_m(&self) -> [f64; 3] {
        [0.0; 3]
    }
    /// Error added to the robot's mouth target, m (a fault of the robot's perception).
    fn target_offset_m(&self) -> [f64; 3] {
        [0.0; 3]
    }
    /// Whether the robot's controller is frozen at `now`.
    fn frozen(&self, _now: Moment) -> bool {
        false
    }
    /// Offsets of the person's head targets (x, y, z in m; yaw, pitch, roll in rad).
    fn head_offset(&self, _now: Moment) -> [f64; 6] {
        [0.0; 6]
    }
    /// Lip forces (upper, lower, N) replacing the person's own.
    fn lip_override(&self, _now: Moment) -> Option<[f64; 2]> {
        None
    }
    /// Moves props in the world at the control tick at `now` (a hand, an obstacle).
    fn world(&mut self, _now: Moment, _world: &mut WorldEdit<'_, '_>) {}
    /// Adds forces on bodies before the physics step at `now` (after the food's own).
    fn forces(&mut self, _now: Moment, _world: &mut WorldEdit<'_, '_>) {}
    /// Whether the face is hidden from the camera at `now`, and if the detector locks onto
    /// something else, how far from the mouth (m).
    fn occlusion(&self, _now: Moment) -> Option<Option<[f64; 3]>> {
        None
    }
    /// The sound it makes during the buffer at `now`.
    fn sound(&self, _now: Moment) -> Option<Sound> {
        None
    }
}
