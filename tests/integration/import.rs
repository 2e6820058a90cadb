//! `feedlab import` and the point-wise study, end to end, on CSV and Parquet files
//! written here: a few correlated channels with injected level shifts, spikes and drifts.

use crate::common;

use crate::common::{feedlab, stderr};
use feedlab_dataset::series::{Series, TEST_SET, TRAIN_SET};
use feedlab_dataset::series_store;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A small deterministic generator (the tests must not depend on a crate's stream).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Roughly normal (sum of uniforms), mean 0, s.d. 1.
    fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }
}

/// Which anomaly a test file carries.
#[derive(Clone, Copy)]
enum Injected {
    LevelShift,
    Spike,
    Drift,
}

/// Rows of a file: time (s, 10 Hz), three correlated channels, label.
fn rows(n: usize, seed: u64, injected: &[(Injected, usize, usize)]) -> Vec<(f64, [f64; 3], u8)> {
    let mut rng = Lcg(seed);
    (0..n)
        .map(|i| {
            let t = i as f64 / 10.0;
            let phase = 2.0 * std::f64::consts::PI * t / 6.4;
            let s = phase.sin();
            let mut v = [s + 0.05 * rng.normal(), 0.8 * s + 0.3 * phase.cos() + 0.05 * rng.normal(), -0.5 * s + 0.05 * rng.normal()];
            let mut label = 0;
            for &(kind, start, len) in injected {
                if (start..start + len).contains(&i) {
                    label = 1;
                    match kind {
                        Injected::LevelShift => v[0] += 1.0,
                        Injected::Spike => v[1] += 3.0,
                        Injected::Drift => v[2] += 1.5 * (i - start) as f64 / len as f64,
                    }
                }
            }
            (t, v, label)
        })
        .collect()
}

/// Writes `rows` as CSV with `delimiter`; values in Rust's shortest round-trip form.
fn write_csv(path: &Path, delimiter: char, rows: &[(f64, [f64; 3], u8)]) {
    let d = delimiter;
    let mut text = format!("time{d}a{d}b{d}c{d}label\n");
    for (t, v, l) in rows {
        let _ = writeln!(text, "{t}{d}{}{d}{}{d}{}{d}{l}", v[0], v[1], v[2]);
    }
    std::fs::write(path, text).expect("csv written");
}

fn import(args: &[&str]) -> std::process::Output {
    let mut all = vec!["import"];
    all.extend_from_slice(args);
    feedlab(&all)
}

/// Imports `inputs` into `out` with a time column `time` and `normal_*` training files.
fn import_study(inputs: &[String], out: &Path) -> std::process::Output {
    let mut args = vec!["--input".to_string()];
    args.extend(inputs.iter().cloned());
    args.extend(["--out", &s(out), "--time-column", "time", "--train-files", "normal_*"].map(String::from));
    import(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Three normal training files and three test files, one anomaly type each (twice).
fn write_study_files(dir: &Path) -> Vec<PathBuf> {
    let mut paths = Vec::new();
    for k in 0..3 {
        let p = dir.join(format!("normal_{k}.csv"));
        write_csv(&p, ';', &rows(1200, 10 + k, &[]));
        paths.push(p);
    }
    let kinds = [Injected::LevelShift, Injected::Spike, Injected::Drift];
    for (k, kind) in kinds.into_iter().enumerate() {
        let p = dir.join(format!("test_{k}.csv"));
        let len = if matches!(kind, Injected::Spike) { 4 } else { 40 };
        write_csv(&p, ';', &rows(600, 20 + k as u64, &[(kind, 150, len), (kind, 420, len)]));
        paths.push(p);
    }
    paths
}

#[test]
fn csv_values_round_trip_exactly_and_the_files_split_by_glob() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let paths = write_study_files(tmp.path());
    let out = tmp.path().join("ds");
    let inputs: Vec<String> = paths.iter().map(|p| s(p)).collect();
    let output = import_study(&inputs, &out);
    assert!(output.status.success(), "{}", stderr(&output));
    let ds = series_store::read(&out).expect("dataset reads back");
    assert_eq!(ds.manifest.channel_names(), vec!["a", "b", "c"], "the delimiter `;` was sniffed; label and time are not signals");
    assert_eq!(ds.manifest.sample_rate_hz, 10.0);
    assert_eq!(ds.series.len(), 6);
    let train: Vec<&Series> = ds.of_set(TRAIN_SET).collect();
    assert_eq!(train.len(), 3);
    assert_eq!(ds.of_set(TEST_SET).count(), 3);
    // Bit for bit: evenly sampled files are not resampled.
    for (k, series) in ds.series.iter().enumerate() {
        let expected = if k < 3 {
            rows(1200, 10 + k as u64, &[])
        } else {
            let kind = [Injected::LevelShift, Injected::Spike, Injected::Drift][k - 3];
            let len = if matches!(kind, Injected::Spike) { 4 } else { 40 };
            rows(600, 20 + k as u64 - 3, &[(kind, 150, len), (kind, 420, len)])
        };
        assert_eq!(series.len(), expected.len());
        for (i, (t, v, l)) in expected.iter().enumerate() {
            assert_eq!(series.time_s[i].to_bits(), t.to_bits(), "series {k} row {i} time");
            for (c, (got, want)) in series.values[i].iter().zip(v).enumerate() {
                assert_eq!(got.to_bits(), want.to_bits(), "series {k} row {i} channel {c}");
            }
            assert_eq!(series.anomalous[i], *l == 1);
        }
    }
    assert_eq!(ds.manifest.counts.segments, 6);
    // The same import again is refused without --force, and the data is untouched.
    let again = import_study(&inputs, &out);
    assert!(!again.status.success());
    assert!(stderr(&again).contains("already exists"), "{}", stderr(&again));
}

#[test]
fn parquet_iso_times_uneven_sampling_and_a_row_split() {
    use arrow_array::{ArrayRef, Float64Array, Int64Array, StringArray};
    use arrow_schema::{DataType, Field};
    use std::sync::Arc;
    let tmp = tempfile::tempdir().expect("temp dir");
    // Parquet: ISO datetimes at 2 Hz, an integer label, a float signal.
    let n = 20;
    let times: Vec<String> =
        (0..n).map(|i| format!("2020-03-09 10:14:{:02}.{}", 10 + i / 2, if i % 2 == 0 { "000" } else { "500" })).collect();
    let signal: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let label: Vec<i64> = (0..n).map(|i| i64::from((12..15).contains(&i))).collect();
    let change_point: Vec<i64> = (0..n).map(|i| i64::from(i == 12)).collect();
    let parquet = tmp.path().join("run.parquet");
    let columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("stamp", DataType::Utf8, false), Arc::new(StringArray::from(times))),
        (Field::new("x", DataType::Float64, false), Arc::new(Float64Array::from(signal.clone()))),
        (Field::new("anomaly", DataType::Int64, false), Arc::new(Int64Array::from(label))),
        (Field::new("cp", DataType::Int64, false), Arc::new(Int64Array::from(change_point))),
    ];
    feedlab_dataset::parquet_io::write_columns(&parquet, columns).expect("parquet written");
    let out = tmp.path().join("pq");
    let output = import(&[
        "--input",
        &s(&parquet),
        "--out",
        &s(&out),
        "--time-column",
        "stamp",
        "--label-column",
        "anomaly",
        "--change-point-column",
        "cp",
        "--train-rows",
        "8",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let ds = series_store::read(&out).expect("read back");
    assert_eq!(ds.manifest.sample_rate_hz, 2.0);
    let (train, test) = (&ds.series[0], &ds.series[1]);
    assert_eq!((train.set.as_str(), train.len(), test.set.as_str(), test.len()), ("train", 8, "test", 12));
    assert_eq!(test.time_s[0], 4.0, "datetimes count from the file's first row");
    assert_eq!(test.values[3][0].to_bits(), signal[11].to_bits());
    assert_eq!(test.segments(), vec![4..7]);
    assert_eq!(ds.manifest.channel_names(), vec!["x"], "time, label and change point are not signals");
    assert_eq!(test.change_point.iter().position(|&c| c), Some(4));
    assert_eq!(test.change_point.iter().filter(|&&c| c).count(), 1);

    // Uneven sampling of a linear signal: resampled onto the median rate, values exact.
    let mut text = String::from("t|y|label\n");
    let jittered = [0.0, 0.1, 0.21, 0.3, 0.38, 0.5, 0.6, 0.7, 0.83, 0.9, 1.0];
    for (i, t) in jittered.iter().enumerate() {
        let _ = writeln!(text, "{t}|{}|{}", 3.0 * t, u8::from(i == 6));
    }
    let uneven = tmp.path().join("uneven.csv");
    std::fs::write(&uneven, text).expect("written");
    let out = tmp.path().join("uneven");
    let output = import(&["--input", &s(&uneven), "--out", &s(&out), "--time-column", "t", "--train-rows", "4", "--delimiter", "|"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let ds = series_store::read(&out).expect("read back");
    assert_eq!(ds.manifest.sample_rate_hz, 10.0, "the median interval is 0.1 s");
    let test = &ds.series[1];
    for (t, v) in test.time_s.iter().zip(&test.values) {
        assert!((v[0] - 3.0 * t).abs() < 1e-12, "y({t}) = {}", v[0]);
    }
    assert!(test.time_s.windows(2).all(|w| (w[1] - w[0] - 0.1).abs() < 1e-12), "evenly spaced: {:?}", test.time_s);
    assert!(test.anomalous.iter().any(|&a| a));

    // An anomaly-free training file may come without label and change-point columns; a
    // test file may not.
    let normal = tmp.path().join("normal_plain.csv");
    std::fs::write(&normal, "t,y\n0,1\n1,2\n2,3\n").expect("written");
    let labelled = tmp.path().join("run_labelled.csv");
    std::fs::write(&labelled, "t,y,label,cp\n0,1,0,0\n1,5,1,1\n2,3,0,0\n").expect("written");
    let out = tmp.path().join("mixed");
    let output = import(&[
        "--input",
        &s(&normal),
        &s(&labelled),
        "--out",
        &s(&out),
        "--time-column",
        "t",
        "--change-point-column",
        "cp",
        "--train-files",
        "normal_*",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let ds = series_store::read(&out).expect("read back");
    assert_eq!(ds.manifest.channel_names(), vec!["y"]);
    assert_eq!((ds.series[0].set.as_str(), ds.series[0].anomalous.iter().any(|&a| a)), ("train", false));
    assert_eq!(ds.series[1].segments(), vec![1..2]);
    assert_eq!(ds.series[1].change_point, vec![false, true, false]);
}

/// Each malformed file: non-zero exit, a message naming file, line and column, and no
/// output (nor a staging folder) left behind.
#[test]
fn malformed_files_are_named_by_file_line_and_column_and_nothing_is_written() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let cases: [(&str, &str, &[&str]); 9] = [
        ("ragged.csv", "time,a,label\n0,1,0\n1,2\n2,3,0\n", &["ragged.csv", "line 3", "ragged"]),
        ("text.csv", "time,a,label\n0,1,0\n1,abc,0\n2,3,0\n", &["text.csv", "line 3", "column `a`", "not a number: `abc`"]),
        ("nan.csv", "time,a,label\n0,1,0\n1,NaN,0\n2,3,0\n", &["nan.csv", "line 3", "column `a`", "not a finite"]),
        ("nolabel.csv", "time,a\n0,1\n1,2\n2,3\n", &["nolabel.csv", "no label column `label`"]),
        ("empty.csv", "", &["empty.csv", "empty file"]),
        ("header.csv", "time,a,label\n", &["header.csv", "no data rows"]),
        ("twice.csv", "time,a,label\n0,1,0\n0,2,0\n2,3,0\n", &["twice.csv", "line 3", "column `time`", "does not increase"]),
        ("label2.csv", "time,a,label\n0,1,0\n1,2,2\n2,3,0\n", &["label2.csv", "line 3", "column `label`", "0 or 1"]),
        ("missing.csv", "time,a,label\n0,1,0\n1,,0\n2,3,0\n", &["missing.csv", "line 3", "column `a`", "empty cell"]),
    ];
    for (name, text, expect) in cases {
        let path = tmp.path().join(name);
        std::fs::write(&path, text).expect("written");
        let out = tmp.path().join(format!("out-{name}"));
        let output = import(&["--input", &s(&path), "--out", &s(&out), "--time-column", "time", "--train-rows", "1"]);
        let message = stderr(&output);
        assert!(!output.status.success(), "{name} was accepted");
        for e in expect {
            assert!(message.contains(e), "{name}: `{e}` not in: {message}");
        }
        assert!(!out.exists(), "{name}: output written");
    }
    // Anomalous rows where training rows must be normal, and a glob that matches nothing.
    let labelled = tmp.path().join("normal_x.csv");
    std::fs::write(&labelled, "time,a,label\n0,1,0\n1,2,1\n2,3,0\n").expect("written");
    let other = tmp.path().join("other.csv");
    std::fs::write(&other, "time,a,label\n0,1,0\n1,2,0\n2,3,0\n").expect("written");
    let out = tmp.path().join("never");
    let output = import(&["--input", &s(&labelled), &s(&other), "--out", &s(&out), "--time-column", "time", "--train-files", "normal_*"]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("normal_x.csv: line 3, column `label`: labelled anomalous"), "{}", stderr(&output));
    let output = import(&["--input", &s(&other), "--out", &s(&out), "--train-files", "nothing_*"]);
    assert!(stderr(&output).contains("no training data"), "{}", stderr(&output));
    let output = import(&["--input", &s(&other), "--out", &s(&out)]);
    assert!(stderr(&output).contains("--train-files GLOB or --train-rows N"), "{}", stderr(&output));
    let left: Vec<String> =
        std::fs::read_dir(tmp.path()).expect("list").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
    assert!(left.iter().all(|n| !n.contains("partial") && !n.starts_with("out-") && n != "never"), "left behind: {left:?}");
}

#[test]
fn the_lstm_vae_finds_the_injected_segments_better_than_random() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let paths = write_study_files(tmp.path());
    let ds = tmp.path().join("ds");
    let output = import_study(&paths.iter().map(|p| s(p)).collect::<Vec<_>>(), &ds);
    assert!(output.status.success(), "{}", stderr(&output));
    let experiment = tmp.path().join("study.toml");
    std::fs::write(
        &experiment,
        "name = \"series\"\ndataset = \"ds\"\nmethods = [\"random\", \"lstm_vae\", \"lstm_vae_fixed\"]\n\n\
         [pointwise]\nsteps = 64\n\n[lstm_vae.model]\nhidden = 16\n\n[lstm_vae.training]\nbatch_size = 8\nlearning_rate = 0.005\nmax_epochs = 40\n",
    )
    .expect("written");
    let out = tmp.path().join("results");
    let recording = tmp.path().join("study.rrd");
    let output = feedlab(&["experiment", &s(&experiment), "--out", &s(&out), "--jobs", "2", "--save", &s(&recording)]);
    assert!(output.status.success(), "{}", stderr(&output));
    // The recording holds each test series' signals and label, and every method's margin.
    let rows = common::rows(&recording, tmp.path());
    for entity in
        ["/series/0003/signals/a", "/series/0005/label", "/series/0004/methods/all/lstm_vae/margin", "/series/0004/methods/all/random/c"]
    {
        assert_eq!(common::count(&rows, entity, "Scalars:scalars"), 600, "{entity}");
    }
    let results: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).expect("results")).expect("json");
    let row = |method: &str| results["rows"].as_array().expect("rows").iter().find(|r| r["method"] == method).expect("row").clone();
    let metric = |method: &str, key: &str| row(method)["summary"][key].as_f64().unwrap_or(f64::NAN);
    let (vae_auc, random_auc) = (metric("lstm_vae", "roc_auc"), metric("random", "roc_auc"));
    let (vae_ap, random_ap) = (metric("lstm_vae", "pr_auc"), metric("random", "pr_auc"));
    let (vae_f1, random_f1) = (metric("lstm_vae", "f1"), metric("random", "f1"));
    eprintln!("ROC-AUC {vae_auc:.3} vs {random_auc:.3}, PR-AUC {vae_ap:.3} vs {random_ap:.3}, F1 {vae_f1:.3} vs {random_f1:.3}");
    assert!((random_auc - 0.5).abs() < 0.1, "RANDOM is at chance: {random_auc}");
    assert!(vae_auc > random_auc + 0.2, "ROC-AUC {vae_auc} vs RANDOM {random_auc}");
    assert!(vae_ap > 2.0 * random_ap, "PR-AUC {vae_ap} vs RANDOM {random_ap}");
    assert!(vae_f1 > random_f1, "F1 {vae_f1} vs RANDOM {random_f1}");
    // The ROC-AUC's interval over test series brackets it.
    let interval = &row("lstm_vae")["summary"]["roc_auc_interval"];
    let (lo, hi) = (interval["lo"].as_f64().unwrap_or(f64::NAN), interval["hi"].as_f64().unwrap_or(f64::NAN));
    assert!(lo <= vae_auc && vae_auc <= hi && hi - lo > 0.0, "ROC-AUC {vae_auc} outside [{lo}, {hi}]");
    let found = row("lstm_vae")["summary"]["segments_detected"].as_u64().unwrap_or(0);
    assert!(found >= 4, "the LSTM-VAE alarms in {found} of 6 segments");
    for name in ["table.md", "results.csv", "scores.parquet", "roc_all.png", "pr_all.png", "experiment.toml"] {
        assert!(out.join(name).is_file(), "{name} missing");
    }
    let table = std::fs::read_to_string(out.join("table.md")).expect("table");
    assert!(table.contains("F1-PA") && table.contains("LSTM-VAE") && table.contains("| before any anomaly |"), "{table}");
    // Each test file's false alarms before its first anomaly and just after one are
    // parts of its false alarms, over parts of its normal steps.
    for f in row("lstm_vae")["summary"]["per_file"].as_array().expect("per file") {
        let n = |key: &str| f[key].as_u64().unwrap_or(u64::MAX);
        assert!(
            n("normal_steps_before_anomaly") > 0 && n("normal_steps_before_anomaly") + n("normal_steps_after_anomaly") <= n("normal_steps"),
            "{f}"
        );
        assert!(n("false_alarms_before_anomaly") + n("false_alarms_after_anomaly") <= n("false_alarms"), "{f}");
    }

    // c comes from training data alone: the same study with every test label cleared
    // chooses the same constants.
    let unlabelled = tmp.path().join("unlabelled");
    std::fs::create_dir_all(&unlabelled).expect("dir");
    let mut inputs = Vec::new();
    for p in &paths {
        let text = std::fs::read_to_string(p).expect("csv");
        let cleared: String =
            text.lines().map(|l| l.strip_suffix(";1").map_or_else(|| format!("{l}\n"), |rest| format!("{rest};0\n"))).collect();
        let copy = unlabelled.join(p.file_name().expect("name"));
        std::fs::write(&copy, cleared).expect("written");
        inputs.push(s(&copy));
    }
    let ds2 = tmp.path().join("ds2");
    let output = import_study(&inputs, &ds2);
    assert!(output.status.success(), "{}", stderr(&output));
    let study2 = tmp.path().join("study2.toml");
    std::fs::write(&study2, std::fs::read_to_string(&experiment).expect("study").replace("dataset = \"ds\"", "dataset = \"ds2\""))
        .expect("written");
    let out2 = tmp.path().join("results2");
    let output = feedlab(&["experiment", &s(&study2), "--out", &s(&out2)]);
    assert!(output.status.success(), "{}", stderr(&output));
    let results2: serde_json::Value = serde_json::from_slice(&std::fs::read(out2.join("results.json")).expect("results")).expect("json");
    for (a, b) in results["rows"].as_array().expect("rows").iter().zip(results2["rows"].as_array().expect("rows")) {
        assert_eq!(a["method"], b["method"]);
        assert_eq!(a["summary"]["threshold_c"], b["summary"]["threshold_c"], "{}: c moved with the test labels", a["method"]);
    }
    assert_eq!(results2["rows"][0]["summary"]["segments"], 0);
}

/// The files `train` is tried on: `normal.csv` (800 anomaly-free rows), `run.csv` (400
/// rows, a level shift at 200 for 40) and a small detector config with 50-step chunks.
fn train_files(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let normal = dir.join("normal.csv");
    write_csv(&normal, ',', &rows(800, 3, &[]));
    let run = dir.join("run.csv");
    write_csv(&run, ',', &rows(400, 4, &[(Injected::LevelShift, 200, 40)]));
    let config = dir.join("cfg.toml");
    std::fs::write(&config, "[model]\nsteps = 50\nhidden = 8\n[training]\nbatch_size = 4\nmax_epochs = 5\n").expect("written");
    (normal, run, config)
}

#[test]
fn train_score_and_inspect_work_on_an_imported_dataset() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (train, test, config) = train_files(tmp.path());
    let ds = tmp.path().join("ds");
    let output = import(&[
        "--input",
        &s(&train),
        &s(&test),
        "--out",
        &s(&ds),
        "--time-column",
        "time",
        "--train-files",
        "normal.csv",
        "--signals",
        "c,a",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let model = tmp.path().join("model");
    let output = feedlab(&["train", "--data", &s(&ds), "--config", &s(&config), "--out", &s(&model)]);
    assert!(output.status.success(), "{}", stderr(&output));
    // The point-wise study's fit: c on the later held-out chunks, the pipeline saved.
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("later held-out chunks of 50 samples") && stdout.contains("time scales [1, 4]"), "{stdout}");
    assert!(model.join("pipeline.json").is_file(), "the model carries the point-wise pipeline");
    let scores = tmp.path().join("scores.parquet");
    let output = feedlab(&["score", "--model", &s(&model), "--data", &s(&ds), "--set", "test", "--out", &s(&scores)]);
    assert!(output.status.success(), "{}", stderr(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("400 samples") && stdout.contains("point-wise precision") && stdout.contains("PR-AUC"), "{stdout}");
    assert!(scores.is_file());
    let picture = tmp.path().join("signals.png");
    let output = feedlab(&["inspect", &s(&ds), "--plot", &s(&picture)]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(String::from_utf8_lossy(&output.stdout).contains("1200 samples, 40 anomalous in 1 segments"), "counts listed");
    assert!(std::fs::read(&picture).expect("png").starts_with(b"\x89PNG"));
    // `view` records one series with the model's margin (no 3D scene to re-simulate).
    let recording = tmp.path().join("series.rrd");
    let output = feedlab(&["view", &s(&ds), "--execution", "1", "--model", &s(&model), "--save", &s(&recording)]);
    assert!(output.status.success(), "{}", stderr(&output));
    let rows = common::rows(&recording, tmp.path());
    for entity in ["/series/0001/signals/c", "/series/0001/signals/a", "/series/0001/label", "/series/0001/methods/all/lstm_vae/margin"] {
        assert_eq!(common::count(&rows, entity, "Scalars:scalars"), 400, "{entity}");
    }
    let output = feedlab(&["view", &s(&ds), "--execution", "7", "--save", &s(&recording)]);
    assert!(!output.status.success() && stderr(&output).contains("no series 7"), "{}", stderr(&output));
}

#[test]
fn train_fits_the_same_model_on_recordings_of_normal_operation_alone() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (normal, test, config) = train_files(tmp.path());
    // The same training file, once with a test file beside it and once alone.
    let mut c_lines = Vec::new();
    for (name, inputs) in [("with-test", vec![s(&normal), s(&test)]), ("alone", vec![s(&normal)])] {
        let ds = tmp.path().join(format!("ds-{name}"));
        let mut args = vec![
            "--out".to_string(),
            s(&ds),
            "--time-column".into(),
            "time".into(),
            "--train-files".into(),
            "normal.csv".into(),
            "--input".into(),
        ];
        args.extend(inputs);
        let output = import(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        let model = tmp.path().join(format!("model-{name}"));
        let output = feedlab(&["train", "--data", &s(&ds), "--config", &s(&config), "--out", &s(&model)]);
        assert!(output.status.success(), "{name}: {}", stderr(&output));
        let stdout = String::from_utf8_lossy(&output.stdout).to_string();
        assert_eq!(stdout.contains("no test series to score"), name == "alone", "{stdout}");
        // c and the chunks it was chosen on, without what the test series gave.
        let lines: Vec<String> = stdout
            .lines()
            .filter(|l| l.contains(": c "))
            .map(|l| l.split(" (no test").next().unwrap_or(l).split("; on the").next().unwrap_or(l).to_string())
            .collect();
        assert_eq!(lines.len(), 2, "{name}: a c per threshold: {stdout}");
        c_lines.push(lines);
        // Pooled standardisation either way: a stream needs no training rows of its own.
        let pipeline: serde_json::Value =
            serde_json::from_slice(&std::fs::read(model.join("pipeline.json")).expect("pipeline")).expect("json");
        assert_eq!(pipeline["per_run"], false, "{name}");
        if name == "alone" {
            // The same fit: each threshold's c and scales to the last digit.
            let other: serde_json::Value =
                serde_json::from_slice(&std::fs::read(tmp.path().join("model-with-test/pipeline.json")).expect("pipeline")).expect("json");
            for kind in ["state_based", "fixed"] {
                assert!(
                    pipeline[kind]["c"].is_f64() && pipeline[kind] == other[kind],
                    "{kind}: {} against {}",
                    pipeline[kind],
                    other[kind]
                );
            }
            let mut input = "a,b,c\n".to_string();
            for row in std::fs::read_to_string(&test).expect("csv").lines().skip(1) {
                let f: Vec<&str> = row.split(',').collect();
                let _ = writeln!(input, "{}", f[1..4].join(","));
            }
            let output = crate::detector::detect_with(&s(&model), &[], &input);
            assert!(output.status.success(), "{}", stderr(&output));
            assert_eq!(String::from_utf8_lossy(&output.stdout).lines().count(), 1 + 400, "a line per row from the first one on");
            // A study needs test series, and says what to do.
            let output = feedlab(&["experiment", "--dataset", &s(&ds), "--methods", "lstm_vae", "--out", &s(&tmp.path().join("study"))]);
            assert!(
                !output.status.success()
                    && stderr(&output).contains("needs both training and test series")
                    && stderr(&output).contains("feedlab train"),
                "{}",
                stderr(&output)
            );
        }
    }
    assert_eq!(c_lines[0], c_lines[1], "the same c from the same training series");
}

/// `scripts/example-runs.py` imported with `--train-rows 400` and studied with `normalise = MODE`.
fn runs_study(dir: &Path, mode: &str) -> serde_json::Value {
    runs_study_with(dir, mode, "pooled", "[\"hotelling_t2\", \"pca_t2q\", \"lstm_vae\"]")
}

fn runs_study_with(dir: &Path, mode: &str, fit: &str, methods: &str) -> serde_json::Value {
    runs_study_full(dir, mode, fit, methods, "").0
}

/// As [`runs_study_with`] with `pointwise` lines added to its `[pointwise]` section; also
/// returns the report's table.md.
fn runs_study_full(dir: &Path, mode: &str, fit: &str, methods: &str, pointwise: &str) -> (serde_json::Value, String) {
    runs_study_epochs(dir, mode, fit, methods, pointwise, 40)
}

/// [`runs_study_full`] with the LSTM-VAE trained for at most `max_epochs`.
fn runs_study_epochs(dir: &Path, mode: &str, fit: &str, methods: &str, pointwise: &str, max_epochs: usize) -> (serde_json::Value, String) {
    let runs = dir.join("runs");
    if !runs.is_dir() {
        let output = std::process::Command::new("python3")
            .arg(common::root().join("scripts/example-runs.py"))
            .arg(&runs)
            .output()
            .expect("python3 runs");
        assert!(output.status.success(), "{}", stderr(&output));
    }
    if !dir.join("ds").is_dir() {
        let mut files: Vec<String> = std::fs::read_dir(&runs).expect("runs").map(|e| s(&e.expect("entry").path())).collect();
        files.sort();
        let mut args = vec![
            "import".to_string(),
            "--out".into(),
            s(&dir.join("ds")),
            "--train-rows".into(),
            "400".into(),
            "--time-column".into(),
            "time_s".into(),
        ];
        for f in files {
            args.extend(["--input".to_string(), f]);
        }
        let output = feedlab(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(output.status.success(), "{}", stderr(&output));
    }
    let tag = format!("{pointwise}{max_epochs}").bytes().fold(0u32, |h, b| h.wrapping_mul(31).wrapping_add(u32::from(b)));
    let experiment = dir.join(format!("{mode}-{fit}-{tag}.toml"));
    std::fs::write(
        &experiment,
        format!(
            "name = \"runs\"\ndataset = \"ds\"\nmethods = {methods}\n\n[pointwise]\nsteps = 50\nnormalise = \"{mode}\"\nfit = \"{fit}\"\n{pointwise}\n\
             [lstm_vae.model]\nhidden = 16\n\n[lstm_vae.training]\nbatch_size = 8\nlearning_rate = 0.005\nmax_epochs = {max_epochs}\n"
        ),
    )
    .expect("written");
    let out = dir.join(format!("results-{mode}-{fit}-{tag}"));
    let output = feedlab(&["experiment", &s(&experiment), "--out", &s(&out), "--jobs", "2"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let table = std::fs::read_to_string(out.join("table.md")).expect("table");
    (serde_json::from_slice(&std::fs::read(out.join("results.json")).expect("results")).expect("json"), table)
}

/// `key` of `method`'s row summary in a study's results (NaN when missing).
fn summary_of(v: &serde_json::Value, method: &str, key: &str) -> f64 {
    v["rows"].as_array().expect("rows").iter().find(|r| r["method"] == method).and_then(|r| r["summary"][key].as_f64()).unwrap_or(f64::NAN)
}

#[test]
fn per_series_normalisation_beats_pooled_on_runs_with_their_own_offsets() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let f1 = |v: &serde_json::Value, method: &str| summary_of(v, method, "f1");
    let auto = runs_study(tmp.path(), "auto");
    let pooled = runs_study(tmp.path(), "pooled");
    assert_eq!(auto["normalisation"]["applied"], "per-series", "every test run has training rows of its own: auto standardises per series");
    assert_eq!(auto["normalisation"]["own_statistics"], 16);
    assert_eq!(pooled["normalisation"]["applied"], "pooled");
    for method in ["hotelling_t2", "pca_t2q", "lstm_vae"] {
        let (per, all) = (f1(&auto, method), f1(&pooled, method));
        eprintln!("{method}: point-wise F1 {per:.3} per-series, {all:.3} pooled");
        assert!(per > all + 0.15, "{method}: per-series F1 {per} is not clearly above pooled {all}");
    }
    assert!(f1(&auto, "hotelling_t2") > 0.5, "a per-series T² finds most anomalous steps: {}", f1(&auto, "hotelling_t2"));
    // One T² per run, each with its own c: as good, and reported against c = 0.
    let per_run = runs_study_with(tmp.path(), "auto", "per-series", "[\"hotelling_t2\"]");
    assert!(f1(&per_run, "hotelling_t2") > 0.5, "a T² per run: F1 {}", f1(&per_run, "hotelling_t2"));
    assert_eq!(per_run["rows"][0]["summary"]["threshold_c"], 0.0);
    assert_eq!(per_run["rows"][0]["chunks"][0].as_u64().map(|n| n >= 16 * 2), Some(true), "chunks of all 16 runs");
}

#[test]
fn whitening_each_run_lifts_the_lstm_vae_past_the_standardised_t2() {
    // The example's runs mix 3 process variables into 8 sensors with gains of their own:
    // standardised, a pooled model has to learn every run's mixing; whitened by each
    // run's own training covariance, the runs share one frame. Margins at one scale: with
    // the default scales (1, 4, 16) the standardised T² gains more than the LSTM-VAE
    // (F1 0.647 against the whitened LSTM-VAE's 0.611, 2026-12-23), so this compares the
    // models, not the scales.
    let tmp = tempfile::tempdir().expect("temp dir");
    let f1 = |v: &serde_json::Value, method: &str| summary_of(v, method, "f1");
    let methods = "[\"hotelling_t2\", \"lstm_vae\"]";
    let (plain, _) = runs_study_full(tmp.path(), "auto", "pooled", methods, "scales = [1]");
    let (white, table) = runs_study_full(tmp.path(), "auto", "pooled", methods, "scales = [1]\nwhiten = true");
    let (vae, vae_white, t2) = (f1(&plain, "lstm_vae"), f1(&white, "lstm_vae"), f1(&plain, "hotelling_t2"));
    eprintln!(
        "LSTM-VAE F1 {vae:.3} standardised, {vae_white:.3} whitened; T² {t2:.3} standardised, {:.3} whitened",
        f1(&white, "hotelling_t2")
    );
    assert!(vae_white > vae + 0.05, "whitening helps the LSTM-VAE: {vae} -> {vae_white}");
    assert!(vae_white > t2, "the whitened LSTM-VAE beats the standardised T²: {vae_white} against {t2}");
    assert!(table.contains("whitened (`whiten = true`) by the covariance"), "{table}");
    assert_eq!(white["config"]["pointwise"]["whiten"], true);
}

#[test]
fn relative_margins_keep_the_thresholds_promise_and_lift_the_lstm_vae_past_the_t2() {
    // The runs drift slowly away from their training rows: absolute margins of later rows
    // pass a c chosen on held-out training chunks far more often than those promised;
    // taken relative to each series' own past, they do not.
    let tmp = tempfile::tempdir().expect("temp dir");
    let get = summary_of;
    let far = |v: &serde_json::Value, method: &str| summary_of(v, method, "false_alarm_rate");
    let methods = "[\"hotelling_t2\", \"lstm_vae\"]";
    let base = "whiten = true\nscales = [3]";
    let (absolute, _) = runs_study_epochs(tmp.path(), "auto", "pooled", methods, base, 1000);
    let (rel, table) = runs_study_epochs(tmp.path(), "auto", "pooled", methods, &format!("{base}\nrelative_steps = 200"), 1000);
    let (standardised, _) =
        runs_study_epochs(tmp.path(), "auto", "pooled", "[\"hotelling_t2\"]", "scales = [3]\nrelative_steps = 200", 1000);
    let (vae, t2, t2_std) = (get(&rel, "lstm_vae", "f1"), get(&rel, "hotelling_t2", "f1"), get(&standardised, "hotelling_t2", "f1"));
    eprintln!(
        "F1 LSTM-VAE {:.3} -> {vae:.3}, T² {:.3} -> {t2:.3}, standardised T² {t2_std:.3}; false alarms LSTM-VAE {:.3} -> {:.3}, T² {:.3} -> {:.3}, standardised T² {:.3}",
        get(&absolute, "lstm_vae", "f1"),
        get(&absolute, "hotelling_t2", "f1"),
        far(&absolute, "lstm_vae"),
        far(&rel, "lstm_vae"),
        far(&absolute, "hotelling_t2"),
        far(&rel, "hotelling_t2"),
        far(&standardised, "hotelling_t2")
    );
    assert!(far(&absolute, "lstm_vae") > 0.1, "absolute margins break the 0.01 promise: {}", far(&absolute, "lstm_vae"));
    for (v, m) in [(&rel, "lstm_vae"), (&rel, "hotelling_t2"), (&standardised, "hotelling_t2")] {
        assert!(far(v, m) <= 0.02, "{m}: relative margins keep near the 0.01 promised: {}", far(v, m));
    }
    assert!(vae > 0.8 && vae > get(&absolute, "lstm_vae", "f1") + 0.1, "the LSTM-VAE's F1: {vae}");
    // Issue 14's bar: the per-series (standardised) T², itself made relative. Measured
    // 0.823 against 0.769 (and the whitened T²'s 0.816, too close to hold a test to).
    assert!(vae >= t2_std && get(&rel, "lstm_vae", "roc_auc") > 0.9, "F1 {vae} against the standardised T²'s {t2_std} (whitened {t2})");
    assert!(table.contains("relative to its own series' past (`relative_steps`)"), "{table}");
}

#[test]
fn smoothing_the_margins_lifts_the_t2s_roc_auc_on_the_runs() {
    // Many anomalous steps of the example (the quiet halves of noise bursts, the start of
    // a ramp) look normal one at a time; a causal mean over a few steps keeps a lasting
    // anomaly's margin up and averages single-step noise away.
    let tmp = tempfile::tempdir().expect("temp dir");
    let summary = |v: &serde_json::Value, key: &str| v["rows"][0]["summary"][key].as_f64().unwrap_or(f64::NAN);
    let methods = "[\"hotelling_t2\"]";
    let (plain, _) = runs_study_full(tmp.path(), "auto", "pooled", methods, "scales = [1]");
    let (smoothed, table) = runs_study_full(tmp.path(), "auto", "pooled", methods, "scales = [3]");
    let (auc, auc_smoothed) = (summary(&plain, "roc_auc"), summary(&smoothed, "roc_auc"));
    eprintln!(
        "T²: ROC-AUC {auc:.3} -> {auc_smoothed:.3}, F1 {:.3} -> {:.3}, false-alarm rate {:.3} -> {:.3}",
        summary(&plain, "f1"),
        summary(&smoothed, "f1"),
        summary(&plain, "false_alarm_rate"),
        summary(&smoothed, "false_alarm_rate")
    );
    assert!(auc_smoothed > auc + 0.02, "smoothing lifts the ROC-AUC: {auc} -> {auc_smoothed}");
    assert!(summary(&smoothed, "f1") > summary(&plain, "f1"), "and the F1");
    assert!(table.contains("causal moving mean over 3 steps"), "{table}");
    assert_eq!(smoothed["config"]["pointwise"]["scales"], serde_json::json!([3]));
}

#[test]
fn a_model_per_file_on_few_rows_fits_on_overlapping_chunks_and_says_so() {
    let tmp = tempfile::tempdir().expect("temp dir");
    // 400 training rows per run: 8 chunks of 50, about 6 to fit on.
    let (adapted, table) = runs_study_full(tmp.path(), "auto", "per-series", "[\"lstm_vae\"]", "");
    let plans = adapted["rows"][0]["plans"].as_array().expect("plans").clone();
    assert_eq!(plans.len(), 16, "a plan per run's model");
    for p in &plans {
        assert_eq!(p["adapted"], true, "{p}");
        assert!(p["stride"].as_u64().is_some_and(|s| s < 50), "overlapping fitting chunks: {p}");
        assert!(p["fit_chunks"].as_u64().is_some_and(|n| n >= 20), "many more than the 6 plain ones: {p}");
        assert!(p["patience"].as_u64().is_some_and(|n| n > 4), "patience long enough in updates: {p}");
    }
    assert!(table.contains("Small data") && table.contains("16 of 16 model fits"), "{table}");
    // How each fit's training ended is reported, and agrees with its plan: a fit stopped
    // by the patience rule ran exactly `patience` epochs past its best one; any other ran
    // into the epoch bound.
    let trained = adapted["rows"][0]["trained"].as_array().expect("trained").clone();
    assert_eq!(trained.len(), 16, "an outcome per run's model");
    for (t, p) in trained.iter().zip(&plans) {
        let (epochs, best) = (t["epochs"].as_u64().expect("epochs"), t["best_epoch"].as_u64().expect("best"));
        assert!(best <= epochs && epochs <= p["max_epochs"].as_u64().expect("bound"), "{t} {p}");
        if t["stopped_early"] == true {
            assert_eq!(epochs - best, p["patience"].as_u64().expect("patience"), "{t} {p}");
        } else {
            assert_eq!(Some(epochs), p["max_epochs"].as_u64(), "{t} {p}");
        }
    }
    assert!(table.contains("LSTM-VAE training:") && table.contains("16 fits stopped by the patience rule"), "{table}");
    // The study's own stride is kept; the plain chunks' count shows what was adapted.
    let (own, table) = runs_study_full(tmp.path(), "auto", "per-series", "[\"lstm_vae\"]", "train_stride = 50");
    let plans = own["rows"][0]["plans"].as_array().expect("plans").clone();
    assert!(plans.iter().all(|p| p["stride"] == 50 && p["fit_chunks"].as_u64().is_some_and(|n| n < 8)), "{plans:?}");
    assert!(table.contains("Small data"), "batch and patience still adapt: {table}");
    let chunks = |v: &serde_json::Value| v["rows"][0]["chunks"].clone();
    assert_eq!(chunks(&adapted)[1], chunks(&own)[1], "the same chunks held out for c");
    // With the rules off the settings are as given but for a batch capped at the chunks,
    // and the report does not call that adapting.
    let (given, table) = runs_study_full(tmp.path(), "auto", "per-series", "[\"lstm_vae\"]", "adapt_small_data = false");
    let plans = given["rows"][0]["plans"].as_array().expect("plans").clone();
    assert!(plans.iter().all(|p| p["stride"] == 50 && p["patience"] == 4 && p["max_epochs"] == 40), "{plans:?}");
    assert!(table.contains("had their batch capped") && !table.contains("were adapted"), "{table}");
}

#[test]
fn a_model_per_file_needs_training_rows_of_each_file() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let paths = write_study_files(tmp.path());
    let ds = tmp.path().join("ds");
    assert!(import_study(&paths.iter().map(|p| s(p)).collect::<Vec<_>>(), &ds).status.success());
    let experiment = tmp.path().join("study.toml");
    std::fs::write(&experiment, "name = \"series\"\ndataset = \"ds\"\nmethods = [\"hotelling_t2\"]\n\n[pointwise]\nfit = \"per-series\"\n")
        .expect("written");
    let out = tmp.path().join("results");
    let output = feedlab(&["experiment", &s(&experiment), "--out", &s(&out)]);
    let message = stderr(&output);
    assert!(
        !output.status.success()
            && message.contains("3 of 3 have none")
            && message.contains("test_0.csv")
            && message.contains("test_2.csv"),
        "{message}"
    );
    assert!(!out.join("results.json").exists());
}

#[test]
fn the_point_wise_protocol_never_reads_test_labels() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let original = runs_study_with(tmp.path(), "auto", "pooled", "[\"hotelling_t2\", \"ae\"]");
    // The same runs with every test label moved: only rows 450-499 of each run anomalous.
    std::fs::rename(tmp.path().join("runs"), tmp.path().join("runs-original")).expect("move");
    std::fs::rename(tmp.path().join("ds"), tmp.path().join("ds-original")).expect("move");
    let runs = tmp.path().join("runs");
    std::fs::create_dir(&runs).expect("mkdir");
    for entry in std::fs::read_dir(tmp.path().join("runs-original")).expect("runs") {
        let path = entry.expect("entry").path();
        let text = std::fs::read_to_string(&path).expect("csv");
        let moved: Vec<String> = text
            .lines()
            .enumerate()
            .map(|(i, line)| match (i, line.rsplit_once(',')) {
                (0, _) | (_, None) => line.to_string(),
                (i, Some((cells, _))) => format!("{cells},{}", u8::from((451..501).contains(&i))),
            })
            .collect();
        std::fs::write(runs.join(path.file_name().expect("name")), moved.join("\n") + "\n").expect("write");
    }
    let again = runs_study_with(tmp.path(), "auto", "pooled", "[\"hotelling_t2\", \"ae\"]");
    let c = |v: &serde_json::Value| -> Vec<f64> {
        v["rows"].as_array().expect("rows").iter().filter_map(|r| r["summary"]["threshold_c"].as_f64()).collect()
    };
    assert_eq!(c(&original).len(), 2);
    assert_eq!(c(&original), c(&again), "c moved with the test labels");
    assert_ne!(original["rows"][0]["summary"]["f1"], again["rows"][0]["summary"]["f1"], "the labels did change what is scored");
}

/// An external detector's per-step margins on imported test series, as a Python
/// detector would write them: max |z| over the channels (z by the training series'
/// statistics) less 4, so it alarms above 4 standard deviations.
fn write_z_scores(ds: &Path, path: &Path, drop_last: bool) {
    use arrow_array::{ArrayRef, Float64Array, Int64Array};
    use arrow_schema::{DataType, Field};
    use std::sync::Arc;
    let dataset = feedlab_dataset::series_store::read(ds).expect("dataset");
    let train: Vec<&[f64]> = dataset.of_set("train").flat_map(|s| s.values.iter().map(Vec::as_slice)).collect();
    let stats: Vec<(f64, f64)> = (0..3)
        .map(|c| {
            let n = train.len() as f64;
            let mean = train.iter().map(|r| r[c]).sum::<f64>() / n;
            (mean, (train.iter().map(|r| (r[c] - mean).powi(2)).sum::<f64>() / n).sqrt())
        })
        .collect();
    let (mut ids, mut times, mut margins) = (Vec::new(), Vec::new(), Vec::new());
    for s in dataset.of_set("test") {
        for (t, row) in s.time_s.iter().zip(&s.values) {
            ids.push(i64::from(s.series_id));
            times.push(*t);
            margins.push(row.iter().zip(&stats).map(|(v, (m, sd))| ((v - m) / sd).abs()).fold(0.0, f64::max) - 4.0);
        }
    }
    if drop_last {
        ids.pop();
        times.pop();
        margins.pop();
    }
    let columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("fold", DataType::Int64, false), Arc::new(Int64Array::from(vec![0; ids.len()]))),
        (Field::new("execution_id", DataType::Int64, false), Arc::new(Int64Array::from(ids))),
        (Field::new("time_s", DataType::Float64, false), Arc::new(Float64Array::from(times))),
        (Field::new("margin", DataType::Float64, false), Arc::new(Float64Array::from(margins))),
    ];
    feedlab_dataset::parquet_io::write_columns(path, columns).expect("scores written");
}

#[test]
fn an_external_detector_is_evaluated_point_wise_on_imported_series() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let ds = tmp.path().join("ds");
    let output = import_study(&write_study_files(tmp.path()).iter().map(|p| s(p)).collect::<Vec<_>>(), &ds);
    assert!(output.status.success(), "{}", stderr(&output));
    let experiment = tmp.path().join("ext.toml");
    std::fs::write(
        &experiment,
        format!("name = \"ext\"\ndataset = {:?}\nmethods = [\"random\", \"hotelling_t2\"]\n\n[pointwise]\nsteps = 50\n", s(&ds)),
    )
    .expect("written");
    let folds = tmp.path().join("folds.parquet");
    let output = feedlab(&["folds", &s(&experiment), "--out", &s(&folds)]);
    assert!(output.status.success(), "{}", stderr(&output));
    let stdout = String::from_utf8_lossy(&output.stdout).to_string();
    assert!(stdout.contains("1 folds; 3 train, 0 pretrain and 3 test rows"), "{stdout}");

    let scores = tmp.path().join("z.parquet");
    write_z_scores(&ds, &scores, false);
    let out = tmp.path().join("results");
    let output = feedlab(&["evaluate", &s(&experiment), "--scores", &format!("zmax={}", s(&scores)), "--out", &s(&out)]);
    assert!(output.status.success(), "{}", stderr(&output));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).expect("results")).expect("json");
    let rows = v["rows"].as_array().expect("rows");
    assert_eq!(rows.iter().map(|r| r["method"].as_str().unwrap_or_default()).collect::<Vec<_>>(), ["random", "hotelling_t2", "zmax"]);
    let z = &rows[2]["summary"];
    // It alarms where its margin is above 0, and its threshold-free scores are there too.
    assert_eq!(z["threshold_c"].as_f64(), Some(0.0));
    let (auc, random) = (z["roc_auc"].as_f64().unwrap(), rows[0]["summary"]["roc_auc"].as_f64().unwrap());
    assert!(auc > 0.7 && auc > random + 0.15, "zmax ROC-AUC {auc}, random {random}");
    assert!(z["roc_auc_interval"]["lo"].as_f64().is_some(), "{z}");
    let table = std::fs::read_to_string(out.join("table.md")).expect("table");
    assert!(table.contains("zmax"), "{table}");

    // A step missing: refused by name, nothing written.
    write_z_scores(&ds, &scores, true);
    let refused = tmp.path().join("refused");
    let output = feedlab(&["evaluate", &s(&experiment), "--scores", &format!("zmax={}", s(&scores)), "--out", &s(&refused)]);
    assert!(!output.status.success());
    let err = stderr(&output);
    assert!(err.contains("zmax") && err.contains("1 of its") && err.contains("have no row"), "{err}");
    assert!(!refused.exists());
}

/// A channel that warms up while the training rows are recorded (a rig's temperature) is
/// left out of the `all` input by default and named with its drift; kept
/// (`drifting = "keep"`), it puts the later normal rows outside the training rows and
/// the T² raises far more false alarms.
#[test]
fn a_channel_warming_up_in_its_training_rows_is_left_out_of_all_and_named() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let mut inputs = Vec::new();
    for k in 0..4u64 {
        let mut r = rows(600, 40 + k, &[(Injected::LevelShift, 420, 60)]);
        for (i, row) in r.iter_mut().enumerate() {
            row.1[2] += 2.0 * (1.0 - (-(i as f64) / 300.0).exp());
        }
        let path = tmp.path().join(format!("run_{k}.csv"));
        write_csv(&path, ',', &r);
        inputs.push(s(&path));
    }
    let ds = tmp.path().join("ds");
    let mut args = vec!["--out", ds.to_str().expect("path"), "--time-column", "time", "--train-rows", "200", "--input"];
    args.extend(inputs.iter().map(String::as_str));
    let output = import(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let study = |drifting: &str| {
        let file = tmp.path().join(format!("{drifting}.toml"));
        let text = format!(
            "name = \"warm\"\ndataset = \"{}\"\nmethods = [\"hotelling_t2\"]\n\n[pointwise]\nsteps = 20\ndrifting = \"{drifting}\"\n",
            s(&ds)
        );
        std::fs::write(&file, text).expect("written");
        let out = tmp.path().join(drifting);
        let output = feedlab(&["experiment", &s(&file), "--out", &s(&out)]);
        assert!(output.status.success(), "{}", stderr(&output));
        let results: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("results.json")).expect("results")).expect("json");
        assert!(std::fs::read(out.join("false_alarms_all.png")).expect("the per-file picture").starts_with(b"\x89PNG"));
        (results, std::fs::read_to_string(out.join("table.md")).expect("table"))
    };
    let (excluded, table) = study("exclude");
    let left_out = excluded["drifting"].as_array().expect("drifting");
    assert_eq!(left_out.len(), 1, "{left_out:?}");
    assert_eq!(left_out[0]["channel"], "c");
    assert!(left_out[0]["rise_sd"].as_f64().expect("drift") > 1.0, "{left_out:?}");
    assert!(table.contains("Left out of input `all`") && table.contains("`c`"), "the report names it: {table}");
    let (kept, _) = study("keep");
    assert!(kept["drifting"].as_array().expect("drifting").is_empty());
    let far = |v: &serde_json::Value| summary_of(v, "hotelling_t2", "false_alarm_rate");
    let (with_c, without_c) = (far(&kept), far(&excluded));
    assert!(with_c > 0.2 && without_c < with_c / 3.0, "false alarms with the warming channel {with_c}, without it {without_c}");
}
