//! The difficulty report's ablation: `[difficulty] ablate` regenerates the study's dataset
//! with one part of the realism ideal, runs the nominal band and the LSTM-VAE on it, and
//! reports each AUC against the realistic dataset's with a paired interval.

use crate::common::{feedlab, small_scenario_with_anomalies, stderr, write_scenario};
use serde_json::Value;
use std::path::Path;

fn experiment(dir: &Path, ablate: &str) -> std::path::PathBuf {
    let types = ["touch_by_user", "sound_from_user", "system_freeze", "utensil_miss_by_system_fault"];
    // 20 normal, 5 per person: a cross-fit of c fitted on one person still has the 4
    // normal sequences the LSTM-VAE needs.
    let scenario = write_scenario(dir, "s.toml", &small_scenario_with_anomalies(4, 20, &types).replace("anomalous = 4", "anomalous = 8"));
    let text = format!(
        r#"name = "ablation"
scenario = {:?}
dataset = {:?}
inputs = ["features4"]
methods = ["nominal_band", "lstm_vae"]

[lstm_vae.model]
hidden = 4
steps = 35

[lstm_vae.training]
batch_size = 8
max_epochs = 3

[difficulty]
ablate = [{ablate}]
"#,
        scenario.display().to_string(),
        dir.join("data").display().to_string()
    );
    let path = dir.join("ablation.toml");
    std::fs::write(&path, text).expect("experiment written");
    path
}

#[test]
fn an_ablation_regenerates_the_dataset_with_one_part_ideal_and_reports_paired_differences() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let path = experiment(tmp.path(), "\"people\"");
    let out = tmp.path().join("results");
    let output = feedlab(&["experiment", &path.display().to_string(), "--out", &out.display().to_string()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).expect("results")).expect("json");
    let ablation = v["ablation"].as_array().expect("ablation");
    assert_eq!(ablation.len(), 1);
    let people = &ablation[0];
    assert_eq!(people["part"], "people");
    let methods: Vec<&str> = people["rows"].as_array().expect("rows").iter().map(|r| r["method"].as_str().expect("method")).collect();
    assert_eq!(methods, ["nominal_band", "lstm_vae"]);
    for d in people["differences"].as_array().expect("differences") {
        let (diff, lo, hi) = (
            d["difference"]["difference"].as_f64(),
            d["difference"]["interval"]["lo"].as_f64(),
            d["difference"]["interval"]["hi"].as_f64(),
        );
        let (diff, lo, hi) = (diff.expect("difference"), lo.expect("lo"), hi.expect("hi"));
        assert!(lo <= diff && diff <= hi && (-1.0..=1.0).contains(&diff), "{d}");
    }
    // The regenerated dataset sits beside the study's and says what it is.
    let ablated = tmp.path().join("data-ideal-people");
    // Its one-liner count is the difficulty report of that dataset, not of the realistic one.
    let difficulty =
        feedlab_detector::difficulty::assess(&feedlab_dataset::store::read(&ablated).expect("dataset").executions, &Default::default());
    let solved = difficulty.one_liner_per_type.values().filter(|c| c.auc >= 0.95).count();
    assert_eq!(people["one_liner_solved"].as_u64(), Some(solved as u64), "{difficulty:?}");
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(ablated.join("manifest.json")).expect("manifest")).expect("json");
    let scenario = manifest["source"]["scenario_toml"].as_str().expect("scenario text");
    assert!(scenario.contains("ideal_parts = [\"people\"]"), "{scenario}");
    let dataset = feedlab_dataset::store::read(&ablated).expect("dataset");
    for e in &dataset.executions {
        assert!(!e.info.behaviour.contains_key("take_s"), "the scripted person drew traits: {:?}", e.info.behaviour);
    }
    // Its folds are cached apart from the realistic study's, which share their names.
    let cached = |dir: &Path| std::fs::read_dir(dir).map_or(0, |d| d.filter(|e| e.as_ref().is_ok_and(|e| e.path().is_file())).count());
    assert_eq!((cached(&out.join("folds")), cached(&out.join("folds/ideal-people"))), (8, 8), "4 folds × 2 methods each");
    let table = std::fs::read_to_string(out.join("table.md")).expect("table");
    assert!(table.contains("Ablation: one part of reality switched back to ideal") && table.contains("| people |"), "{table}");
}

#[test]
fn an_ablation_of_an_unknown_or_repeated_part_is_refused_before_any_work() {
    let tmp = tempfile::tempdir().expect("temp dir");
    for (ablate, named) in [("\"poeple\"", "poeple"), ("\"clock\", \"clock\"", "`clock` twice")] {
        let path = experiment(tmp.path(), ablate);
        let out = tmp.path().join("results");
        let output = feedlab(&["experiment", &path.display().to_string(), "--out", &out.display().to_string()]);
        assert!(!output.status.success());
        assert!(stderr(&output).contains(named), "{}", stderr(&output));
        assert!(!out.exists() && !tmp.path().join("data").exists());
    }
}
