//! Jobs run on a few threads with a progress bar that names the running ones; the first
//! failure stops the rest.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    feedlab_dataset::panic_message(panic).unwrap_or_else(|| "(no message)".into())
}

/// Runs `run(job, name)` for every job on `threads` threads; results in job order.
pub fn run_all<J: Sync, R: Send>(
    work: &[J],
    threads: usize,
    what: &str,
    name: impl Fn(&J) -> String + Sync,
    run: impl Fn(&J, &str) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    let bar = ProgressBar::new(work.len() as u64).with_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{bar:30}}] {{pos}}/{{len}}, {{elapsed}} elapsed, ETA {{eta}}: {{msg}}"
        ))
        .context("progress bar template")?
        .progress_chars("=> "),
    );
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(usize, R)>> = Mutex::new(Vec::new());
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let running: Mutex<BTreeMap<usize, String>> = Mutex::new(BTreeMap::new());
    let show = |r: &BTreeMap<usize, String>| bar.set_message(r.values().cloned().collect::<Vec<_>>().join(", "));
    let workers = threads.max(1).min(work.len());
    // Each running job's LSTM kernels get an equal share of the cores, so jobs and
    // kernels together never ask for more threads than there are.
    let kernel_threads = feedlab_detector::lstm::threads::budget();
    feedlab_detector::lstm::threads::share_between(workers);
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= work.len() || failure.lock().map(|f| f.is_some()).unwrap_or(true) {
                        break;
                    }
                    let job_name = name(&work[i]);
                    if let Ok(mut r) = running.lock() {
                        r.insert(i, job_name.clone());
                        show(&r);
                    }
                    // A panic in one job is that job's error, named, not the end of the run.
                    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&work[i], &job_name)))
                        .unwrap_or_else(|panic| Err(anyhow::anyhow!("panicked: {}", panic_message(panic.as_ref()))));
                    if let Ok(mut r) = running.lock() {
                        r.remove(&i);
                        show(&r);
                    }
                    match result {
                        Ok(r) => {
                            if let Ok(mut all) = results.lock() {
                                all.push((i, r));
                            }
                            bar.inc(1);
                        }
                        Err(e) => {
                            if let Ok(mut f) = failure.lock() {
                                *f = Some(e.context(format!("{what}: {job_name}")));
                            }
                        }
                    }
                }
            });
        }
    });
    feedlab_detector::lstm::threads::set_budget(kernel_threads);
    bar.finish_and_clear();
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let mut done = results.into_inner().map_err(|_| anyhow::anyhow!("a worker thread panicked"))?;
    done.sort_by_key(|(i, _)| *i);
    Ok(done.into_iter().map(|(_, r)| r).collect())
}
