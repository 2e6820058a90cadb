//! Generation speed: the full generator's simulated steps per second against bare
//! `mj_step` on the same model, and executions per second on 1 and 2 threads.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use feedlab_sim::execution::{self, TaskTiming};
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

fn steps_per_second(c: &mut Criterion) {
    let (scenario, scene) = quick();
    let specs = population::executions(&scenario);
    let spec = &specs[0];
    let model = scene.configure(&spec.participant, [0.0; 3], &spec.utensil).expect("model");
    let n_steps = (TaskTiming::default().total_s() / model.opt().timestep).round() as u64;

    let mut group = c.benchmark_group("steps");
    group.throughput(Throughput::Elements(n_steps));
    group.sample_size(20).measurement_time(Duration::from_secs(8));
    group.bench_function("bare_mj_step", |b| {
        b.iter(|| {
            let mut data = MjData::new(&model);
            // Hold the arm where the generator starts it, so contacts and servos match.
            let ctrl = data.ctrl_mut();
            for (a, q) in scene.ids.arm_actuators.iter().zip(execution::REST_POSTURE_RAD) {
                ctrl[*a] = q;
            }
            for _ in 0..n_steps {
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
