//! The generator's cost over bare `mj_step`, paired in one run: a normal execution of
//! the quick scenario simulated in full, and its own controls and applied forces replayed
//! on the same model with bare `mj_step`, alternated `runs` times; prints each side's
//! median and the overhead. The same pairing as `benches/generation.rs`'s `steps` group,
//! without the workspace's release build.
//!
//! `cargo run --release --example step_overhead -p feedlab-sim -- 15`

use feedlab_sim::execution::{self, Observer, SampleView, TaskTiming};
use feedlab_sim::{Scenario, Scene, population};
use mujoco_rs::prelude::*;
use std::time::Instant;

/// The controls and applied forces of every physics step, and where the run started.
#[derive(Default)]
struct ControlLog {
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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs: usize = std::env::args().nth(1).map_or(Ok(15), |s| s.parse())?;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let scenario = Scenario::load(&root.join("scenarios/quick.toml"))?;
    let scene = Scene::for_scenario(&scenario)?;
    let spec = population::executions(&scenario).into_iter().find(|s| s.anomaly.is_none()).ok_or("no normal execution")?;
    let mut log = ControlLog::default();
    execution::simulate_with(&scene, &spec, &TaskTiming::default(), Some(&mut log))?;
    let (model, qpos0) = log.start.take().ok_or("the execution never stepped")?;
    let (mut bare_ms, mut full_ms) = (Vec::new(), Vec::new());
    for _ in 0..runs {
        let t = Instant::now();
        let mut data = MjData::new(&model);
        data.qpos_mut().copy_from_slice(&qpos0);
        for (ctrl, xfrc) in log.ctrl.iter().zip(&log.xfrc) {
            data.ctrl_mut().copy_from_slice(ctrl);
            data.xfrc_applied_mut().copy_from_slice(xfrc);
            data.step();
        }
        std::hint::black_box(data.time());
        bare_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        std::hint::black_box(execution::simulate(&scene, &spec)?);
        full_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (bare, full) = (median(bare_ms), median(full_ms));
    println!("{} physics steps; median of {runs}: bare mj_step {bare:.1} ms, generator {full:.1} ms, overhead {:.1}%", log.ctrl.len(), 100.0 * (full / bare - 1.0));
    Ok(())
}
