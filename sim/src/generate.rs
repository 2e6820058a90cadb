//! Generating a scenario's executions on several threads, identically whatever the
//! thread count: every execution has its own random stream and its own MuJoCo data.

use crate::error::SimError;
use crate::execution::{self, Observer};
use crate::population::ExecutionSpec;
use crate::population;
use crate::scenario::Scenario;
use crate::scene::Scene;
use feedlab_dataset::{Execution, Manifest, Source};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Makes the observer of one execution, if it is to be observed.
pub type ObserverFactory<'a> = dyn Fn(&ExecutionSpec) -> Option<Box<dyn Observer + Send>> + Sync + 'a;

/// Simulates every execution of `scenario` on `jobs` threads, calling `progress` with
/// the number finished so far. Results are in execution-id order.
pub fn run(
    scenario: &Scenario,
    scene: &Scene,
    jobs: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Execution>, SimError> {
    run_observed(scenario, scene, jobs, progress, &|_| None)
}

/// [`run`], showing each execution's samples to the observer `observe` makes for it.
pub fn run_observed(
    scenario: &Scenario,
    scene: &Scene,
    jobs: usize,
    progress: &(dyn Fn(usize) + Sync),
    observe: &ObserverFactory<'_>,
) -> Result<Vec<Execution>, SimError> {
    let specs = population::executions(scenario);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let jobs = jobs.clamp(1, specs.len().max(1));
    let mut results: Vec<(usize, Result<Execution, SimError>)> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                s.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(spec) = specs.get(i) else { break };
                        let mut observer = observe(spec);
                        let observer = observer.as_mut().map(|o| o.as_mut() as &mut dyn Observer);
                        out.push((i, execution::simulate_with(scene, spec, &execution::TaskTiming::default(), observer)));
                        progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                    }
                    out
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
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
