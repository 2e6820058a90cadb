//! Mutation fuzzing of the readers: valid files are bit-flipped, truncated, spliced,
//! padded with huge numbers and odd UTF-8, then read. Every case must end in `Ok` or a
//! clear error, never a panic. The suite runs a short round per target
//! (`FEEDLAB_FUZZ_CASES`, default 300); `make fuzz` runs each target for a time budget
//! (`FEEDLAB_FUZZ_SECS`) and prints the cases executed.

use crate::common;

use crate::common::{feedlab, generate, small_scenario_with_anomalies, stderr, write_scenario};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

const SPECIAL: [&[u8]; 10] = [b"1e308", b"-0", b"NaN", b"99999999999999999999", b"\xC3", b"\xF0\x9F", b"\"", b"[", b"\n", b"\0"];

/// One to four random mutations of `seed`.
fn mutate(seed: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        let at = if v.is_empty() { 0 } else { rng.random_range(0..v.len()) };
        match rng.random_range(0..6) {
            0 if !v.is_empty() => v[at] ^= 1 << rng.random_range(0..8),
            1 => v.truncate(at),
            2 if !v.is_empty() => {
                // Splice: copy a chunk from elsewhere over this place.
                let from = rng.random_range(0..v.len());
                let len = rng.random_range(1..=64).min(v.len() - from);
                let chunk = v[from..from + len].to_vec();
                v.splice(at..(at + len).min(v.len()), chunk);
            }
            3 => {
                let s = SPECIAL[rng.random_range(0..SPECIAL.len())];
                v.splice(at..at, s.iter().copied());
            }
            4 if !v.is_empty() => {
                let len = rng.random_range(1..=32).min(v.len() - at);
                v.drain(at..at + len);
            }
            _ if !v.is_empty() => v[at] = rng.random(),
            _ => v.push(rng.random()),
        }
    }
    v
}

/// Runs `target` on mutations of `seed` until the case count or the time budget is
/// used up; fails naming the first case that panicked. Returns the cases run.
fn fuzz(name: &str, seed: &[u8], target: impl Fn(&[u8])) -> usize {
    fuzz_scaled(name, seed, 1, target)
}

/// [`fuzz`] with a tenth (`share` = 10) or another share of the default case count, for
/// targets that start a process per case.
fn fuzz_scaled(name: &str, seed: &[u8], share: usize, target: impl Fn(&[u8])) -> usize {
    let cases: usize = std::env::var("FEEDLAB_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(300) / share;
    let budget = std::env::var("FEEDLAB_FUZZ_SECS").ok().and_then(|v| v.parse().ok()).map(Duration::from_secs);
    let started = Instant::now();
    let mut n = 0;
    loop {
        let done = match budget {
            Some(b) => started.elapsed() >= b,
            None => n >= cases,
        };
        if done {
            break;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
        let input = mutate(seed, &mut rng);
        if catch_unwind(AssertUnwindSafe(|| target(&input))).is_err() {
            panic!("{name}: case {n} panicked (reproduce with ChaCha8Rng::seed_from_u64({n}))");
        }
        n += 1;
    }
    println!("fuzz {name}: {n} cases in {:.1} s, no panic", started.elapsed().as_secs_f64());
    n
}

#[test]
fn scenario_files() {
    let seed = std::fs::read(common::root().join("scenarios/paper.toml")).expect("scenario");
    let tmp = tempfile::tempdir().expect("temp dir");
    let path = tmp.path().join("fuzzed.toml");
    let anchor = common::root().join("scenarios/fuzzed.toml");
    assert!(feedlab_sim::Scenario::parse(&anchor, &String::from_utf8_lossy(&seed)).is_ok(), "the seed is valid");
    fuzz("scenario", &seed, |bytes| {
        std::fs::write(&path, bytes).expect("write");
        // Relative to the scenarios folder so the scene resolves when the text is valid.
        let text = String::from_utf8_lossy(bytes);
        let _ = feedlab_sim::Scenario::parse(&anchor, &text);
        let _ = feedlab_sim::Scenario::load(&path);
    });
}

fn small_dataset(dir: &Path, normal: u32) -> std::path::PathBuf {
    let scenario = write_scenario(dir, "s.toml", &small_scenario_with_anomalies(2, normal, &["touch_by_user"]));
    let data = dir.join("data");
    generate(&scenario, &data, &[]);
    assert!(feedlab_dataset::store::read(&data).is_ok(), "the seed dataset reads");
    data
}

#[test]
fn dataset_folders() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let data = small_dataset(tmp.path(), 2);
    let (steps, executions) = feedlab_dataset::parts::files(0);
    for file in [feedlab_dataset::store::MANIFEST_FILE, executions.as_str(), steps.as_str()] {
        let seed = std::fs::read(data.join(file)).expect("read");
        let copy = tmp.path().join(format!("copy-{}", file.replace('/', "-")));
        copy_dir(&data, &copy);
        fuzz(&format!("dataset {file}"), &seed, |bytes| {
            std::fs::write(copy.join(file), bytes).expect("write");
            let _ = feedlab_dataset::store::read(&copy);
        });
    }
}

#[test]
fn imported_csv_and_parquet() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let mut csv = String::from("time_s,a,b,label\n");
    for k in 0..200 {
        let t = k as f64 * 0.1;
        csv.push_str(&format!("{t:.1},{:.4},{:.4},{}\n", t.sin(), t.cos(), u8::from(k > 150)));
    }
    let path = tmp.path().join("f.csv");
    assert!(feedlab_dataset::import::csv_table::read(&path, csv.as_bytes(), None).is_ok(), "the seed CSV reads");
    fuzz("import csv", csv.as_bytes(), |bytes| {
        let _ = feedlab_dataset::import::csv_table::read(&path, bytes, None);
    });
    // A Parquet file the importer reads: the dataset's own steps table (no hash check on
    // the import path, so the decoder itself meets the corrupt bytes).
    let data = small_dataset(tmp.path(), 2);
    let seed = std::fs::read(data.join(feedlab_dataset::parts::files(0).0)).expect("read");
    let path = tmp.path().join("f.parquet");
    assert!(feedlab_dataset::import::parquet_table::read(&path, seed.clone()).is_ok(), "the seed Parquet reads");
    fuzz("import parquet", &seed, |bytes| {
        let _ = feedlab_dataset::import::parquet_table::read(&path, bytes.to_vec());
    });
}

#[test]
fn checkpoints() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let data = small_dataset(tmp.path(), 8);
    let config = tmp.path().join("c.toml");
    std::fs::write(&config, "[model]\nhidden = 4\nsteps = 20\n[training]\nmax_epochs = 2\n").expect("config");
    let model = tmp.path().join("m");
    let out = feedlab(&[
        "train",
        "--data",
        &data.display().to_string(),
        "--channels",
        "features4",
        "--config",
        &config.display().to_string(),
        "--out",
        &model.display().to_string(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let files: Vec<String> = std::fs::read_dir(&model)
        .expect("list")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    assert!(!files.is_empty(), "the checkpoint has JSON files");
    assert!(feedlab_detector::lstm_vae::LstmVaeDetector::load(&model, None).is_ok(), "the seed checkpoint loads");
    for file in &files {
        let copy = tmp.path().join(format!("m-{file}"));
        copy_dir(&model, &copy);
        let seed = std::fs::read(model.join(file)).expect("read");
        fuzz(&format!("checkpoint {file}"), &seed, |bytes| {
            std::fs::write(copy.join(file), bytes).expect("write");
            let _ = feedlab_detector::lstm_vae::LstmVaeDetector::load(&copy, None);
        });
    }
}

/// Runs the binary with `args` and `stdin`; whether it panicked (Rust's exit code 101, or
/// a panic report on standard error).
fn panicked(args: &[&str], stdin: &[u8]) -> bool {
    let out = run_with_stdin(args, stdin);
    out.status.code() == Some(101) || String::from_utf8_lossy(&out.stderr).contains("panicked at")
}

#[test]
fn experiment_files_and_detect_input() {
    let tmp = tempfile::tempdir().expect("temp dir");
    // The quick experiment with its scenario and dataset pointing nowhere, so that a
    // mutation that stays valid is refused before it could start a study.
    let seed = std::fs::read_to_string(common::root().join("experiments/quick.toml"))
        .expect("experiment")
        .replace("../scenarios/quick.toml", "no-such-scenario.toml")
        .replace("../out/quick", "no-such-dataset");
    let path = tmp.path().join("e.toml");
    let out_dir = tmp.path().join("out").display().to_string();
    fuzz_scaled("experiment file", seed.as_bytes(), 10, |bytes| {
        std::fs::write(&path, bytes).expect("write");
        assert!(!panicked(&["experiment", &path.display().to_string(), "--out", &out_dir], b""), "experiment panicked");
    });
    let data = small_dataset(tmp.path(), 8);
    let config = tmp.path().join("c.toml");
    std::fs::write(&config, "[model]\nhidden = 4\nsteps = 20\n[training]\nmax_epochs = 2\n").expect("config");
    let model = tmp.path().join("m").display().to_string();
    let out = feedlab(&[
        "train",
        "--data",
        &data.display().to_string(),
        "--channels",
        "features4",
        "--config",
        &config.display().to_string(),
        "--out",
        &model,
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let input = "feat_spoon_mouth_distance_m,feat_accumulated_force_ns,feat_joint1_torque_nm,feat_sound_energy\n\
                 0.0,0.0,0.0,0.01\n-0.001,0.01,0.02,0.01\nreset\n-0.002,0.02,0.05,0.01\n";
    fuzz_scaled("detect stdin", input.as_bytes(), 10, |bytes| {
        assert!(!panicked(&["detect", "--model", &model], bytes), "detect panicked");
    });
    // A line without end is refused at the limit, not buffered.
    let mut endless = input.lines().next().expect("header").to_string() + "\n";
    endless.push_str(&"0.0,".repeat(600_000));
    let output = run_with_stdin(&["detect", "--model", &model], endless.as_bytes());
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success() && message.contains("line 2") && message.contains("longer than 1048576 bytes"), "{message}");
}

fn run_with_stdin(args: &[&str], stdin: &[u8]) -> std::process::Output {
    use std::io::Write;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_feedlab"))
        .args(args)
        .current_dir(common::root())
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("feedlab starts");
    // A closed pipe (the binary refused the input early) is not a failure.
    let _ = child.stdin.take().expect("stdin").write_all(stdin);
    child.wait_with_output().expect("feedlab ends")
}

fn copy_dir(from: &Path, to: &Path) {
    for (file, bytes) in common::tree(from) {
        let path = to.join(file);
        std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
        std::fs::write(path, bytes).expect("copy");
    }
}
