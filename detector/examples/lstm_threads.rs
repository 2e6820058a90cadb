//! Times the fused LSTM kernel (encoder shape of the benchmark) with 1 and 2 threads:
//! `cargo run --release -p feedlab-detector --example lstm_threads`.
use feedlab_detector::lstm::kernel::{self, Dims, Weights};
use std::time::Instant;

fn main() {
    feedlab_detector::backend::keep_freed_memory();
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let batch = args.first().copied().unwrap_or(32);
    let d = Dims {
        batch,
        steps: 200,
        input: 17,
        hidden: 64,
    };
    let v = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5)
            .collect()
    };
    let (x, s0) = (v(d.batch * d.steps * d.input), vec![0.0; d.batch * 128]);
    let (wi, wh, b) = (v(17 * 256), v(64 * 256), v(256));
    let w = Weights {
        input: &wi,
        recurrent: &wh,
        bias: &b,
    };
    let ds = v(d.batch * d.steps * 128);
    for threads in [1, 2, 1, 2] {
        let started = Instant::now();
        let n = 50;
        for _ in 0..n {
            let f = kernel::forward(d, &x, &s0, w, threads);
            std::hint::black_box(&f);
        }
        let fwd = started.elapsed().as_secs_f64() / n as f64 * 1e3;
        let f = kernel::forward(d, &x, &s0, w, threads);
        let started = Instant::now();
        for _ in 0..n {
            std::hint::black_box(kernel::backward(d, &x, &s0, w, &f, &ds, false, threads));
        }
        let bwd = started.elapsed().as_secs_f64() / n as f64 * 1e3;
        println!("batch {batch} threads {threads}: forward {fwd:.2} ms, backward {bwd:.2} ms");
    }
}
