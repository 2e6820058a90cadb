//! Nuisance cues as detectors: what an execution's length, the start of its feeding
//! window and its initial values say about its label. A benchmark whose labels leak
//! through them rewards detectors for the wrong thing; each AUC should be near 0.5.
//!
//! Each cue is scored as it is, over all executions, with no sign or channel chosen:
//! choosing by leave-one-person-out pushes a cue that carries nothing *below* 0.5 (a
//! fold's training participants lean the opposite way to the one held out), which would
//! hide a leak as well as invent one.

use super::selection::Table;
use feedlab_dataset::Execution;
use feedlab_dataset::channels::SIGNALS;

/// The cue families.
pub const FAMILIES: [&str; 4] = ["execution_duration_s", "feeding_window_samples", "feeding_start_s", "initial_value"];

/// The cues of one family.
pub fn table(executions: &[Execution], family: &str) -> Table {
    match family {
        "execution_duration_s" => one(family, executions, |e| match (e.samples.first(), e.samples.last()) {
            (Some(a), Some(b)) => b.time_s - a.time_s,
            _ => f64::NAN,
        }),
        "feeding_window_samples" => one(family, executions, |e| e.feeding_window().count() as f64),
        "feeding_start_s" => one(family, executions, |e| e.feeding_window().next().map_or(f64::NAN, |s| s.time_s)),
        _ => Table {
            names: SIGNALS.iter().map(|c| format!("initial({})", c.name)).collect(),
            values: executions
                .iter()
                .map(|e| e.feeding_window().next().map_or(vec![f64::NAN; SIGNALS.len()], |s| s.signals.to_vec()))
                .collect(),
        },
    }
}

fn one(name: &str, executions: &[Execution], f: impl Fn(&Execution) -> f64) -> Table {
    Table { names: vec![name.to_string()], values: executions.iter().map(|e| vec![f(e)]).collect() }
}
