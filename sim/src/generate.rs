//! Generating a scenario's executions on several threads, identically whatever the
//! thread count: every execution has its own random stream and its own MuJoCo data.

use crate::error::SimError;
use crate::execution::{self, ArmStart, Observer, Simulated, TaskTiming};
use crate::population::ExecutionSpec;
use crate::population::Population;
use crate::scenario::Scenario;
use crate::scene::Scene;
use crate::session_starts::{NoStart, SessionStarts};
use feedlab_dataset::{Execution, Manifest, Source};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, mpsc};

/// Makes the observer of one execution, if it is to be observed.
pub type ObserverFactory<'a> = dyn Fn(&ExecutionSpec) -> Option<Box<dyn Observer + Send>> + Sync + 'a;

/// Simulates every execution of `scenario` on `jobs` threads, calling `progress` with
/// the number finished so far. Results are in execution-id order.
pub fn run(scenario: &Scenario, scene: &Scene, jobs: usize, progress: &(dyn Fn(usize) + Sync)) -> Result<Vec<Execution>, SimError> {
    let population = Population::new(scenario);
    let ids: Vec<usize> = (0..population.len()).collect();
    let mut out = Vec::with_capacity(ids.len());
    stream(&population, &ids, scene, jobs, progress, &|_| None, &mut |e| {
        out.push(e);
        Ok::<(), SimError>(())
    })?;
    Ok(out)
}

/// Simulates the executions `ids` of `population` on `jobs` threads and hands each to
/// `sink` in the order of `ids`, as soon as it and those before it are done, so a caller
/// can write them as they come: at most a few executions per thread are held at once,
/// however many there are.
/// Each execution is shown to the observer `observe` makes for it. The first error (of a
/// simulation or of `sink`) stops the run and is returned.
pub fn stream<E: From<SimError>>(
    population: &Population,
    ids: &[usize],
    scene: &Scene,
    jobs: usize,
    progress: &(dyn Fn(usize) + Sync),
    observe: &ObserverFactory<'_>,
    sink: &mut dyn FnMut(Execution) -> Result<(), E>,
) -> Result<(), E> {
    let jobs = jobs.clamp(1, ids.len().max(1));
    // How far ahead of the next execution to hand over the workers may run.
    let window = 4 * jobs;
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let handed = (Mutex::new(0usize), Condvar::new());
    let (tx, rx) = mpsc::channel::<(usize, Result<Execution, SimError>)>();
    let starts = SessionStarts::new(population, scene, ids);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            let (tx, next, stop, handed, starts) = (tx.clone(), &next, &stop, &handed, &starts);
            s.spawn(move || {
                let _guard = StopOnPanic(stop, &handed.1);
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&id) = ids.get(i) else { break };
                    let mut count = handed.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                    while i >= *count + window && !stop.load(Ordering::Relaxed) {
                        count = handed.1.wait(count).unwrap_or_else(std::sync::PoisonError::into_inner);
                    }
                    drop(count);
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let result = match starts.start_of(id, stop) {
                        Ok(start) => simulate_recorded(population, id, scene, start, observe),
                        Err(NoStart::Stopped) => break,
                        Err(NoStart::Failed(e)) => Err(e),
                    };
                    starts.finished(id, result.as_ref().ok().map(|s| s.end));
                    let result = result.map(|s| s.execution);
                    if tx.send((i, result)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let result = hand_over(&rx, &handed, progress, sink);
        // Stops the workers (after their current execution) on an error, and wakes any
        // that wait for room.
        stop.store(true, Ordering::Relaxed);
        handed.1.notify_all();
        drop(rx);
        result
    })
}

/// Simulates execution `id` of `population` from `start`, shown to the observer `observe`
/// makes for it.
fn simulate_recorded(
    population: &Population,
    id: usize,
    scene: &Scene,
    start: ArmStart,
    observe: &ObserverFactory<'_>,
) -> Result<Simulated, SimError> {
    let spec = population.spec(id);
    let mut observer = observe(&spec);
    simulate_caught(scene, &spec, start, observer.as_mut().map(|o| o.as_mut() as &mut dyn Observer))
}

/// Simulates `spec` from `start`; a panic is this execution's error, named, not the end
/// of the process.
pub(crate) fn simulate_caught(
    scene: &Scene,
    spec: &ExecutionSpec,
    start: ArmStart,
    observer: Option<&mut dyn Observer>,
) -> Result<Simulated, SimError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        execution::simulate_from(scene, spec, &TaskTiming::default(), start, observer)
    }))
    .unwrap_or_else(|panic| Err(panicked(spec.execution_id, panic.as_ref())))
}

/// Simulates execution `id` of `population` as its dataset holds it (a planning robot's
/// later executions of a session start where the previous one ended: those are simulated
/// first), showing each sample to `observer`.
pub fn simulate_one(population: &Population, id: usize, scene: &Scene, observer: Option<&mut dyn Observer>) -> Result<Execution, SimError> {
    let starts = SessionStarts::new(population, scene, &[]);
    let start = match starts.start_of(id, &AtomicBool::new(false)) {
        Ok(start) => start,
        Err(NoStart::Failed(e)) => return Err(e),
        // Nothing stops a run of one.
        Err(NoStart::Stopped) => ArmStart::Home,
    };
    let spec = population.spec(id);
    Ok(execution::simulate_from(scene, &spec, &TaskTiming::default(), start, observer)?.execution)
}

/// The error of an execution whose simulation panicked.
fn panicked(execution_id: u32, panic: &(dyn std::any::Any + Send)) -> SimError {
    let message = feedlab_dataset::panic_message(panic).unwrap_or_else(|| "no message".into());
    SimError::Panicked { execution_id, message }
}

/// Stops the other workers when a worker panics (the scope then re-raises the panic);
/// otherwise they would wait for an execution that never comes.
struct StopOnPanic<'a>(&'a AtomicBool, &'a Condvar);

impl Drop for StopOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Relaxed);
            self.1.notify_all();
        }
    }
}

/// Receives the workers' executions and passes them to `sink` in order.
fn hand_over<E: From<SimError>>(
    rx: &mpsc::Receiver<(usize, Result<Execution, SimError>)>,
    handed: &(Mutex<usize>, Condvar),
    progress: &(dyn Fn(usize) + Sync),
    sink: &mut dyn FnMut(Execution) -> Result<(), E>,
) -> Result<(), E> {
    let mut waiting = BTreeMap::new();
    let mut wanted = 0;
    for (i, result) in rx {
        waiting.insert(i, result);
        while let Some(result) = waiting.remove(&wanted) {
            sink(result?)?;
            wanted += 1;
            progress(wanted);
            *handed.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = wanted;
            handed.1.notify_all();
        }
    }
    Ok(())
}

/// The manifest's record of where a generated dataset came from.
pub fn source(scenario: &Scenario) -> Source {
    Source {
        scenario: scenario.file.name.clone(),
        scenario_toml: scenario.text.clone(),
        seed: scenario.file.seed,
        scenario_path: scenario.path.display().to_string(),
        generator: format!("feedlab-sim {}", env!("CARGO_PKG_VERSION")),
        mujoco_version: crate::MUJOCO_VERSION.to_string(),
    }
}

/// A manifest for generated executions.
pub fn manifest(scenario: &Scenario, executions: &[Execution]) -> Manifest {
    Manifest::new(source(scenario), executions)
}
