//! The Table I study scaled down (experiments/quick.toml): one command from scenario to
//! report, resumable, independent of the thread count, and gated by the committed
//! baseline so a change that weakens any detector fails the suite.

use crate::common;

use crate::common::{feedlab, root, stderr};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

struct Run {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    experiment: PathBuf,
    out: PathBuf,
}

/// experiments/quick.toml with its scenario and dataset moved so the run writes only
/// into `dir` (the dataset into `data`), with `edit` applied to its text.
fn copy_experiment_as(dir: &Path, data: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/quick.toml")).expect("quick experiment");
    let scenario = root().join("scenarios/quick.toml");
    let text = text
        .replace("scenario = \"../scenarios/quick.toml\"", &format!("scenario = {:?}", scenario.display().to_string()))
        .replace("dataset = \"../out/quick\"", &format!("dataset = {:?}", data.display().to_string()));
    let path = dir.join(name);
    std::fs::write(&path, edit(text)).expect("experiment written");
    path
}

fn copy_experiment(dir: &Path) -> PathBuf {
    copy_experiment_as(dir, &dir.join("data"), "quick.toml", |t| t)
}

/// The gate as the suite runs it: re-run the quick experiment against the baseline.
fn gated_run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let experiment = copy_experiment(dir.path());
        let out = dir.path().join("results");
        let output = feedlab(&[
            "regress",
            "--baseline",
            "experiments/baselines/quick.json",
            "--experiment",
            &experiment.display().to_string(),
            "--out",
            &out.display().to_string(),
            "--jobs",
            "2",
        ]);
        assert!(
            output.status.success(),
            "the quick experiment fell below its baseline:\n{}\n{}",
            String::from_utf8_lossy(&output.stdout),
            stderr(&output)
        );
        Run { dir: dir.path().to_path_buf(), _dir: dir, experiment, out }
    })
}

fn results(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("results.json")).expect("JSON")
}

fn aucs(v: &Value) -> Vec<(String, String, f64)> {
    v["rows"]
        .as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            (r["input"].as_str().unwrap().to_string(), r["method"].as_str().unwrap().to_string(), r["summary"]["auc"].as_f64().unwrap())
        })
        .collect()
}

#[test]
fn the_quick_study_meets_its_committed_baseline_and_writes_its_report() {
    let run = gated_run();
    for file in ["table.md", "results.csv", "results.json", "experiment.toml", "roc_features4.png", "roc_raw17.png", "thresholds_raw17.png"]
    {
        assert!(run.out.join(file).is_file(), "{file} missing");
    }
    let v = results(&run.out.join("results.json"));
    let rows = aucs(&v);
    assert_eq!(rows.len(), 2 * 8, "every method on both inputs");
    let table = std::fs::read_to_string(run.out.join("table.md")).expect("table");
    assert!(table.contains("| features4 |") && table.contains("LSTM-VAE"));
    for row in v["rows"].as_array().expect("rows") {
        let (auc, lo, hi) = (
            row["summary"]["auc"].as_f64().unwrap(),
            row["summary"]["auc_interval"]["lo"].as_f64().unwrap(),
            row["summary"]["auc_interval"]["hi"].as_f64().unwrap(),
        );
        assert!(lo <= auc && auc <= hi, "{}: {auc} outside [{lo}, {hi}]", row["method"]);
        // The gate is sized so that the LSTM-VAE's interval on the 17 signals is at
        // most +-0.03 (on the 4 features, where people differ more, it is wider).
        if row["method"] == "lstm_vae" && row["input"] == "raw17" {
            assert!((hi - lo) / 2.0 <= 0.03, "{}: interval [{lo}, {hi}] wider than +-0.03", row["input"]);
        }
    }
    assert_eq!(v["comparisons"].as_array().expect("comparisons").len(), 2 * 28, "every pair of methods on both inputs");
    // The difficulty report: a one-liner per anomaly type, the nuisance cues (3 + 17
    // initial values), the ICC of each descriptor, and detection by size per method.
    let d = &v["difficulty"];
    assert_eq!(d["one_liner_per_type"].as_object().expect("one-liners").len(), 12);
    assert_eq!(d["nuisance"].as_array().expect("nuisance").len(), 20);
    assert_eq!(d["icc"].as_object().expect("icc").len(), 9, "the signal descriptors; an ideal dataset records no behaviour");
    assert_eq!(d["between_cv"].as_object().expect("between-person CV").len(), 9);
    for row in v["rows"].as_array().expect("rows") {
        assert_eq!(row["by_severity"].as_object().expect("terciles").len(), 12, "{}", row["method"]);
    }
    assert!(table.contains("## Difficulty") && table.contains("Best one-liner per anomaly type"), "{table}");
    assert!(table.contains("Paired AUC differences") && table.contains("False alarms on held-out people at the calibrated c"), "{table}");
    // Every method has a c chosen across people, checked on all 10 held-out people with
    // exact intervals and the adaptations; the LSTM-VAE's own c is reported beside it.
    for row in v["rows"].as_array().expect("rows") {
        let c = &row["summary"]["calibration"];
        assert_eq!(c["per_person"].as_array().map(Vec::len), Some(10), "{}: {c}", row["method"]);
        // The rate, its interval and the people's counts are one set of numbers: the
        // flagged normal executions over all of them, the exact interval of those counts,
        // and the per-person counts summing to both.
        let (lo, hi) = (c["false_alarm_interval"]["lo"].as_f64().expect("lo"), c["false_alarm_interval"]["hi"].as_f64().expect("hi"));
        let rate = c["false_alarm_rate"].as_f64().expect("rate");
        let count = |v: &Value| v.as_u64().expect("a count") as usize;
        let (normal, flagged) = (count(&c["false_alarms"][0]), count(&c["false_alarms"][1]));
        let people = c["per_person"].as_array().expect("per person");
        let summed = people.iter().fold((0, 0), |(n, f), p| (n + count(&p[1]), f + count(&p[2])));
        assert_eq!(summed, (normal, flagged), "{}: the people's counts do not sum to the totals", row["method"]);
        assert!((rate - flagged as f64 / normal as f64).abs() < 1e-12, "{}: rate {rate}, counts {flagged}/{normal}", row["method"]);
        let (exact_lo, exact_hi) = feedlab_detector::calibration::clopper_pearson(flagged, normal, 0.95);
        assert!(
            (lo - exact_lo).abs() < 1e-9 && (hi - exact_hi).abs() < 1e-9,
            "{}: [{lo}, {hi}] is not {flagged}/{normal}'s",
            row["method"]
        );
        let ks: Vec<u64> = c["adapted"].as_array().expect("adapted").iter().filter_map(|a| a["k"].as_u64()).collect();
        assert_eq!(ks, [0, 1, 3, 5], "{}", row["method"]);
        let own = row["method"].as_str().is_some_and(|m| m.starts_with("lstm_vae"));
        assert_eq!(row["summary"]["calibration_within"].is_object(), own, "{}", row["method"]);
    }
    assert!(run.out.join("false_alarms_raw17.png").is_file() && run.out.join("false_alarms_features4.png").is_file());
    // RANDOM is chance, whatever the data; every learnt method must beat it.
    for (input, method, auc) in &rows {
        assert!((0.0..=1.0).contains(auc), "{input} {method}: {auc}");
        if method != "random" {
            assert!(*auc > 0.6, "{input} {method}: AUC {auc}");
        }
    }
}

#[test]
fn a_second_run_resumes_from_the_cached_folds_and_one_thread_gives_the_same_table() {
    let run = gated_run();
    let first = results(&run.out.join("results.json"));
    let again = feedlab(&["experiment", &run.experiment.display().to_string(), "--out", &run.out.display().to_string()]);
    assert!(again.status.success(), "{}", stderr(&again));
    let second = results(&run.out.join("results.json"));
    assert_eq!(aucs(&first), aucs(&second));
    assert!(second["duration_secs"].as_f64().unwrap() < first["duration_secs"].as_f64().unwrap() / 4.0, "the cached folds were not reused");

    let single = run.dir.join("single");
    let output = feedlab(&["experiment", &run.experiment.display().to_string(), "--out", &single.display().to_string(), "--jobs", "1"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(aucs(&first), aucs(&results(&single.join("results.json"))));
}

#[test]
fn the_study_can_be_looked_at_in_rerun() {
    let run = gated_run();
    let rrd_path = run.dir.join("study.rrd");
    let output = feedlab(&[
        "experiment",
        &run.experiment.display().to_string(),
        "--out",
        &run.out.display().to_string(),
        "--save",
        &rrd_path.display().to_string(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let rows = common::rows(&rrd_path, &run.dir);
    let v = results(&run.out.join("results.json"));
    for row in v["rows"].as_array().expect("rows") {
        let (input, method) = (row["input"].as_str().unwrap(), row["method"].as_str().unwrap());
        let points = row["summary"]["roc"].as_array().expect("roc").len();
        assert_eq!(common::count(&rows, &format!("/results/{input}/roc/{method}"), "Scalars:scalars"), points, "{input} {method}");
    }
    assert_eq!(common::count(&rows, "/results/table", "TextDocument"), 1);
    // RANDOM misses or falsely flags some executions at any operating point.
    let failures =
        rows.keys().filter(|(e, c)| e.starts_with("/failures/") && e.ends_with("/summary") && c.contains("TextDocument")).count();
    assert!(failures > 0, "no failure entity");
    let random = rows.keys().find(|(e, _)| e.starts_with("/failures/raw17/random/")).expect("a RANDOM failure").0.clone();
    let id = random.split('/').nth(4).expect("an execution id");
    let dataset = feedlab_dataset::store::read(&run.dir.join("data")).expect("dataset");
    let n = dataset.executions.iter().find(|e| format!("{:04}", e.info.execution_id) == id).expect("the execution").samples.len();
    assert_eq!(
        common::count(&rows, &format!("/executions/{id}/signals/force/force_z_n"), "Scalars:scalars"),
        n,
        "the failed execution's signals"
    );
}

fn regress_results(baseline: &Value, current: &Value, dir: &Path) -> std::process::Output {
    let (b, c) = (dir.join("baseline.json"), dir.join("current.json"));
    std::fs::write(&b, serde_json::to_string(baseline).unwrap()).unwrap();
    std::fs::write(&c, serde_json::to_string(current).unwrap()).unwrap();
    feedlab(&["regress", "--baseline", &b.display().to_string(), "--results", &c.display().to_string()])
}

fn row_mut<'a>(v: &'a mut Value, input: &str, method: &str) -> &'a mut Value {
    v["rows"].as_array_mut().expect("rows").iter_mut().find(|r| r["input"] == input && r["method"] == method).expect("row")
}

#[test]
fn the_gate_fails_with_a_readable_diff_when_an_auc_really_falls() {
    let dir = tempfile::tempdir().expect("temp dir");
    let baseline = results(&root().join("experiments/baselines/quick.json"));
    let output = regress_results(&baseline, &baseline, dir.path());
    assert!(output.status.success(), "the baseline against itself: {}", stderr(&output));
    // Half of the anomalous executions of every participant lose their lead: a real
    // fall, on every participant, that no resampling explains.
    let mut weaker = baseline.clone();
    let row = row_mut(&mut weaker, "raw17", "lstm_vae");
    let mut i = 0;
    for s in row["summary"]["statistics"].as_array_mut().expect("statistics") {
        if !s["anomaly_type"].is_null() {
            i += 1;
            if i % 2 == 0 {
                s["statistic"] = Value::from(-1e9);
            }
        }
    }
    let output = regress_results(&baseline, &weaker, dir.path());
    assert!(!output.status.success(), "a real fall passed the gate");
    let stdout = String::from_utf8_lossy(&output.stdout);
    // Every overall AUC is listed first; then the falls, this one among them.
    let (_, fell) = stdout.split_once("fell:").unwrap_or_else(|| panic!("no list of falls: {stdout}"));
    assert!(
        fell.lines().any(|l| l.starts_with("raw17") && l.contains("lstm_vae ") && l.contains("overall") && l.contains('[')),
        "{stdout}"
    );
    assert!(!fell.lines().any(|l| l.contains("nominal_band")), "an unchanged method listed as fallen: {stdout}");
    assert!(stderr(&output).contains("fell below"), "{}", stderr(&output));

    // A NaN AUC fails.
    let mut nan = baseline.clone();
    row_mut(&mut nan, "features4", "ae")["summary"]["auc"] = Value::from("NaN");
    let output = regress_results(&baseline, &nan, dir.path());
    assert!(!output.status.success(), "a NaN AUC passed the gate");
    assert!(String::from_utf8_lossy(&output.stdout).contains("NaN"));

    // A baseline of another protocol version is refused.
    let mut old = baseline.clone();
    old.as_object_mut().unwrap().remove("protocol_version");
    let output = regress_results(&old, &baseline, dir.path());
    assert!(!output.status.success() && stderr(&output).contains("protocol version 1"), "{}", stderr(&output));
}

/// The committed baseline restricted to the LSTM-VAE on raw17, for the re-runs below.
fn lstm_vae_raw17_baseline() -> Value {
    let mut v = results(&root().join("experiments/baselines/quick.json"));
    v["rows"].as_array_mut().unwrap().retain(|r| r["input"] == "raw17" && r["method"] == "lstm_vae");
    v
}

fn lstm_vae_raw17_only(text: String) -> String {
    text.replace("inputs = [\"features4\", \"raw17\"]", "inputs = [\"raw17\"]").replace(
        "methods = [\"random\", \"osvm\", \"hmm_gp\", \"ae\", \"encdec_ad\", \"lstm_vae\", \"lstm_vae_fixed\"]",
        "methods = [\"lstm_vae\"]",
    )
}

fn regress_rerun(baseline: &Value, experiment: &Path, dir: &Path) -> std::process::Output {
    let b = dir.join(format!("{}-baseline.json", experiment.file_stem().unwrap().to_string_lossy()));
    std::fs::write(&b, serde_json::to_string(baseline).unwrap()).unwrap();
    let out = dir.join(format!("{}-results", experiment.file_stem().unwrap().to_string_lossy()));
    feedlab(&[
        "regress",
        "--baseline",
        &b.display().to_string(),
        "--experiment",
        &experiment.display().to_string(),
        "--out",
        &out.display().to_string(),
        "--jobs",
        "2",
    ])
}

#[test]
fn the_gate_passes_another_training_seed_and_fails_a_model_trained_for_one_epoch() {
    let run = gated_run();
    let baseline = lstm_vae_raw17_baseline();
    let data = run.dir.join("data");
    // Noise: the same code with another training seed.
    let reseeded = copy_experiment_as(&run.dir, &data, "reseeded.toml", |t| {
        lstm_vae_raw17_only(t.replace("max_epochs = 100", "max_epochs = 100\nseed = 99"))
    });
    let output = regress_rerun(&baseline, &reseeded, &run.dir);
    assert!(output.status.success(), "another seed failed the gate:\n{}\n{}", String::from_utf8_lossy(&output.stdout), stderr(&output));
    // A real fall: one epoch of training.
    let weakened =
        copy_experiment_as(&run.dir, &data, "weakened.toml", |t| lstm_vae_raw17_only(t.replace("max_epochs = 100", "max_epochs = 1")));
    let output = regress_rerun(&baseline, &weakened, &run.dir);
    assert!(!output.status.success(), "a model trained for one epoch passed the gate:\n{}", String::from_utf8_lossy(&output.stdout));
    assert!(String::from_utf8_lossy(&output.stdout).contains("lstm_vae"), "{}", String::from_utf8_lossy(&output.stdout));
}

#[test]
fn a_study_that_would_pretrain_on_its_test_set_is_refused() {
    let run = gated_run();
    let overlapping = copy_experiment_as(&run.dir, &run.dir.join("data"), "overlap.toml", |t| {
        t.replace("pretrain_set = \"pretrain\"", "pretrain_set = \"train\"")
    });
    let out = run.dir.join("overlap-results");
    let output = feedlab(&["experiment", &overlapping.display().to_string(), "--out", &out.display().to_string()]);
    assert!(!output.status.success(), "a study pre-training on its evaluated set ran");
    assert!(stderr(&output).contains("both `train`"), "{}", stderr(&output));
    assert!(!out.exists());
}

#[test]
fn a_fold_cached_by_another_build_is_recomputed_not_served() {
    let run = gated_run();
    let copy = run.dir.join("stale");
    let folds = copy.join("folds");
    std::fs::create_dir_all(&folds).unwrap();
    // The cached results only: the fold models (folders) are not what is served.
    for entry in std::fs::read_dir(run.out.join("folds")).unwrap() {
        let entry = entry.unwrap();
        if entry.path().is_file() {
            std::fs::copy(entry.path(), folds.join(entry.file_name())).unwrap();
        }
    }
    // As another build would have left it: its own key and code, and other margins.
    let path = folds.join("raw17-random-p0.json");
    let mut cached: Value = serde_json::from_str(&std::fs::read_to_string(&path).expect("the RANDOM fold is cached")).unwrap();
    cached["key"] = Value::from("another build's key");
    cached["code"] = Value::from("feedlab 0.0.0 build 000000000000");
    for o in cached["outcomes"]["random"].as_array_mut().unwrap() {
        for m in o["margins"]["margin"].as_array_mut().unwrap() {
            *m = Value::from(0.0);
        }
    }
    std::fs::write(&path, serde_json::to_string(&cached).unwrap()).unwrap();
    let output = feedlab(&["experiment", &run.experiment.display().to_string(), "--out", &copy.display().to_string()]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(String::from_utf8_lossy(&output.stdout).contains("recomputed 1 cached fold"), "{}", String::from_utf8_lossy(&output.stdout));
    assert_eq!(aucs(&results(&run.out.join("results.json"))), aucs(&results(&copy.join("results.json"))));
}

#[test]
fn a_malformed_experiment_is_named_and_nothing_is_written() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "name = \"bad\"\nscenario = \"x.toml\"\ndataset = \"d\"\ninputs = [\"raw17\"]\nmethods = [\"lstm_vae\", \"magic\"]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let output = feedlab(&["experiment", &path.display().to_string(), "--out", &out.display().to_string()]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("bad.toml") && stderr(&output).contains("magic"), "{}", stderr(&output));
    assert!(!out.exists());
}

fn statistics(v: &Value) -> Vec<Value> {
    v["rows"].as_array().expect("rows").iter().map(|r| r["summary"]["statistics"].clone()).collect()
}

#[test]
fn a_study_killed_with_sigkill_resumes_to_the_same_results() {
    let dir = tempfile::tempdir().expect("temp dir");
    let study = common::small_study(dir.path());
    let whole = dir.path().join("whole");
    let output = feedlab(&["experiment", &study.display().to_string(), "--out", &whole.display().to_string(), "--jobs", "2"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let expected = results(&whole.join("results.json"));
    let mut interrupted = 0;
    // Killed once 1, 5 and 12 of its 24 folds are cached.
    for (k, cached) in [1usize, 5, 12].into_iter().enumerate() {
        let out = dir.path().join(format!("killed-{k}"));
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_feedlab"))
            .args(["experiment", &study.display().to_string(), "--out", &out.display().to_string(), "--jobs", "2"])
            .current_dir(root())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawned");
        let folds = out.join("folds");
        let count = || {
            std::fs::read_dir(&folds)
                .map_or(0, |d| d.filter_map(Result::ok).filter(|e| e.file_name().to_string_lossy().ends_with(".json")).count())
        };
        let started = std::time::Instant::now();
        while count() < cached && !out.join("results.json").exists() && started.elapsed().as_secs() < 120 {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        child.kill().expect("SIGKILL");
        child.wait().expect("reaped");
        // Killed half-way: some folds cached, no report yet.
        interrupted += usize::from(out.join("folds").is_dir() && !out.join("results.json").exists());
        let output = feedlab(&["experiment", &study.display().to_string(), "--out", &out.display().to_string(), "--jobs", "2"]);
        assert!(output.status.success(), "rerun after a kill at {cached} cached folds: {}", stderr(&output));
        let again = results(&out.join("results.json"));
        assert_eq!(aucs(&again), aucs(&expected), "killed at {cached} cached folds");
        assert_eq!(statistics(&again), statistics(&expected), "killed at {cached} cached folds");
        let debris: Vec<String> = std::fs::read_dir(out.join("folds"))
            .expect("folds")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".partial-"))
            .collect();
        assert!(debris.is_empty(), "killed at {cached} cached folds, left {debris:?}");
    }
    assert!(interrupted > 0, "no kill landed half-way through the study");
}

/// Runs a Python snippet in the example detector's environment (created on first use).
fn python(args: &[&str]) -> std::process::Output {
    let setup = std::process::Command::new(root().join("examples/python-detector/setup.sh")).output().expect("setup.sh runs");
    assert!(setup.status.success(), "setup.sh: {}", stderr(&setup));
    let interpreter = String::from_utf8_lossy(&setup.stdout).trim().to_string();
    std::process::Command::new(interpreter).args(args).output().expect("python runs")
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("folder");
    for entry in std::fs::read_dir(from).expect("listing") {
        let entry = entry.expect("entry");
        if entry.path().is_dir() {
            copy_dir(&entry.path(), &to.join(entry.file_name()));
        } else {
            std::fs::copy(entry.path(), to.join(entry.file_name())).expect("copied");
        }
    }
}

/// The open door, end to end on the quick study: `feedlab folds`, the example Python
/// detector, `feedlab evaluate`, and `feedlab regress` gating the external method.
#[test]
fn an_external_python_detector_goes_through_the_study_and_its_gate() {
    let run = gated_run();
    let dir = run.dir.join("external");
    let (results_dir, folds, scores) = (dir.join("results"), dir.join("folds.parquet"), dir.join("scores.parquet"));
    // Our methods' folds come from the gated run's cache: only the external part runs.
    copy_dir(&run.out.join("folds"), &results_dir.join("folds"));
    let exp = run.experiment.display().to_string();
    let output = feedlab(&["folds", &exp, "--out", &folds.display().to_string()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let detector = root().join("examples/python-detector/detector.py").display().to_string();
    let output =
        python(&[&detector, &folds.display().to_string(), &run.dir.join("data").display().to_string(), &scores.display().to_string()]);
    assert!(output.status.success(), "detector.py: {}", stderr(&output));
    let evaluate = |scores: &Path, out: &Path| {
        feedlab(&[
            "evaluate",
            &exp,
            "--scores",
            &format!("progress_band={}", scores.display()),
            "--input",
            "raw17",
            "--out",
            &out.display().to_string(),
        ])
    };
    let output = evaluate(&scores, &results_dir);
    assert!(output.status.success(), "{}", stderr(&output));

    let v = results(&results_dir.join("results.json"));
    let row = v["rows"].as_array().expect("rows").iter().find(|r| r["method"] == "progress_band").expect("the external row");
    assert_eq!(row["input"], "raw17");
    let s = &row["summary"];
    let (auc, lo, hi) = (s["auc"].as_f64().unwrap(), s["auc_interval"]["lo"].as_f64().unwrap(), s["auc_interval"]["hi"].as_f64().unwrap());
    assert!(auc > 0.75 && lo <= auc && auc <= hi, "progress_band AUC {auc} [{lo}, {hi}]");
    assert_eq!(s["auc_per_type"].as_object().expect("per type").len(), 12);
    assert!(s["delay_median_s"].as_f64().is_some(), "no delays: {s}");
    // Its c is chosen across people on the cross-fit folds' scores (10 people, 2 groups:
    // 10 study folds, then 20 cross-fits), its own threshold reported beside it.
    // The held-out person is in no cross-fit of their fold, neither trained on nor scored.
    let check = "import pandas as pd, sys\nf = pd.read_parquet(sys.argv[1])\ncross = f[f.calibrates.notna()]\nheld = f[f.calibrates.isna()].groupby('fold').held_out_participant.first()\nseen = (cross.participant_id == cross.calibrates.astype(int).map(held)).sum()\nprint(f.fold.max(), cross.fold.nunique(), bool((cross.calibrates < 10).all()), seen, ','.join(sorted(set(cross.role))))";
    let output = python(&["-c", check, &folds.display().to_string()]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(
        String::from_utf8_lossy(&output.stdout).trim(),
        "29 20 True 0 pretrain,test,train",
        "max fold, cross-fit folds, each calibrating a study fold, rows of the held-out person in them, roles"
    );
    assert_eq!(s["calibration"]["target_false_alarm_rate"].as_f64(), Some(0.05), "{s}");
    // A c chosen on a pool (its median known) is what the k-execution adaptation needs.
    assert_eq!(s["calibration"]["adapted"].as_array().map(Vec::len), Some(4), "c from the cross-fit pool: {s}");
    assert!(s["calibration_within"]["false_alarm_rate"].as_f64().is_some(), "the own threshold beside: {s}");
    assert_eq!(row["by_severity"].as_object().expect("terciles").len(), 12);
    // Ours are all there and unchanged; every pair on raw17 now includes it.
    assert_eq!(aucs(&v).into_iter().filter(|r| r.1 != "progress_band").collect::<Vec<_>>(), aucs(&results(&run.out.join("results.json"))));
    let pairs = v["comparisons"]
        .as_array()
        .expect("comparisons")
        .iter()
        .filter(|c| c["first"] == "progress_band" || c["second"] == "progress_band")
        .count();
    assert_eq!(pairs, 8);
    let table = std::fs::read_to_string(results_dir.join("table.md")).expect("table");
    assert!(table.contains("progress_band"), "{table}");
    assert!(results_dir.join("roc_raw17.png").is_file());

    // The gate: the external method against itself passes; the same detector with its
    // margins turned upside down fails, naming it.
    let baseline = results_dir.join("results.json").display().to_string();
    let output = feedlab(&["regress", "--baseline", &baseline, "--results", &baseline]);
    assert!(output.status.success(), "{}", stderr(&output));
    let flipped = dir.join("flipped.parquet");
    let edit = |code: &str, to: &Path| {
        let snippet = format!("import pandas as pd, sys\ns = pd.read_parquet(sys.argv[1])\n{code}\ns.to_parquet(sys.argv[2], index=False)");
        let output = python(&["-c", &snippet, &scores.display().to_string(), &to.display().to_string()]);
        assert!(output.status.success(), "{}", stderr(&output));
    };
    edit("s['margin'] = -s['margin']\ns = s.drop(columns='threshold')", &flipped);
    let worse = dir.join("worse");
    copy_dir(&run.out.join("folds"), &worse.join("folds"));
    let output = evaluate(&flipped, &worse);
    assert!(output.status.success(), "{}", stderr(&output));
    let output = feedlab(&["regress", "--baseline", &baseline, "--results", &worse.join("results.json").display().to_string()]);
    assert!(!output.status.success(), "a detector turned upside down passed the gate");
    assert!(String::from_utf8_lossy(&output.stdout).contains("progress_band"));

    // A bad scores file is refused by row and column before any fold runs: nothing is
    // written.
    let bad = dir.join("bad.parquet");
    edit("s.loc[5, 'margin'] = float('nan')", &bad);
    let refused = dir.join("refused");
    let output = evaluate(&bad, &refused);
    assert!(!output.status.success());
    let err = stderr(&output);
    assert!(err.contains("progress_band") && err.contains("row 5") && err.contains("`margin`") && err.contains("NaN"), "{err}");
    assert!(!refused.exists(), "a refused evaluation wrote {}", refused.display());
}

/// What the study measured is what `feedlab detect` does: each fold saves its LSTM-VAE
/// with the c chosen across people, and streaming the held-out person's executions
/// through `feedlab detect` (their samples as logged, with times) gives the margins and
/// alarms the study computed for them.
#[test]
fn detect_on_a_fold_s_model_gives_the_study_s_margins_and_alarms() {
    let run = gated_run();
    let folds = run.out.join("folds");
    let name = std::fs::read_dir(&folds)
        .expect("folds")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("raw17-lstm_vae+lstm_vae_fixed-p") && n.ends_with(".json"))
        .min()
        .expect("an LSTM-VAE fold of raw17");
    let fold: Value = serde_json::from_str(&std::fs::read_to_string(folds.join(&name)).expect("fold")).expect("JSON");
    let model = folds.join(name.replace(".json", ".model"));
    let threshold: Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("threshold.json")).expect("the fold's model")).expect("JSON");
    let outcomes = fold["outcomes"]["lstm_vae"].as_array().expect("outcomes");
    let c = outcomes[0]["calibrated"]["c"].as_f64().expect("the study's c");
    assert_eq!(threshold["calibration"]["c_state_based"].as_f64(), Some(c), "the saved model carries the study's c");

    let dataset = feedlab_dataset::store::read(&run.dir.join("data")).expect("dataset");
    let channels = feedlab_detector::channels::ChannelSet::raw17();
    let by_id: std::collections::BTreeMap<u32, &feedlab_dataset::Execution> =
        dataset.executions.iter().map(|e| (e.info.execution_id, e)).collect();
    let mut input = format!("{},time_s\n", channels.names.join(","));
    for o in outcomes {
        let id = o["margins"]["execution_id"].as_u64().expect("id") as u32;
        let window = channels.window(by_id[&id]).expect("window");
        for (t, row) in window.times_s.iter().zip(&window.values) {
            let values: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
            input += &format!("{},{t:e}\n", values.join(","));
        }
        input += "reset\n";
    }
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_feedlab"))
        .args(["detect", "--model", &model.display().to_string()])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("detect starts");
    std::io::Write::write_all(&mut child.stdin.take().expect("stdin"), input.as_bytes()).expect("streamed");
    let output = child.wait_with_output().expect("detect ends");
    assert!(output.status.success(), "detect: {}", stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    let mut streamed: Vec<Vec<(f64, bool)>> = vec![Vec::new(); outcomes.len()];
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (execution, score, threshold, alarm): (usize, f64, f64, bool) =
            (f[0].parse().unwrap(), f[2].parse().unwrap(), f[3].parse().unwrap(), f[4] == "1");
        streamed[execution].push((score - (threshold - c), alarm));
    }
    let min_steps = 2;
    let mut alarms = 0;
    for (o, steps) in outcomes.iter().zip(&streamed) {
        let margins: Vec<f64> = o["margins"]["margin"].as_array().expect("margins").iter().map(|m| m.as_f64().unwrap()).collect();
        assert_eq!(steps.len(), margins.len(), "execution {}: as many steps streamed as the study scored", o["margins"]["execution_id"]);
        for (k, ((m, _), want)) in steps.iter().zip(&margins).enumerate() {
            // detect prints 4 decimals of the score and of the threshold.
            assert!(
                (m - want).abs() <= 2e-4 + 1e-5 * want.abs(),
                "execution {} step {k}: detect's margin {m}, the study's {want}",
                o["margins"]["execution_id"]
            );
        }
        // The study's alarm: the min_steps-th step whose margin exceeds c.
        let study_alarm = margins.iter().enumerate().filter(|(_, m)| **m > c).nth(min_steps - 1).map(|(k, _)| k);
        let detect_alarm = steps.iter().position(|(_, a)| *a);
        assert_eq!(detect_alarm, study_alarm, "execution {}: alarm step", o["margins"]["execution_id"]);
        alarms += usize::from(study_alarm.is_some());
    }
    assert!(alarms > 0 && alarms < outcomes.len(), "{alarms} of {} executions alarmed: alarms were compared both ways", outcomes.len());
}
