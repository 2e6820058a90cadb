//! The cross-robot study (experiments/cross_robot.toml's mechanism): detectors trained on
//! one robot's executions and tested on another robot's executions of the held-out
//! person, beside the within-robot rows.

use crate::common;

use crate::common::{feedlab, root, stderr};
use serde_json::Value;
use std::path::Path;

/// An experiment on the quick scenario's PR2 dataset at `pr2`, the nominal band on the 17
/// signals, with `transfer` appended.
fn write_experiment(dir: &Path, name: &str, transfer: &str) -> std::path::PathBuf {
    let quoted = |p: &Path| format!("{:?}", p.display().to_string());
    let text = format!(
        "name = \"{name}\"\nscenario = {}\ndataset = {}\ninputs = [\"raw17\"]\nmethods = [\"nominal_band\"]\n\n[baselines]\nsteps = 70\n{transfer}",
        quoted(&root().join("scenarios/quick.toml")),
        quoted(&dir.join("pr2")),
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).expect("written");
    path
}

fn transfer(dir: &Path, name: &str, other: &str) -> String {
    format!(
        "\n[transfer]\nname = \"{name}\"\nother = \"{other}\"\nscenario = {:?}\ndataset = {:?}\n",
        root().join("scenarios/quick-fr3.toml").display().to_string(),
        dir.join("fr3").display().to_string()
    )
}

fn run(experiment: &Path, out: &Path) -> Value {
    let output = feedlab(&["experiment", &experiment.display().to_string(), "--out", &out.display().to_string(), "--jobs", "2"]);
    assert!(output.status.success(), "{}", stderr(&output));
    serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).expect("results")).expect("JSON")
}

fn auc(results: &Value, input: &str) -> f64 {
    let rows = results["rows"].as_array().expect("rows");
    let row = rows.iter().find(|r| r["input"] == input).unwrap_or_else(|| panic!("no row {input}"));
    row["summary"]["auc"].as_f64().expect("auc")
}

#[test]
fn a_cross_robot_study_trains_on_each_robot_and_tests_on_both() {
    let tmp = tempfile::tempdir().expect("dir");
    let dir = tmp.path();
    let cross = write_experiment(dir, "cross", &transfer(dir, "pr2", "fr3"));
    let results = run(&cross, &dir.join("cross-out"));
    let inputs: Vec<&str> = results["rows"].as_array().expect("rows").iter().map(|r| r["input"].as_str().expect("input")).collect();
    assert_eq!(inputs, ["raw17_pr2_to_pr2", "raw17_pr2_to_fr3", "raw17_fr3_to_fr3", "raw17_fr3_to_pr2"]);
    // Both datasets were generated: the FR3's from its own scenario.
    let manifest = std::fs::read_to_string(dir.join("fr3/manifest.json")).expect("the FR3 dataset");
    assert!(manifest.contains("robot = \\\"fr3\\\""), "the FR3 dataset's scenario names its robot");

    // Within the PR2, the study is the ordinary one: the same folds, the same AUC.
    let plain = run(&write_experiment(dir, "plain", ""), &dir.join("plain-out"));
    assert_eq!(auc(&results, "raw17_pr2_to_pr2"), auc(&plain, "raw17"));
    // Across robots the test executions are the other robot's: another AUC.
    assert_ne!(auc(&results, "raw17_pr2_to_fr3"), auc(&results, "raw17_pr2_to_pr2"));
    assert_ne!(auc(&results, "raw17_fr3_to_pr2"), auc(&results, "raw17_fr3_to_fr3"));
    // The cost of changing robots, paired over participants: across minus within.
    let transfer = results["transfer"].as_array().expect("transfer differences");
    let pairs: Vec<(&str, &str)> =
        transfer.iter().map(|t| (t["across"].as_str().expect("across"), t["within"].as_str().expect("within"))).collect();
    assert_eq!(pairs, [("raw17_pr2_to_fr3", "raw17_pr2_to_pr2"), ("raw17_fr3_to_pr2", "raw17_fr3_to_fr3")]);
    for t in transfer {
        let d = &t["difference"];
        let expected = auc(&results, t["across"].as_str().expect("across")) - auc(&results, t["within"].as_str().expect("within"));
        assert!((d["difference"].as_f64().expect("difference") - expected).abs() < 1e-12, "{t}");
        let (lo, hi) = (d["interval"]["lo"].as_f64().expect("lo"), d["interval"]["hi"].as_f64().expect("hi"));
        assert!(lo.is_finite() && hi.is_finite() && lo <= hi, "an interval [{lo}, {hi}]");
    }
    let table = std::fs::read_to_string(dir.join("cross-out/table.md")).expect("table");
    assert!(table.contains("## Across robots"), "the report shows the differences");
    assert!(plain.get("transfer").is_none(), "a study of one robot has no transfer section");
    for input in ["raw17_pr2_to_pr2", "raw17_fr3_to_fr3"] {
        assert!(auc(&results, input) > 0.8, "{input}: the nominal band works within a robot ({})", auc(&results, input));
    }
}

#[test]
fn a_transfer_between_a_robot_and_itself_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().expect("dir");
    let dir = tmp.path();
    let bad = write_experiment(dir, "bad", &transfer(dir, "pr2", "pr2"));
    let before = common::tree(dir);
    let output = feedlab(&["experiment", &bad.display().to_string(), "--out", &dir.join("out").display().to_string()]);
    assert!(!output.status.success());
    let e = stderr(&output);
    assert!(e.contains("bad.toml") && e.contains("[transfer]") && e.contains("both `pr2`"), "{e}");
    assert_eq!(common::tree(dir), before, "a refused study wrote something");
}
