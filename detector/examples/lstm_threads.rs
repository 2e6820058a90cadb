//! Times the fused LSTM kernel (encoder shape of the benchmark) with 1 and 2 threads,
//! the fastest and the median of 40 calls each (the fastest is what a noisy machine
//! hides least): `cargo run --release -p feedlab-detector --example lstm_threads [batch]
//! [steps] [hidden] [idle_ms]`. With `idle_ms`, the thread sleeps that long between
//! calls (untimed), as training does while burn runs the rest of the model, so the
//! second thread's wake-up is part of each call.
use feedlab_detector::lstm::kernel::{self, Dims, Weights};
mod common;

use common::{Args, time};

fn main() {
    feedlab_detector::backend::keep_freed_memory();
    let args = Args::read();
    let arg = |i: usize, default: usize| args.get(i, default);
    let d = Dims { batch: arg(0, 32), steps: arg(1, 200), input: 17, hidden: arg(2, 64) };
    let idle = std::time::Duration::from_millis(arg(3, 0) as u64);
    let v = |n: usize| -> Vec<f32> { (0..n).map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5).collect() };
    let (g4, s2) = (4 * d.hidden, 2 * d.hidden);
    let (x, s0) = (v(d.batch * d.steps * d.input), vec![0.0; d.batch * s2]);
    let (wi, wh, b) = (v(d.input * g4), v(d.hidden * g4), v(g4));
    let w = Weights { input: &wi, recurrent: &wh, bias: &b };
    let ds = v(d.batch * d.steps * s2);
    println!("{d:?}, {idle:?} between calls: fastest / median of 40 calls, ms");
    for threads in [1, 2, 1, 2] {
        let fwd = time(40, idle, || {
            std::hint::black_box(kernel::forward(d, &x, &s0, w, threads));
        });
        let scoring = time(40, idle, || {
            std::hint::black_box(kernel::states(d, &x, &s0, w, threads));
        });
        // Backward uses its forward pass up: one copy per call, made before timing.
        let f = kernel::forward(d, &x, &s0, w, threads);
        let mut saved: Vec<_> = (0..40).map(|_| f.clone()).collect();
        let bwd = time(40, idle, || {
            if let Some(f) = saved.pop() {
                std::hint::black_box(kernel::backward(d, &x, &s0, w, f, &ds, false, threads));
            }
        });
        println!(
            "threads {threads}: forward {:.2} / {:.2}, scoring {:.2} / {:.2}, backward {:.2} / {:.2}",
            fwd.0, fwd.1, scoring.0, scoring.1, bwd.0, bwd.1
        );
    }
}
