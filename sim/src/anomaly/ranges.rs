//! The ranges an anomaly is drawn from, and a scenario's overrides of them.

use super::AnomalyKind;
use crate::realism::AnomalyMagnitudes;
use crate::scenario::Range;
use serde::Deserialize;

/// Ranges an anomaly is drawn from; a scenario's `[anomaly.NAME]` table overrides the
/// type's defaults key by key.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnomalyRanges {
    /// Onset after the start of the feeding motion, s.
    pub onset_s: Range,
    /// Duration, s (0: lasts to the end of the execution, where the type says so).
    pub duration_s: Range,
    /// Size of the anomaly, in the unit of its type's `magnitude_meaning`.
    pub magnitude: Range,
}

impl AnomalyRanges {
    /// Ranges from (lo, hi) pairs of onset, duration and magnitude.
    pub fn of(onset_s: [f64; 2], duration_s: [f64; 2], magnitude: [f64; 2]) -> Self {
        let r = |[lo, hi]: [f64; 2]| Range { lo, hi };
        AnomalyRanges { onset_s: r(onset_s), duration_s: r(duration_s), magnitude: r(magnitude) }
    }
}

/// Partial overrides of [`AnomalyRanges`] as a scenario writes them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnomalyOverrides {
    /// Onset range override.
    pub onset_s: Option<Range>,
    /// Duration range override.
    pub duration_s: Option<Range>,
    /// Magnitude range override.
    pub magnitude: Option<Range>,
}

impl AnomalyOverrides {
    /// The defaults of `kind` under `magnitudes` with these overrides applied.
    pub fn apply(&self, kind: AnomalyKind, magnitudes: AnomalyMagnitudes) -> AnomalyRanges {
        let d = kind.ranges(magnitudes);
        AnomalyRanges {
            onset_s: self.onset_s.unwrap_or(d.onset_s),
            duration_s: self.duration_s.unwrap_or(d.duration_s),
            magnitude: self.magnitude.unwrap_or(d.magnitude),
        }
    }
}
