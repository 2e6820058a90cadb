//! Generation speed: the full generator's simulated steps per second against bare
//! `mj_step` on the same model, and executions per second on 1 and 2 threads
//! (`make bench`, or `cargo bench -p feedlab-sim --bench generation`: it builds the
//! simulator alone, not the workspace).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use feedlab_sim::execution::{self, Observer, SampleView, TaskTiming};
use feedlab_sim::{Scenario, Scene, generate, population};
use mujoco_rs::prelude::*;
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

fn quick() -> (Scenario, Scene) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scenario = Scenario::load(&root.join("scenarios/quick.toml")).expect("quick scenario");
    let scene = Scene::for_scenario(&scenario).expect("scene");
    (scenario, scene)
}

/// Records the controls and applied forces of every physics step.
#[derive(Default)]
struct ControlLog {
    /// The execution's own model (its seat and utensil) and starting joint positions.
    start: Option<(MjModel, Vec<f64>)>,
    ctrl: Vec<Vec<f64>>,
    xfrc: Vec<Vec<[f64; 6]>>,
}

impl Observer for ControlLog {
    fn sample(&mut self, _view: &SampleView<'_, '_>) {}
    fn physics_step(&mut self, data: &MjData<&MjModel>) {
        if self.start.is_none() {
            self.start = Some((data.model().clone(), data.qpos().to_vec()));
        }
        self.ctrl.push(data.ctrl().to_vec());
        self.xfrc.push(data.xfrc_applied().to_vec());
    }
}

fn steps_per_second(c: &mut Criterion) {
    let (scenario, scene) = quick();
    let specs = population::executions(&scenario);
    let spec = specs.iter().find(|s| s.anomaly.is_none()).expect("a normal execution");
    let model = scene.configure(&spec.participant, [0.0; 3], &spec.utensil).expect("model");
    let n_steps = (TaskTiming::default().total_s() / model.opt().timestep).round() as u64;

    let mut group = c.benchmark_group("steps");
    group.throughput(Throughput::Elements(n_steps));
    group.sample_size(20).measurement_time(Duration::from_secs(8));
    // The baseline replays the generator's own controls and applied forces on the same
    // model with bare `mj_step`: the same motion and contacts, none of our work.
    let mut log = ControlLog::default();
    execution::simulate_with(&scene, spec, &TaskTiming::default(), Some(&mut log)).expect("simulate");
    assert_eq!(log.ctrl.len() as u64, n_steps);
    let (model, qpos0) = log.start.take().expect("the execution stepped");
    group.bench_function("bare_mj_step", |b| b.iter(|| black_box(replay(&log, &model, &qpos0))));
    group.bench_function("generator", |b| b.iter(|| black_box(execution::simulate(&scene, spec).expect("simulate"))));
    group.finish();
    paired_overhead(&scene, spec, &log, &model, &qpos0);
}

/// The generator's overhead over bare `mj_step`, paired: the two alternate, so a machine
/// that slows down slows both; prints the median of the per-pair ratios with its 95%
/// distribution-free interval (the order statistics around the median).
fn paired_overhead(scene: &Scene, spec: &population::ExecutionSpec, log: &ControlLog, model: &MjModel, qpos0: &[f64]) {
    const PAIRS: usize = 61;
    let mut ratios: Vec<f64> = (0..PAIRS)
        .map(|_| {
            let t = Instant::now();
            black_box(replay(log, model, qpos0));
            let bare_secs = t.elapsed().as_secs_f64();
            let t = Instant::now();
            black_box(execution::simulate(scene, spec).expect("simulate"));
            t.elapsed().as_secs_f64() / bare_secs
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    let n = PAIRS as f64;
    let k = (n / 2.0 - 0.98 * n.sqrt()).floor() as usize;
    let percent = |r: f64| 100.0 * (r - 1.0);
    println!(
        "steps/overhead: generator over bare mj_step {:.1}% [95%: {:.1}, {:.1}] (median of {PAIRS} alternated pairs)",
        percent(ratios[PAIRS / 2]),
        percent(ratios[k]),
        percent(ratios[PAIRS - 1 - k]),
    );
}

/// Replays the logged controls and applied forces with bare `mj_step`.
fn replay(log: &ControlLog, model: &MjModel, qpos0: &[f64]) -> f64 {
    let mut data = MjData::new(model);
    data.qpos_mut().copy_from_slice(qpos0);
    for (ctrl, xfrc) in log.ctrl.iter().zip(&log.xfrc) {
        data.ctrl_mut().copy_from_slice(ctrl);
        data.xfrc_applied_mut().copy_from_slice(xfrc);
        data.step();
    }
    data.time()
}

fn executions_per_second(c: &mut Criterion) {
    let (mut scenario, scene) = quick();
    scenario.file.set.truncate(1);
    scenario.file.set[0].normal = 8;
    scenario.file.set[0].anomalous = 0;
    let mut group = c.benchmark_group("executions");
    group.throughput(Throughput::Elements(8));
    group.sample_size(10).measurement_time(Duration::from_secs(12));
    for jobs in [1, 2] {
        group.bench_function(format!("jobs_{jobs}"), |b| {
            b.iter(|| black_box(generate::run(&scenario, &scene, jobs, &|_| {}).expect("generate")))
        });
    }
    group.finish();
}

criterion_group!(benches, steps_per_second, executions_per_second);
criterion_main!(benches);
