//! The Table I study scaled down (experiments/quick.toml): one command from scenario to
//! report, resumable, independent of the thread count, and gated by the committed
//! baseline so a change that weakens any detector fails the suite.

mod common;

use common::{feedlab, root, stderr};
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
/// into a temporary folder.
fn copy_experiment(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/quick.toml")).expect("quick experiment");
    let scenario = root().join("scenarios/quick.toml");
    let text = text
        .replace("scenario = \"../scenarios/quick.toml\"", &format!("scenario = {:?}", scenario.display().to_string()))
        .replace("dataset = \"../out/quick\"", &format!("dataset = {:?}", dir.join("data").display().to_string()));
    let path = dir.join("quick.toml");
    std::fs::write(&path, text).expect("experiment written");
    path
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
        .map(|r| (r["input"].as_str().unwrap().to_string(), r["method"].as_str().unwrap().to_string(), r["summary"]["auc"].as_f64().unwrap()))
        .collect()
}

#[test]
fn the_quick_study_meets_its_committed_baseline_and_writes_its_report() {
    let run = gated_run();
    for file in ["table.md", "results.csv", "results.json", "experiment.toml", "roc_features4.png", "roc_raw17.png", "thresholds_raw17.png"] {
        assert!(run.out.join(file).is_file(), "{file} missing");
    }
    let v = results(&run.out.join("results.json"));
    let rows = aucs(&v);
    assert_eq!(rows.len(), 2 * 7, "every method on both inputs");
    let table = std::fs::read_to_string(run.out.join("table.md")).expect("table");
    assert!(table.contains("| features4 |") && table.contains("LSTM-VAE"));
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
    let output = feedlab(&["experiment", &run.experiment.display().to_string(), "--out", &run.out.display().to_string(), "--save", &rrd_path.display().to_string()]);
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
    let failures = rows.keys().filter(|(e, c)| e.starts_with("/failures/") && e.ends_with("/summary") && c.contains("TextDocument")).count();
    assert!(failures > 0, "no failure entity");
    let random = rows.keys().find(|(e, _)| e.starts_with("/failures/raw17/random/")).expect("a RANDOM failure").0.clone();
    let id = random.split('/').nth(4).expect("an execution id");
    let dataset = feedlab_dataset::store::read(&run.dir.join("data")).expect("dataset");
    let n = dataset.executions.iter().find(|e| format!("{:04}", e.info.execution_id) == id).expect("the execution").samples.len();
    assert_eq!(common::count(&rows, &format!("/executions/{id}/signals/force/force_z_n"), "Scalars:scalars"), n, "the failed execution's signals");
}

#[test]
fn the_gate_fails_with_a_readable_diff_when_an_auc_falls() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut better: Value = results(&root().join("experiments/baselines/quick.json"));
    // A baseline 0.05 above the committed one: the committed results then look like a
    // regression of every LSTM-VAE AUC on raw17.
    for row in better["rows"].as_array_mut().expect("rows") {
        if row["method"] == "lstm_vae" && row["input"] == "raw17" {
            let auc = row["summary"]["auc"].as_f64().unwrap();
            row["summary"]["auc"] = Value::from(auc + 0.05);
        }
    }
    let path = dir.path().join("better.json");
    std::fs::write(&path, serde_json::to_string(&better).unwrap()).unwrap();
    let output = feedlab(&["regress", "--baseline", &path.display().to_string(), "--results", "experiments/baselines/quick.json"]);
    assert!(!output.status.success(), "a fall of 0.05 passed the gate");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("raw17") && stdout.contains("lstm_vae") && stdout.contains("overall") && stdout.contains("-0.05"), "{stdout}");
    assert!(stderr(&output).contains("1 of"), "{}", stderr(&output));

    // Within the tolerance it passes.
    let output = feedlab(&["regress", "--baseline", &path.display().to_string(), "--results", "experiments/baselines/quick.json", "--tolerance", "0.06"]);
    assert!(output.status.success(), "{}", stderr(&output));
}

#[test]
fn a_malformed_experiment_is_named_and_nothing_is_written() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, "name = \"bad\"\nscenario = \"x.toml\"\ndataset = \"d\"\ninputs = [\"raw17\"]\nmethods = [\"lstm_vae\", \"magic\"]\n").unwrap();
    let out = dir.path().join("out");
    let output = feedlab(&["experiment", &path.display().to_string(), "--out", &out.display().to_string()]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("bad.toml") && stderr(&output).contains("magic"), "{}", stderr(&output));
    assert!(!out.exists());
}
