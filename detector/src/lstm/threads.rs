//! How many threads one fused LSTM call may use.
//!
//! The budget is process-wide: `feedlab experiment --jobs J` runs J folds at once and
//! gives each LSTM call `max(1, cores / J)` threads (see [`share_between`]), so the folds
//! and the kernels never ask for more threads than there are cores. Without a call it is
//! the machine's available parallelism.
//!
//! The thread count never changes a result: the batch is cut into chunks by its size
//! alone and chunk results are summed in chunk order, whichever thread made them.
//!
//! Training's LSTM calls (the autodiff op's forward and backward) use
//! [`training_budget`], one thread unless [`set_training_budget`] says otherwise: the
//! rest of a training step is burn's single-threaded operations, which then read the
//! states and gates the other core made, and on this project's 2-core machine that cost
//! more than the split saved (2-thread steps took 1.4x as long as 1-thread ones at the
//! paper's shape and as long at T 200: `examples/lstm_training`). The cores share a
//! training step instead by its batch: `lstm_vae::training::train_batch` runs each part
//! of 16 rows, forward and backward, on its own thread of the [`budget`], so each core
//! reads only what it made.

use std::sync::atomic::{AtomicUsize, Ordering};

/// 0 means "not set": the machine's available parallelism.
static BUDGET: AtomicUsize = AtomicUsize::new(0);

/// The machine's available parallelism (1 when unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Threads one LSTM call may use.
pub fn budget() -> usize {
    match BUDGET.load(Ordering::Relaxed) {
        0 => cores(),
        n => n,
    }
}

/// 0 means "not set": one thread.
static TRAINING_BUDGET: AtomicUsize = AtomicUsize::new(0);

/// Threads one training call (forward with gates kept, backward) may use: 1, or what
/// [`set_training_budget`] allowed, within the [`budget`].
pub fn training_budget() -> usize {
    match TRAINING_BUDGET.load(Ordering::Relaxed) {
        0 => 1,
        n => n.min(budget()),
    }
}

/// Lets training calls use up to `threads` threads (within the [`budget`]).
pub fn set_training_budget(threads: usize) {
    TRAINING_BUDGET.store(threads.max(1), Ordering::Relaxed);
}

/// Sets the threads one LSTM call may use (at least 1).
pub fn set_budget(threads: usize) {
    BUDGET.store(threads.max(1), Ordering::Relaxed);
}

/// Shares the cores between `jobs` concurrent jobs: each job's LSTM calls get
/// `max(1, cores / jobs)` threads. Returns that number.
pub fn share_between(jobs: usize) -> usize {
    let threads = (cores() / jobs.max(1)).max(1);
    set_budget(threads);
    threads
}
