//! Where each execution's arm starts when a planning robot's session carries on from its
//! previous execution. Executions are simulated on several threads (and shards on several
//! machines), yet each start must be the previous execution's true end, so the same seed
//! gives the same bytes however the work is split: a start waits for a predecessor that
//! this run simulates, and simulates (without recording it) one that it does not.

use crate::error::SimError;
use crate::execution::ArmStart;
use crate::generate::simulate_caught;
use crate::population::Population;
use crate::scene::Scene;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::Duration;

/// Why a start is not known.
pub(crate) enum NoStart {
    /// The run is stopping (another execution's error is being reported).
    Stopped,
    /// Simulating a predecessor this run does not record failed.
    Failed(SimError),
}

enum Slot {
    Running,
    Done(ArmStart),
    Failed,
}

/// The arm's end of every execution a run has simulated, shared by its threads.
pub(crate) struct SessionStarts<'a> {
    population: &'a Population<'a>,
    scene: &'a Scene,
    /// Executions this run simulates and records, with their positions in the run (taken
    /// in order): their ends are published by their workers.
    scheduled: BTreeMap<usize, usize>,
    slots: Mutex<BTreeMap<usize, Slot>>,
    changed: Condvar,
}

impl<'a> SessionStarts<'a> {
    /// The starts of a run that records the executions `scheduled` of `population`.
    pub fn new(population: &'a Population<'a>, scene: &'a Scene, scheduled: &[usize]) -> Self {
        SessionStarts {
            population,
            scene,
            scheduled: scheduled.iter().enumerate().map(|(position, &id)| (id, position)).collect(),
            slots: Mutex::new(BTreeMap::new()),
            changed: Condvar::new(),
        }
    }

    /// Where execution `id`'s arm starts.
    pub fn start_of(&self, id: usize, stop: &AtomicBool) -> Result<ArmStart, NoStart> {
        let Some(previous) = self.population.previous_in_session(id) else {
            return Ok(ArmStart::Home);
        };
        let mut slots = self.slots.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            match slots.get(&previous) {
                Some(Slot::Done(end)) => return Ok(*end),
                Some(Slot::Failed) => return Err(NoStart::Stopped),
                Some(Slot::Running) => {}
                None if self.taken_before(previous, id) => {}
                None => {
                    slots.insert(previous, Slot::Running);
                    drop(slots);
                    return self.simulate_unrecorded(previous, stop);
                }
            }
            if stop.load(Ordering::Relaxed) {
                return Err(NoStart::Stopped);
            }
            // Timed, so a stop that nobody announces is still seen.
            slots = self.changed.wait_timeout(slots, Duration::from_millis(50)).unwrap_or_else(PoisonError::into_inner).0;
        }
    }

    /// Whether a worker of this run took `previous` before `id` (positions are taken in
    /// order), so its end will be published.
    fn taken_before(&self, previous: usize, id: usize) -> bool {
        match (self.scheduled.get(&previous), self.scheduled.get(&id)) {
            (Some(p), Some(i)) => p < i,
            _ => false,
        }
    }

    /// Publishes where execution `id` left the arm (`None`: its simulation failed).
    pub fn finished(&self, id: usize, end: Option<ArmStart>) {
        let slot = end.map_or(Slot::Failed, Slot::Done);
        self.slots.lock().unwrap_or_else(PoisonError::into_inner).insert(id, slot);
        self.changed.notify_all();
    }

    /// Simulates `id` only for where it ends (its predecessors as needed).
    fn simulate_unrecorded(&self, id: usize, stop: &AtomicBool) -> Result<ArmStart, NoStart> {
        let result = self.start_of(id, stop).and_then(|start| {
            let spec = self.population.spec(id);
            simulate_caught(self.scene, &spec, start, None).map(|s| s.end).map_err(NoStart::Failed)
        });
        self.finished(id, result.as_ref().ok().copied());
        result
    }
}
