//! LSTM-VAE speed: training and batched scoring throughput (sequences per second; 17
//! channels, batch 32, at T 200 / hidden 64 and at the paper's T 140 / hidden 32, with
//! 1 and 2 kernel threads) and streaming latency (per step, batch 1), then the same
//! architecture in PyTorch with 1 and 2 threads for comparison
//! (`detector/benches/lstm_vae_torch.py`, in the environment `scripts/setup-torch.sh` makes):
//! once before and once after burn's lines, and then paired, burn and PyTorch
//! alternating round by round on every training and scoring line (see [`paired`]).

use burn::prelude::*;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use feedlab_dataset::channels::N_SIGNALS;
use feedlab_dataset::{Execution, ExecutionInfo, Label, Phase, Sample};
use feedlab_detector::backend;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::lstm;
use feedlab_detector::lstm_vae::data::Sequences;
use feedlab_detector::lstm_vae::inference::score_sequences;
use feedlab_detector::lstm_vae::model::{LstmVae, progress_prior};
use feedlab_detector::lstm_vae::training::train_batch;
use feedlab_detector::lstm_vae::{LstmVaeConfig, LstmVaeDetector};
use feedlab_detector::threshold::ThresholdKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const STEPS: usize = 200;
const SEQUENCES: usize = 1000;
const BATCH: usize = 32;
const HIDDEN: usize = 64;
/// (steps, hidden): the shape and the paper's.
const SHAPES: [(usize, usize); 2] = [(STEPS, HIDDEN), (140, 32)];
const THREADS: [usize; 2] = [1, 2];

fn bench_config() -> LstmVaeConfig {
    shape_config(STEPS, HIDDEN)
}

fn shape_config(steps: usize, hidden: usize) -> LstmVaeConfig {
    let mut config = LstmVaeConfig::default();
    config.model.steps = steps;
    config.model.hidden = hidden;
    config.training.batch_size = BATCH;
    config
}

fn sequences(rng: &mut ChaCha8Rng, steps: usize) -> Sequences {
    Sequences {
        steps,
        width: N_SIGNALS,
        data: (0..SEQUENCES).map(|_| random_rows(rng, steps).into_iter().flatten().map(|v| v as f32).collect()).collect(),
    }
}

/// Floating-point operations of the two LSTMs' matrix products for one batch: forward
/// `2·B·T·(D + H)·4H` per layer; training adds backward's three products (dh, dW, dx).
fn lstm_flops(steps: usize, hidden: usize, latent: usize, training: bool) -> f64 {
    let layer = |d: usize| 2.0 * (BATCH * steps * (d + hidden) * 4 * hidden) as f64;
    let forward = layer(N_SIGNALS) + layer(latent);
    if training { 3.0 * forward } else { forward }
}

/// A group measuring sequences of one batch per iteration.
fn batch_group<'a>(
    c: &'a mut Criterion,
    name: &str,
    samples: usize,
    secs: u64,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(BATCH as u64)).sample_size(samples).measurement_time(Duration::from_secs(secs));
    group
}

/// A training or scoring line's name: backend, shape and threads.
fn shape_name(steps: usize, hidden: usize, threads: usize) -> String {
    format!("{}_T{steps}_D{N_SIGNALS}_H{hidden}_batch{BATCH}_threads{threads}", backend::name())
}

/// burn on one training or scoring line, its state kept between calls: sequences per
/// second of `batches` batches. Criterion's lines and the paired rounds both run these.
type BurnLine = Box<dyn FnMut(usize) -> f64>;

fn burn_training(steps: usize, hidden: usize) -> BurnLine {
    let config = shape_config(steps, hidden).check().expect("valid config");
    let device = backend::device().autodiff();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let data = sequences(&mut rng, steps);
    let prior = progress_prior(&config.model, &device);
    let mut model = Some(LstmVae::new(&config.model, N_SIGNALS, &device));
    let mut optim = burn::optim::AdamConfig::new().init();
    let mut next = 0;
    Box::new(move |batches| {
        let started = Instant::now();
        for _ in 0..batches {
            let indices: Vec<usize> = (next..next + BATCH).map(|i| i % SEQUENCES).collect();
            next += BATCH;
            let x = data.batch(&indices, &device);
            let (m, loss) = train_batch(model.take().expect("model"), &mut optim, x, &prior, &config, &mut rng);
            model = Some(m);
            black_box(loss);
        }
        (batches * BATCH) as f64 / started.elapsed().as_secs_f64()
    })
}

fn burn_scoring(steps: usize, hidden: usize) -> BurnLine {
    let config = shape_config(steps, hidden).check().expect("valid config");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut batch = sequences(&mut rng, steps);
    batch.data.truncate(BATCH);
    let model = LstmVae::new(&config.model, N_SIGNALS, &backend::device());
    Box::new(move |batches| {
        let started = Instant::now();
        for _ in 0..batches {
            black_box(score_sequences(&model, &batch, BATCH).expect("scored"));
        }
        (batches * BATCH) as f64 / started.elapsed().as_secs_f64()
    })
}

fn training(c: &mut Criterion) {
    // As the feedlab binary does at start.
    backend::keep_freed_memory();
    let mut group = batch_group(c, "lstm_vae_training", 10, 15);
    for (steps, hidden) in SHAPES {
        // The threads share a training step by the batch's parts of 16 rows (see
        // `lstm::threads`), each part's LSTM calls on its own thread.
        for threads in THREADS {
            lstm::threads::set_budget(threads);
            let mut line = burn_training(steps, hidden);
            group.bench_function(shape_name(steps, hidden, threads), |b| b.iter(|| black_box(line(1))));
        }
        println!(
            "lstm_flops_per_training_batch T{steps} H{hidden}: {:.3e}",
            lstm_flops(steps, hidden, shape_config(steps, hidden).model.latent, true)
        );
    }
    group.finish();
}

/// The fused LSTM kernel alone (encoder shape, forward + backward), to see how close to
/// the core's peak its matrix products run: its FLOPs over the measured time.
fn kernel(c: &mut Criterion) {
    use feedlab_detector::lstm::kernel::{self, Dims, Weights};
    backend::keep_freed_memory();
    let mut group = c.benchmark_group("lstm_kernel");
    group.sample_size(20).measurement_time(Duration::from_secs(8));
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let d = Dims { batch: BATCH, steps: STEPS, input: N_SIGNALS, hidden: HIDDEN };
    let mut random = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-0.5..0.5)).collect() };
    let (x, state0) = (random(BATCH * STEPS * N_SIGNALS), vec![0.0; BATCH * 2 * HIDDEN]);
    let (wi, wh, b) = (random(N_SIGNALS * 4 * HIDDEN), random(HIDDEN * 4 * HIDDEN), random(4 * HIDDEN));
    let d_states = random(BATCH * STEPS * 2 * HIDDEN);
    let w = Weights { input: &wi, recurrent: &wh, bias: &b };
    let flops = 2.0 * (BATCH * STEPS * (N_SIGNALS + HIDDEN) * 4 * HIDDEN) as f64;
    println!("lstm_kernel flops: forward {flops:.3e}, backward {:.3e}", 2.0 * flops);
    for threads in THREADS {
        group.bench_function(format!("forward_T{STEPS}_D{N_SIGNALS}_H{HIDDEN}_batch{BATCH}_threads{threads}"), |bench| {
            bench.iter(|| black_box(kernel::forward(d, &x, &state0, w, threads)))
        });
        let saved = kernel::forward(d, &x, &state0, w, threads);
        group.bench_function(
            format!("backward_T{STEPS}_D{N_SIGNALS}_H{HIDDEN}_batch{BATCH}_threads{threads}"),
            // Backward uses its forward pass up: each call gets a copy, made untimed.
            |bench| {
                bench.iter_batched(
                    || saved.clone(),
                    |saved| black_box(kernel::backward(d, &x, &state0, w, saved, &d_states, false, threads)),
                    criterion::BatchSize::LargeInput,
                )
            },
        );
    }
    group.finish();
}

/// Batched scoring (inference, no autodiff): the per-step NLL of whole sequences.
fn scoring(c: &mut Criterion) {
    let mut group = batch_group(c, "lstm_vae_scoring", 20, 10);
    for (steps, hidden) in SHAPES {
        for threads in THREADS {
            lstm::threads::set_budget(threads);
            let mut line = burn_scoring(steps, hidden);
            group.bench_function(shape_name(steps, hidden, threads), |b| b.iter(|| black_box(line(1))));
        }
        println!(
            "lstm_flops_per_scoring_batch T{steps} H{hidden}: {:.3e}",
            lstm_flops(steps, hidden, shape_config(steps, hidden).model.latent, false)
        );
    }
    group.finish();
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
                behaviour: Default::default(),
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
    group.bench_function(format!("{}_detector_push_H{HIDDEN}_svr{}", backend::name(), detector.threshold.fitted_points), |b| {
        b.iter(|| {
            if k % STEPS == 0 {
                stream.reset();
            }
            let step = stream.push(&rows[k % STEPS]).expect("step");
            k += 1;
            black_box(step)
        })
    });
    group.finish();
}

/// The PyTorch comparison before burn's lines and again after them: PyTorch's speed
/// on this machine moves by half from run to run, and the two give its spread within
/// the run.
fn pytorch_before(_c: &mut Criterion) {
    pytorch("before burn");
}

fn pytorch_after(_c: &mut Criterion) {
    pytorch("after burn");
}

/// The Python of the environment `scripts/setup-torch.sh` makes (run here when it is
/// missing), or `None` when it cannot be made.
fn torch_python() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let python = root.join(".deps/torch-venv/bin/python");
    if !python.is_file() {
        // Its own environment, made once (several GB): never part of the tests.
        let status = Command::new(root.join("scripts/setup-torch.sh")).status();
        if !status.is_ok_and(|s| s.success()) || !python.is_file() {
            eprintln!("pytorch comparison skipped: scripts/setup-torch.sh failed");
            return None;
        }
    }
    Some(python)
}

fn torch_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/lstm_vae_torch.py")
}

/// The PyTorch comparison, each line tagged with `when`.
fn pytorch(when: &str) {
    let Some(python) = torch_python() else { return };
    for ((steps, hidden), threads) in SHAPES.iter().flat_map(|&shape| THREADS.map(|t| (shape, t))) {
        let output = Command::new(&python)
            .arg(torch_script())
            .args(["--threads", &threads.to_string()])
            .args(["--steps", &steps.to_string(), "--hidden", &hidden.to_string(), "--batch", &BATCH.to_string()])
            .args(["--sequences", &SEQUENCES.to_string()])
            .output()
            .expect("python runs");
        if !output.status.success() {
            eprintln!("pytorch benchmark failed: {}", String::from_utf8_lossy(&output.stderr));
            return;
        }
        for line in String::from_utf8_lossy(&output.stdout).lines() {
            println!("{line} ({when})");
        }
    }
}

/// Rounds of the paired comparison per line: odd, so that the median is one round's,
/// and enough for a 95% interval of it that leaves out the two extremes.
const ROUNDS: usize = 9;

/// Batches per side and round: about a second of training at T 200 on one core.
fn paired_batches(training: bool) -> usize {
    if training { 12 } else { 40 }
}

/// PyTorch answering `detector/benches/lstm_vae_torch.py --serve` commands.
struct TorchServer {
    child: std::process::Child,
    answers: BufReader<std::process::ChildStdout>,
}

impl TorchServer {
    fn start(python: &Path) -> Option<TorchServer> {
        let mut child =
            Command::new(python).arg(torch_script()).arg("--serve").stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().ok()?;
        let answers = BufReader::new(child.stdout.take()?);
        Some(TorchServer { child, answers })
    }

    /// Sequences per second of `batches` batches of `what` (`train` or `score`).
    fn run(&mut self, what: &str, steps: usize, hidden: usize, threads: usize, batches: usize) -> Option<f64> {
        let stdin = self.child.stdin.as_mut()?;
        writeln!(stdin, "{what} {steps} {hidden} {threads} {batches}").ok()?;
        let mut line = String::new();
        self.answers.read_line(&mut line).ok()?;
        line.trim().strip_prefix("seq_per_s=")?.parse().ok()
    }
}

impl Drop for TorchServer {
    fn drop(&mut self) {
        // Closing stdin ends its loop.
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

/// burn against PyTorch with the two alternating, round by round, on every training
/// and scoring line: this machine's speed moves by half within minutes (both sides'),
/// so a ratio of two figures taken minutes apart says more about the machine than
/// about either. Each round runs the same number of batches on each side, the one
/// that goes first alternating; the line's ratio is the median of its rounds' ratios,
/// with a distribution-free confidence interval of that median ([`median_interval`]).
fn paired(_c: &mut Criterion) {
    backend::keep_freed_memory();
    let Some(python) = torch_python() else { return };
    let Some(mut torch) = TorchServer::start(&python) else {
        eprintln!("paired comparison skipped: PyTorch did not start");
        return;
    };
    for training in [true, false] {
        let what = if training { "train" } else { "score" };
        for (steps, hidden) in SHAPES {
            for threads in THREADS {
                lstm::threads::set_budget(threads);
                let mut burn = if training { burn_training(steps, hidden) } else { burn_scoring(steps, hidden) };
                let batches = paired_batches(training);
                // Untimed: the first batches of each side warm its caches and pools.
                burn(2);
                let mut rounds = Vec::with_capacity(ROUNDS);
                for round in 0..ROUNDS {
                    let (b, t) = if round % 2 == 0 {
                        let b = burn(batches);
                        (b, torch.run(what, steps, hidden, threads, batches))
                    } else {
                        let t = torch.run(what, steps, hidden, threads, batches);
                        (burn(batches), t)
                    };
                    let Some(t) = t else {
                        eprintln!("paired comparison stopped: PyTorch gave no answer");
                        return;
                    };
                    rounds.push((b, t));
                }
                println!("{}", paired_line(what, steps, hidden, threads, &rounds));
            }
        }
    }
}

/// One line's report: the median ratio and its interval, both sides' medians, every
/// round's ratio in the order they ran.
fn paired_line(what: &str, steps: usize, hidden: usize, threads: usize, rounds: &[(f64, f64)]) -> String {
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v
    };
    let ratios: Vec<f64> = rounds.iter().map(|(b, t)| b / t).collect();
    let each: Vec<String> = ratios.iter().map(|r| format!("{r:.2}")).collect();
    let (k, coverage) = median_interval(ratios.len());
    let ordered = sorted(ratios);
    let n = ordered.len();
    format!(
        "paired {what} T{steps} H{hidden} threads{threads}: burn/pytorch median {:.2}x, {:.0}% interval [{:.2}, {:.2}] over {n} rounds; burn {:.0} seq/s, pytorch {:.0} seq/s (medians); rounds {}",
        ordered[n / 2],
        100.0 * coverage,
        ordered[k],
        ordered[n - 1 - k],
        sorted(rounds.iter().map(|r| r.0).collect())[n / 2],
        sorted(rounds.iter().map(|r| r.1).collect())[n / 2],
        each.join(" ")
    )
}

/// The median's distribution-free confidence interval from `n` values: the `k`th
/// smallest to the `k`th largest (0-based `k`), the narrowest whose coverage,
/// 1 − 2·P(Binomial(n, ½) ≤ k), is still at least 95% (the whole range when none is).
/// Returns `k` and that coverage.
fn median_interval(n: usize) -> (usize, f64) {
    // P(Binomial(n, ½) ≤ j) for every j, from the binomial coefficients.
    let mut below = Vec::with_capacity(n + 1);
    let (mut coefficient, mut sum) = (1.0f64, 0.0f64);
    for j in 0..=n {
        sum += coefficient;
        below.push(sum / 2f64.powi(n as i32));
        coefficient = coefficient * (n - j) as f64 / (j + 1) as f64;
    }
    let coverage = |k: usize| 1.0 - 2.0 * below[k];
    let mut k = 0;
    while 2 * (k + 1) < n && coverage(k + 1) >= 0.95 {
        k += 1;
    }
    (k, coverage(k))
}

criterion_group!(benches, pytorch_before, kernel, training, scoring, streaming, pytorch_after, paired);
criterion_main!(benches);
