//! When a drawn anomaly is under way.

/// Onset and end of an anomaly, seconds from the start of the execution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Onset, s.
    pub onset_s: f64,
    /// End, s (the end of the execution for lasting anomalies).
    pub end_s: f64,
}

impl Window {
    /// Whether the anomaly is under way at `t_s`.
    pub fn active(&self, t_s: f64) -> bool {
        t_s >= self.onset_s && t_s < self.end_s
    }

    /// A smooth 0 → 1 → 0 envelope over the window with `ramp_s` ramps.
    pub fn envelope(&self, t_s: f64, ramp_s: f64) -> f64 {
        if !self.active(t_s) {
            return 0.0;
        }
        let up = ((t_s - self.onset_s) / ramp_s).clamp(0.0, 1.0);
        let down = ((self.end_s - t_s) / ramp_s).clamp(0.0, 1.0);
        let s = up.min(down);
        s * s * (3.0 - 2.0 * s)
    }
}

/// How long a type's anomalies last.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Span {
    /// The drawn onset and duration, timed from the feeding motion's start.
    Drawn,
    /// From the drawn onset to the end of the run.
    ToEndOfRun,
    /// The whole run (a condition of the scene, not an event: it does not move with the
    /// robot's plan).
    WholeRun,
}

/// A moment of the run as an anomaly's hook sees it: the time and the anomaly's window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moment {
    /// Seconds from the start of the execution.
    pub t_s: f64,
    /// When the anomaly is under way.
    pub window: Window,
}

impl Moment {
    /// Whether the anomaly is under way.
    pub fn active(&self) -> bool {
        self.window.active(self.t_s)
    }

    /// The window's smooth envelope now, with `ramp_s` ramps.
    pub fn envelope(&self, ramp_s: f64) -> f64 {
        self.window.envelope(self.t_s, ramp_s)
    }
}
