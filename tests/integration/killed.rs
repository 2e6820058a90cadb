//! Nothing left behind: every command that writes an output, killed with SIGKILL at
//! seeded points and at each of its first write stages, then run again to the same
//! target, leaves the folder it writes in holding exactly what an uninterrupted run
//! leaves (issue 36): no `NAME.partial-PID` staging, no `.NAME.lock`, no `NAME.old-PID`
//! of a swap cut in the middle.

use crate::common::{feedlab, root, small_scenario_with_anomalies, stderr, write_scenario};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Every path under `dir`, relative to it (folders included), sorted.
fn listing(dir: &Path) -> Vec<String> {
    walk_all(dir, false)
}

/// [`listing`] of a folder a live run is writing in: a folder renamed or removed while
/// it is walked is passed over instead of failing the test.
fn listing_while_running(dir: &Path) -> Vec<String> {
    walk_all(dir, true)
}

fn walk_all(dir: &Path, tolerant: bool) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, tolerant: bool, out: &mut Vec<String>) {
        let entries = match std::fs::read_dir(dir) {
            Ok(entries) => entries,
            Err(_) if tolerant => return,
            Err(error) => panic!("list {}: {error}", dir.display()),
        };
        for entry in entries {
            let Ok(entry) = entry else {
                assert!(tolerant, "an entry of {} could not be read", dir.display());
                continue;
            };
            let path = entry.path();
            out.push(path.strip_prefix(root).expect("inside").display().to_string());
            if path.is_dir() {
                walk(root, &path, tolerant, out);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, tolerant, &mut out);
    out.sort();
    out
}

/// What the commands read: a small dataset, a detector config and a model trained on it,
/// CSV files to import and a small study, written once.
struct Inputs {
    _tmp: tempfile::TempDir,
    scenario: PathBuf,
    data: PathBuf,
    config: PathBuf,
    model: PathBuf,
    csv: Vec<PathBuf>,
    study: PathBuf,
}

fn inputs() -> &'static Inputs {
    static INPUTS: OnceLock<Inputs> = OnceLock::new();
    INPUTS.get_or_init(|| {
        let tmp = tempfile::tempdir().expect("temp dir");
        let dir = tmp.path();
        let scenario = write_scenario(dir, "s.toml", &small_scenario_with_anomalies(2, 5, &["system_freeze"]));
        let data = dir.join("data");
        crate::common::generate(&scenario, &data, &[]);
        let config = dir.join("c.toml");
        std::fs::write(&config, "[model]\nhidden = 8\n[training]\nmax_epochs = 3\nbatch_size = 8\n[threshold]\ncross_fit_groups = 0\n")
            .expect("config");
        let model = dir.join("model");
        let out = feedlab(&["train", "--data", &s(&data), "--channels", "features4", "--config", &s(&config), "--out", &s(&model)]);
        assert!(out.status.success(), "train: {}", stderr(&out));
        let mut csv = Vec::new();
        for (name, anomalous) in [("normal_0.csv", false), ("normal_1.csv", false), ("test_0.csv", true)] {
            let rows: String = (0..600)
                .map(|k| {
                    let t = k as f64 * 0.1;
                    let label = u8::from(anomalous && (300..340).contains(&k));
                    format!("{t:.1},{:.5},{:.5},{label}\n", (t * 0.7).sin() + f64::from(label), (t * 0.3).cos())
                })
                .collect();
            let path = dir.join(name);
            std::fs::write(&path, format!("time_s,a,b,label\n{rows}")).expect("csv");
            csv.push(path);
        }
        let study_dir = dir.join("study");
        std::fs::create_dir_all(&study_dir).expect("study folder");
        let study = crate::common::small_study(&study_dir);
        let out = feedlab(&["experiment", &s(&study), "--out", &s(&dir.join("study-first-run"))]);
        assert!(out.status.success(), "the study's first run (it generates its dataset): {}", stderr(&out));
        Inputs { _tmp: tmp, scenario, data, config, model, csv, study }
    })
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Runs `first(OUT)` to the end in a fresh folder, then kills it with SIGKILL in other
/// fresh folders and runs `again(OUT)` to the end there, comparing what each folder
/// holds with what the uninterrupted run left:
/// - once for each seed, after a seeded share of the uninterrupted run's time (such a
///   kill may land before the output is begun, while it is written or, under a loaded
///   suite, after the run ended);
/// - at each of its first write stages, in turn: when what the folder holds beyond the
///   uninterrupted run's (staging, a lock, a half-written file) changes for the first,
///   second, … time, so that every command is seen killed mid-write whatever the
///   machine's load, and not only at its first write.
fn killed_then_rerun_leaves_what_a_whole_run_leaves(
    name: &str,
    seeds: &[u64],
    first: impl Fn(&Path) -> Vec<String>,
    again: impl Fn(&Path) -> Vec<String>,
) {
    let tmp = tempfile::tempdir().expect("temp dir");
    let whole = tmp.path().join("whole");
    std::fs::create_dir(&whole).expect("folder");
    let started = Instant::now();
    let args = first(&whole.join("out"));
    let out = feedlab(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{name}: {}", stderr(&out));
    let took = started.elapsed();
    let expected = listing(&whole);
    let rerun_and_compare = |dir: &Path, when: &str| {
        let args = again(&dir.join("out"));
        let out = feedlab(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(out.status.success(), "{name}: rerun after a kill {when}: {}", stderr(&out));
        assert_eq!(listing(dir), expected, "{name}: killed {when}, then run again");
    };
    for &seed in seeds {
        let dir = tmp.path().join(format!("killed-{seed}"));
        std::fs::create_dir(&dir).expect("folder");
        // A share of the whole run's time from 5% to 95%, drawn from the seed.
        let share = 0.05 + 0.9 * ((seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f64 / (1u64 << 24) as f64);
        let mut child = spawn_quiet(&first(&dir.join("out")));
        std::thread::sleep(Duration::from_secs_f64(took.as_secs_f64() * share));
        child.kill().expect("SIGKILL");
        child.wait().expect("reaped");
        rerun_and_compare(&dir, &format!("at {:.0}% of its time", 100.0 * share));
    }
    for stage in 1..=MID_WRITE_STAGES {
        let dir = tmp.path().join(format!("killed-mid-write-{stage}"));
        std::fs::create_dir(&dir).expect("folder");
        // Every command must be caught at its first stage; a short one may end before a later.
        let attempts = if stage == 1 { MID_WRITE_ATTEMPTS } else { 1 };
        match kill_while_writing(&dir, &expected, stage, attempts, || first(&dir.join("out"))) {
            Some(left) => rerun_and_compare(&dir, &format!("at its write stage {stage} (it left {left:?})")),
            None if stage == 1 => {
                panic!("{name}: in {MID_WRITE_ATTEMPTS} runs, none was seen writing something an uninterrupted run does not leave")
            }
            None => break,
        }
    }
}

/// How many write stages [`kill_while_writing`] kills a command at, in separate runs.
const MID_WRITE_STAGES: usize = 8;

/// How many runs [`kill_while_writing`] starts at the first stage before it gives up.
const MID_WRITE_ATTEMPTS: usize = 10;

/// Starts `args()` in the empty folder `dir`, up to `attempts` times, watching what `dir`
/// holds that `expected` does not (staging, a lock, a half-written file). Each change of
/// that set is a write stage; the run is killed when it reaches stage `stage`. Returns
/// what the kill left that an uninterrupted run does not (at stage 1, only a kill that
/// left something counts), or None if no run was caught at that stage before it ended.
fn kill_while_writing(
    dir: &Path,
    expected: &[String],
    stage: usize,
    attempts: usize,
    args: impl Fn() -> Vec<String>,
) -> Option<Vec<String>> {
    let extra = || listing_while_running(dir).into_iter().filter(|p| !expected.contains(p)).collect::<Vec<_>>();
    for _ in 0..attempts {
        for entry in std::fs::read_dir(dir).expect("list") {
            let path = entry.expect("entry").path();
            if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) }.expect("emptied");
        }
        let mut child = spawn_quiet(&args());
        let (mut seen, mut last) = (0, Vec::new());
        while child.try_wait().expect("status").is_none() {
            let now = extra();
            if !now.is_empty() && now != last {
                seen += 1;
                last = now;
                if seen == stage {
                    break;
                }
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        child.kill().expect("SIGKILL");
        child.wait().expect("reaped");
        // Between the look and the kill, the run may have finished what it was writing:
        // the first stage is tried again then, so that one kill surely lands mid-write.
        let left = extra();
        if seen == stage && (stage > 1 || !left.is_empty()) {
            return Some(left);
        }
    }
    None
}

fn spawn_quiet(args: &[String]) -> std::process::Child {
    std::process::Command::new(env!("CARGO_BIN_EXE_feedlab"))
        .args(args)
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawned")
}

fn with(mut args: Vec<String>, extra: &[&str]) -> Vec<String> {
    args.extend(extra.iter().map(|x| x.to_string()));
    args
}

#[test]
fn generate_killed_then_forced_leaves_one_dataset() {
    let i = inputs();
    let first = |out: &Path| vec!["generate".into(), "--scenario".into(), s(&i.scenario), "--out".into(), s(out)];
    killed_then_rerun_leaves_what_a_whole_run_leaves("generate", &[1, 2, 3], first, |out| with(first(out), &["--force"]));
}

#[test]
fn generate_resumed_and_sharded_leave_one_dataset() {
    let i = inputs();
    let resume = |out: &Path| {
        vec!["generate".into(), "--scenario".into(), s(&i.scenario), "--out".into(), s(out), "--resume".into(), "--jobs".into(), "2".into()]
    };
    killed_then_rerun_leaves_what_a_whole_run_leaves("generate --resume", &[4, 5], resume, resume);
    let shard =
        |out: &Path| vec!["generate".into(), "--scenario".into(), s(&i.scenario), "--out".into(), s(out), "--shard".into(), "0/1".into()];
    // A shard killed after it finished is already written: the rerun a user makes (the
    // refusal says so) skips it with --resume.
    killed_then_rerun_leaves_what_a_whole_run_leaves("generate --shard", &[6, 7], shard, |out| with(shard(out), &["--resume"]));
}

#[test]
fn train_score_and_import_killed_then_rerun_leave_one_output() {
    let i = inputs();
    let train = |out: &Path| {
        vec![
            "train".into(),
            "--data".into(),
            s(&i.data),
            "--channels".into(),
            "features4".into(),
            "--config".into(),
            s(&i.config),
            "--out".into(),
            s(out),
        ]
    };
    killed_then_rerun_leaves_what_a_whole_run_leaves("train", &[8, 9, 10], train, |out| with(train(out), &["--force"]));
    let score = |out: &Path| {
        vec!["score".into(), "--model".into(), s(&i.model), "--data".into(), s(&i.data), "--out".into(), format!("{}.parquet", s(out))]
    };
    killed_then_rerun_leaves_what_a_whole_run_leaves("score", &[11, 12, 15], score, score);
    let import = |out: &Path| {
        let mut args = vec!["import".to_string(), "--input".into()];
        args.extend(i.csv.iter().map(|p| s(p)));
        args.extend(["--out".into(), s(out), "--time-column".into(), "time_s".into(), "--train-files".into(), "normal_*".into()]);
        args
    };
    killed_then_rerun_leaves_what_a_whole_run_leaves("import", &[13, 14], import, |out| with(import(out), &["--force"]));
}

#[test]
fn a_study_killed_then_rerun_leaves_one_results_folder() {
    let i = inputs();
    let study = |out: &Path| vec!["experiment".into(), s(&i.study), "--out".into(), s(out), "--jobs".into(), "2".into()];
    killed_then_rerun_leaves_what_a_whole_run_leaves("experiment", &[15, 16], study, study);
}
