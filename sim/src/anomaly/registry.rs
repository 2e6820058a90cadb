//! The registered anomaly types: the study's 12 in the paper's order, then any a program
//! adds. A set without a type list cycles through the 12 only, so registering a type
//! never changes a scenario that does not name it.

use super::{Anomaly, AnomalyRanges, AnomalyType, DrawContext, Moment, Span, Window, draw_in};
use crate::error::SimError;
use crate::realism::AnomalyMagnitudes;
use rand_chacha::ChaCha8Rng;
use std::sync::RwLock;

/// A registered anomaly type (compared, ordered and printed by its name's place in the
/// registry and its name).
#[derive(Clone, Copy)]
pub struct AnomalyKind(&'static dyn AnomalyType);

impl AnomalyKind {
    /// The type's name.
    pub fn name(self) -> &'static str {
        self.0.name()
    }

    /// What `magnitude` means for this type, with its unit.
    pub fn magnitude_meaning(self) -> &'static str {
        self.0.magnitude_meaning()
    }

    /// Default ranges of the ideal simulator, every anomaly gross.
    pub fn default_ranges(self) -> AnomalyRanges {
        self.0.ranges(AnomalyMagnitudes::Gross)
    }

    /// Default ranges under `magnitudes`.
    pub fn ranges(self, magnitudes: AnomalyMagnitudes) -> AnomalyRanges {
        self.0.ranges(magnitudes)
    }

    /// Looks a type up by name among the registered ones.
    pub fn parse(name: &str) -> Option<AnomalyKind> {
        lookup(name)
    }

    /// Draws one anomaly from `ranges`: its onset, duration and magnitude, then the type's own values.
    pub fn draw(self, ranges: &AnomalyRanges, at: &DrawContext, rng: &mut ChaCha8Rng) -> Drawn {
        let onset_rel = draw_in(rng, ranges.onset_s);
        let duration = draw_in(rng, ranges.duration_s);
        let magnitude = draw_in(rng, ranges.magnitude);
        let onset_s = at.feeding_start_s + onset_rel;
        let window = match self.0.span() {
            Span::Drawn => Window { onset_s, end_s: (onset_s + duration).min(at.end_of_run_s) },
            Span::ToEndOfRun => Window { onset_s, end_s: at.end_of_run_s },
            Span::WholeRun => Window { onset_s: 0.0, end_s: at.end_of_run_s },
        };
        Drawn { kind: self, magnitude, window, anomaly: self.0.draw(magnitude, at, rng) }
    }

    /// How long its anomalies last.
    pub fn span(self) -> Span {
        self.0.span()
    }
}

/// A drawn anomaly with its type and magnitude.
pub struct Drawn {
    /// The type.
    pub kind: AnomalyKind,
    /// The drawn magnitude.
    pub magnitude: f64,
    /// When it is under way.
    pub window: Window,
    /// The anomaly's hooks.
    pub anomaly: Box<dyn Anomaly>,
}

impl Drawn {
    /// `t_s` as the anomaly's hooks see it.
    pub fn at(&self, t_s: f64) -> Moment {
        Moment { t_s, window: self.window }
    }

    /// Moves it: the feeding motion it was timed from starts `by_s` later than drawn
    /// against (a condition of the whole run stays).
    pub fn retime(&mut self, by_s: f64) {
        if self.kind.span() != Span::WholeRun {
            self.window.onset_s += by_s;
            self.window.end_s += by_s;
        }
    }

    /// Ends it by `end_of_run_s` (for runs whose end was not known at the draw).
    pub fn finish(&mut self, end_of_run_s: f64) {
        self.window.end_s = match self.kind.span() {
            Span::Drawn => self.window.end_s.min(end_of_run_s),
            Span::ToEndOfRun | Span::WholeRun => end_of_run_s,
        };
    }
}

impl PartialEq for AnomalyKind {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}

impl Eq for AnomalyKind {}

impl PartialOrd for AnomalyKind {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for AnomalyKind {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        let place = |k: &AnomalyKind| registered().iter().position(|r| r == k);
        (place(self), self.name()).cmp(&(place(other), other.name()))
    }
}

impl std::hash::Hash for AnomalyKind {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.name().hash(state);
    }
}

impl std::fmt::Debug for AnomalyKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

static BUILTIN: [&dyn AnomalyType; 12] = [
    &super::touch_by_user::TouchByUser,
    &super::aggressive_eating::AggressiveEating,
    &super::utensil_collision_by_user::UtensilCollisionByUser,
    &super::sound_from_user::SoundFromUser,
    &super::face_occlusion::FaceOcclusion,
    &super::utensil_miss_by_user::UtensilMissByUser,
    &super::unreachable_location::UnreachableLocation,
    &super::environmental_collision::EnvironmentalCollision,
    &super::environmental_noise::EnvironmentalNoise,
    &super::system_fault_offset::UTENSIL_MISS_BY_SYSTEM_FAULT,
    &super::system_fault_offset::UTENSIL_COLLISION_BY_SYSTEM_FAULT,
    &super::system_freeze::SystemFreeze,
];

/// Types a program registered, after the built-in ones.
static ADDED: RwLock<Vec<AnomalyKind>> = RwLock::new(Vec::new());

/// The study's 12 types, in the paper's order: what a set without a type list cycles through.
pub fn builtin() -> Vec<AnomalyKind> {
    BUILTIN.iter().map(|t| AnomalyKind(*t)).collect()
}

/// Every registered type: the 12, then the added ones in the order they were added.
pub fn registered() -> Vec<AnomalyKind> {
    let added = ADDED.read().unwrap_or_else(std::sync::PoisonError::into_inner);
    builtin().into_iter().chain(added.iter().copied()).collect()
}

/// The registered type named `name`.
pub fn lookup(name: &str) -> Option<AnomalyKind> {
    registered().into_iter().find(|k| k.name() == name)
}

/// Adds a type, which scenarios may then name. Refused if its name is taken.
pub fn register(anomaly_type: &'static dyn AnomalyType) -> Result<AnomalyKind, SimError> {
    let mut added = ADDED.write().unwrap_or_else(std::sync::PoisonError::into_inner);
    let name = anomaly_type.name();
    if BUILTIN.iter().any(|t| t.name() == name) || added.iter().any(|k| k.name() == name) {
        return Err(SimError::AnomalyNameTaken { name: name.to_string() });
    }
    let kind = AnomalyKind(anomaly_type);
    added.push(kind);
    Ok(kind)
}
