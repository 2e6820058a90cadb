//! Generation speed: the full generator's simulated steps per second against bare
//! `mj_step` on the same model, and executions per second on 1 and 2 threads.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use feedlab_sim::execution::{self, Observer, SampleView, TaskTiming};
use feedlab_sim::{Scenario, Scene, generate, population};
use mujoco_rs::prelude::*;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn quick() -> (Scenario, Scene) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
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
    group.bench_function("bare_mj_step", |b| {
        b.iter(|| {
            let mut data = MjData::new(&model);
            data.qpos_mut().copy_from_slice(&qpos0);
            for (ctrl, xfrc) in log.ctrl.iter().zip(&log.xfrc) {
                data.ctrl_mut().copy_from_slice(ctrl);
                data.xfrc_applied_mut().copy_from_slice(xfrc);
                data.step();
            }
            black_box(data.time())
        })
    });
    group.bench_function("generator", |b| b.iter(|| black_box(execution::simulate(&scene, spec).expect("simulate"))));
    group.finish();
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
