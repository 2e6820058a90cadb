//! What a point-wise study measured is what `feedlab score` and `feedlab detect` do with
//! the LSTM-VAE it saved: the checkpoint carries the study's pipeline (per-run
//! standardisation and whitening, smoothing, relative margins, c), and both commands
//! give the study's per-step margins and alarms for the same series.

use crate::common::{feedlab, stderr};
use crate::detector::detect_with;
use arrow_array::{Array, BooleanArray, Float64Array, StringArray, UInt32Array};
use feedlab_dataset::series::{TEST_SET, TRAIN_SET};
use std::collections::BTreeMap;
use std::path::Path;

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// Per series id: margins and alarms of the rows of `file` whose `method` column (when
/// given) is `method`, from columns `margin` and `alarm`.
fn read_scores(file: &Path, method: Option<&str>, margin: &str, alarm: &str) -> BTreeMap<u32, (Vec<f64>, Vec<bool>)> {
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(file).expect("scores"))
        .expect("parquet")
        .build()
        .expect("reader");
    let mut out: BTreeMap<u32, (Vec<f64>, Vec<bool>)> = BTreeMap::new();
    for batch in reader {
        let batch = batch.expect("batch");
        let col = |name: &str| batch.column_by_name(name).unwrap_or_else(|| panic!("column {name}")).clone();
        let ids = col("series_id");
        let ids = ids.as_any().downcast_ref::<UInt32Array>().expect("u32");
        let margins = col(margin);
        let margins = margins.as_any().downcast_ref::<Float64Array>().expect("f64");
        let alarms = col(alarm);
        let alarms = alarms.as_any().downcast_ref::<BooleanArray>().expect("bool");
        let methods = method.map(|_| col("method"));
        for i in 0..batch.num_rows() {
            if let (Some(m), Some(want)) = (&methods, method)
                && m.as_any().downcast_ref::<StringArray>().expect("str").value(i) != want
            {
                continue;
            }
            let entry = out.entry(ids.value(i)).or_default();
            entry.0.push(margins.value(i));
            entry.1.push(alarms.value(i));
        }
    }
    out
}

/// A study of the example runs with `pointwise` settings (chunks of 64 samples: each test
/// series of 600 rows ends in a chunk of 24); returns the results folder.
fn study(dir: &Path, ds: &Path, name: &str, pointwise: &str) -> std::path::PathBuf {
    let experiment = dir.join(format!("{name}.toml"));
    std::fs::write(
        &experiment,
        format!(
            "name = \"{name}\"\ndataset = \"{}\"\nmethods = [\"lstm_vae\", \"lstm_vae_fixed\"]\n\n[pointwise]\nsteps = 64\n{pointwise}\n\n\
             [lstm_vae.model]\nhidden = 8\n\n[lstm_vae.training]\nbatch_size = 8\nlearning_rate = 0.005\nmax_epochs = 8\n",
            s(ds)
        ),
    )
    .expect("written");
    let out = dir.join(name);
    let output = feedlab(&["experiment", &s(&experiment), "--out", &s(&out), "--jobs", "2"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(String::from_utf8_lossy(&output.stdout).contains("all-lstm_vae.model"), "the study names the model it saved");
    out
}

#[test]
fn score_and_detect_on_a_point_wise_study_s_model_give_the_study_s_margins_and_alarms() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let runs = tmp.path().join("runs");
    let output = std::process::Command::new("python3")
        .arg(crate::common::root().join("scripts/example-runs.py"))
        .arg(&runs)
        .output()
        .expect("python3 runs");
    assert!(output.status.success(), "{}", stderr(&output));
    let mut files: Vec<String> = std::fs::read_dir(&runs).expect("runs").map(|e| s(&e.expect("entry").path())).collect();
    files.sort();
    let ds = tmp.path().join("ds");
    let mut args = vec!["import", "--out", &s(&ds), "--train-rows", "400", "--time-column", "time_s", "--input"]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
    args.extend(files.iter().take(4).cloned());
    let output = feedlab(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(output.status.success(), "{}", stderr(&output));
    let dataset = feedlab_dataset::series_store::read(&ds).expect("dataset");
    let channels = dataset.manifest.channel_names();

    let mut alarms_seen = (0, 0);
    for (name, pointwise) in [("per-run", "whiten = true\nscales = [1, 3]\nrelative_steps = 100"), ("pooled", "normalise = \"pooled\"")] {
        let out = study(tmp.path(), &ds, name, pointwise);
        let model = out.join("models/all-lstm_vae.model");
        assert!(model.join("pipeline.json").is_file(), "{name}: the model carries the pipeline");
        let study_scores = |method| read_scores(&out.join("scores.parquet"), Some(method), "margin", "alarm");
        let (state, fixed) = (study_scores("lstm_vae"), study_scores("lstm_vae_fixed"));

        // `score`: the same margins, to the bit, and the same alarms.
        let scored = tmp.path().join(format!("{name}-scores.parquet"));
        let output = feedlab(&["score", "--model", &s(&model), "--data", &s(&ds), "--set", "test", "--out", &s(&scored)]);
        assert!(output.status.success(), "{}", stderr(&output));
        assert_eq!(
            read_scores(&scored, None, "margin_state_based", "alarm_state_based"),
            state,
            "{name}: score's state-based margins and alarms are the study's"
        );
        assert_eq!(
            read_scores(&scored, None, "margin_fixed", "alarm_fixed"),
            fixed,
            "{name}: score's fixed-threshold margins and alarms are the study's"
        );

        // `detect`: each run's training rows, then its test rows, a run per `reset`.
        let mut input = format!("{}\n", channels.join(","));
        let test: Vec<_> = dataset.of_set(TEST_SET).collect();
        for t in &test {
            for s in dataset.of_set(TRAIN_SET).filter(|s| s.file == t.file).chain([*t]) {
                for row in &s.values {
                    input += &row.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(",");
                    input.push('\n');
                }
            }
            input += "reset\n";
        }
        for (flags, want) in [(&[][..], &state), (&["--fixed"][..], &fixed)] {
            let output = detect_with(&s(&model), flags, &input);
            assert!(output.status.success(), "{name} {flags:?}: {}", stderr(&output));
            let text = String::from_utf8_lossy(&output.stdout);
            assert_eq!(text.lines().next(), Some("execution,step,margin,c,alarm"));
            let mut streamed: Vec<Vec<(f64, f64, bool)>> = vec![Vec::new(); test.len()];
            for line in text.lines().skip(1) {
                let f: Vec<&str> = line.split(',').collect();
                streamed[f[0].parse::<usize>().expect("run")].push((f[2].parse().expect("margin"), f[3].parse().expect("c"), f[4] == "1"));
            }
            for (t, steps) in test.iter().zip(&streamed) {
                let (margins, alarms) = &want[&t.series_id];
                assert_eq!(
                    steps.len(),
                    margins.len(),
                    "{name} {flags:?} series {}: a line per test row, none for the training rows",
                    t.series_id
                );
                for (k, ((m, c, alarm), (want_m, want_a))) in steps.iter().zip(margins.iter().zip(alarms)).enumerate() {
                    // detect prints 6 decimals.
                    assert!(
                        (m - want_m).abs() <= 1e-6 + 1e-9 * want_m.abs(),
                        "{name} {flags:?} series {} row {k}: detect's margin {m}, the study's {want_m}",
                        t.series_id
                    );
                    if (want_m - c).abs() > 1e-5 {
                        assert_eq!(alarm, want_a, "{name} {flags:?} series {} row {k}: alarm", t.series_id);
                    }
                    alarms_seen = (alarms_seen.0 + usize::from(*want_a), alarms_seen.1 + usize::from(!*want_a));
                }
            }
        }
    }
    assert!(alarms_seen.0 > 0 && alarms_seen.1 > 0, "alarms compared both ways: {alarms_seen:?}");

    // What a stream cannot do as the study did is refused by name.
    let per_run = s(&tmp.path().join("per-run/models/all-lstm_vae.model"));
    let header = format!("{}\n", channels.join(","));
    for (flags, named) in [(&["--adapt", "1"][..], "--adapt"), (&["--baseline-rows", "1"][..], "baseline")] {
        let output = detect_with(&per_run, flags, &header);
        assert!(!output.status.success() && stderr(&output).contains(named), "{flags:?}: {}", stderr(&output));
    }
    let overlapping = study(tmp.path(), &ds, "warm-up", "warmup_fraction = 0.5");
    let output = detect_with(&s(&overlapping.join("models/all-lstm_vae.model")), &[], &header);
    assert!(!output.status.success() && stderr(&output).contains("pointwise.warmup_fraction"), "{}", stderr(&output));
}
