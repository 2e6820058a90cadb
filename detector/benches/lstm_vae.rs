//! LSTM-VAE speed: training throughput (sequences per second; T 200, 17 channels,
//! batch 32, hidden 64, 1,000 sequences) and streaming latency (per step, batch 1),
//! then the same architecture in PyTorch with 1 and 2 threads for comparison
//! (`benches/lstm_vae_torch.py`, in the environment `scripts/setup-torch.sh` makes).

use burn::prelude::*;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use feedlab_dataset::channels::N_SIGNALS;
use feedlab_dataset::{Execution, ExecutionInfo, Label, Phase, Sample};
use feedlab_detector::backend;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::lstm_vae::data::Sequences;
use feedlab_detector::lstm_vae::model::{LstmVae, progress_prior};
use feedlab_detector::lstm_vae::training::train_batch;
use feedlab_detector::lstm_vae::{LstmVaeConfig, LstmVaeDetector};
use feedlab_detector::threshold::ThresholdKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

const STEPS: usize = 200;
const SEQUENCES: usize = 1000;
const BATCH: usize = 32;
const HIDDEN: usize = 64;

fn bench_config() -> LstmVaeConfig {
    let mut config = LstmVaeConfig::default();
    config.model.steps = STEPS;
    config.model.hidden = HIDDEN;
    config.training.batch_size = BATCH;
    config
}

/// Smooth random walks in [0, 1]: the shape of scaled feeding signals.
fn random_rows(rng: &mut ChaCha8Rng, steps: usize) -> Vec<Vec<f64>> {
    let mut x = [0.5f64; N_SIGNALS];
    (0..steps)
        .map(|_| {
            for v in &mut x {
                *v = (*v + rng.random_range(-0.02..0.02)).clamp(0.0, 1.0);
            }
            x.to_vec()
        })
        .collect()
}

fn training(c: &mut Criterion) {
    let config = bench_config().check().expect("valid config");
    let device = backend::device().autodiff();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let data = Sequences {
        steps: STEPS,
        width: N_SIGNALS,
        data: (0..SEQUENCES)
            .map(|_| random_rows(&mut rng, STEPS).into_iter().flatten().map(|v| v as f32).collect())
            .collect(),
    };
    let prior = progress_prior(&config.model, &device);
    let mut model = Some(LstmVae::new(&config.model, N_SIGNALS, &device));
    let mut optim = burn::optim::AdamConfig::new().init();
    let mut next = 0;
    let mut group = c.benchmark_group("lstm_vae_training");
    group.throughput(Throughput::Elements(BATCH as u64)).sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function(format!("{}_T{STEPS}_D{N_SIGNALS}_H{HIDDEN}_batch{BATCH}", backend::name()), |b| {
        b.iter(|| {
            let indices: Vec<usize> = (next..next + BATCH).map(|i| i % SEQUENCES).collect();
            next += BATCH;
            let x = data.batch(&indices, &device);
            let (m, loss) = train_batch(model.take().expect("model"), &mut optim, x, &prior, &config, &mut rng);
            model = Some(m);
            black_box(loss)
        })
    });
    group.finish();
}

/// Synthetic executions whose whole run is the feeding window.
fn executions(rng: &mut ChaCha8Rng, n: usize) -> Vec<Execution> {
    (0..n)
        .map(|id| Execution {
            info: ExecutionInfo {
                execution_id: id as u32,
                participant_id: 0,
                set: "train".into(),
                food: "none".into(),
                utensil: "none".into(),
                min_tip_mouth_distance_m: 0.0,
                max_contact_force_n: 0.0,
                lip_contact: true,
                max_ik_residual_m: 0.0,
                mujoco_warnings: 0,
            },
            label: Label::default(),
            samples: random_rows(rng, STEPS)
                .into_iter()
                .enumerate()
                .map(|(k, row)| Sample {
                    time_s: k as f64 * 0.05,
                    phase: Phase::Approach,
                    signals: row.try_into().expect("17 values"),
                    features: None,
                })
                .collect(),
        })
        .collect()
}

fn streaming(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut config = bench_config();
    config.training.max_epochs = 1;
    let train = executions(&mut rng, 40);
    let detector = LstmVaeDetector::fit(&train, &[], &ChannelSet::raw17(), config, &mut |_| {}).expect("fitted");
    let device = backend::device();
    let rows = random_rows(&mut rng, STEPS);
    let mut group = c.benchmark_group("lstm_vae_streaming");
    group.throughput(Throughput::Elements(1));

    let mut state = Some(detector.model.initial_state(1, &device));
    let mut k = 0;
    group.bench_function(format!("{}_model_step_H{HIDDEN}", backend::name()), |b| {
        b.iter(|| {
            let row: Vec<f32> = rows[k % STEPS].iter().map(|&v| v as f32).collect();
            k += 1;
            let x = Tensor::<2>::from_data(TensorData::new(row, [1, N_SIGNALS]), &device);
            let (out, s) = detector.model.step(x, state.take().expect("state"));
            state = Some(s);
            black_box(out.x_mean.into_data())
        })
    });
    let mut stream = detector.stream(ThresholdKind::StateBased);
    let mut k = 0;
    group.bench_function(
        format!("{}_detector_push_H{HIDDEN}_svr{}", backend::name(), detector.threshold.fitted_points),
        |b| {
            b.iter(|| {
                if k % STEPS == 0 {
                    stream.reset();
                }
                let step = stream.push(&rows[k % STEPS]).expect("step");
                k += 1;
                black_box(step)
            })
        },
    );
    group.finish();
}

/// The PyTorch comparison, in the environment `scripts/setup-torch.sh` makes (run here
/// when it is missing).
fn pytorch(_c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let python = root.join(".deps/torch-venv/bin/python");
    if !python.is_file() {
        // Its own environment, made once (several GB): never part of the tests.
        let status = Command::new(root.join("scripts/setup-torch.sh")).status();
        if !status.is_ok_and(|s| s.success()) || !python.is_file() {
            eprintln!("pytorch comparison skipped: scripts/setup-torch.sh failed");
            return;
        }
    }
    for threads in [1, 2] {
        let output = Command::new(&python)
            .arg(root.join("benches/lstm_vae_torch.py"))
            .args(["--threads", &threads.to_string()])
            .args(["--steps", &STEPS.to_string(), "--hidden", &HIDDEN.to_string(), "--batch", &BATCH.to_string()])
            .args(["--sequences", &SEQUENCES.to_string()])
            .output()
            .expect("python runs");
        if !output.status.success() {
            eprintln!("pytorch benchmark failed: {}", String::from_utf8_lossy(&output.stderr));
            return;
        }
        print!("{}", String::from_utf8_lossy(&output.stdout));
    }
}

criterion_group!(benches, training, streaming, pytorch);
criterion_main!(benches);
