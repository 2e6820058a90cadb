//! The LSTM-VAE detector end to end on simulated data: training, scores, the
//! state-based threshold, streaming, checkpoints and bad input.

use crate::common;

use crate::common::{generate, small_scenario, write_scenario};
use feedlab_dataset::Execution;
use feedlab_detector::channels::ChannelSet;
use feedlab_detector::lstm_vae::{LstmVaeConfig, LstmVaeDetector};
use feedlab_detector::metrics::{auc, fpr_at_tpr, roc};
use feedlab_detector::threshold::ThresholdKind;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Normal training executions, then two of each anomaly type in a test set. 72: since
/// the planning robot's hold at the mouth varies with the person (issue 33), 36 left the
/// small model at AUC 0.740 on this fixture; 72 give it 0.910 (2026-12-22).
const NORMAL_TRAIN: u32 = 72;
const NORMAL_TEST: u32 = 12;

struct Fixture {
    _dir: tempfile::TempDir,
    data: PathBuf,
    train: Vec<Execution>,
    test: Vec<Execution>,
    detector: LstmVaeDetector,
}

/// A small model that trains in seconds.
fn small_config() -> LstmVaeConfig {
    let mut config = LstmVaeConfig::default();
    config.model.hidden = 16;
    config.training.batch_size = 8;
    config.training.learning_rate = 0.005;
    config.training.max_epochs = 80;
    config.training.seed = 7;
    config
}

fn fixture() -> &'static Fixture {
    static FIXTURE: OnceLock<Fixture> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let text = small_scenario(4, NORMAL_TRAIN).replace("seed = 11", "seed = 5")
            + &format!(
                r#"
[[set]]
name = "test"
participants = [0, 1, 2, 3]
foods = ["yogurt"]
utensils = ["silicone_spoon"]
normal = {NORMAL_TEST}
anomalous = 24
"#
            );
        let scenario = write_scenario(dir.path(), "detector.toml", &text);
        let data = dir.path().join("data");
        generate(&scenario, &data, &[]);
        let dataset = feedlab_dataset::store::read(&data).expect("dataset reads");
        let (train, test): (Vec<_>, Vec<_>) = dataset.executions.into_iter().partition(|e| e.info.set == "train");
        let detector = LstmVaeDetector::fit(&train, &[], &ChannelSet::raw17(), small_config(), &mut |_| {}).expect("training runs");
        Fixture { _dir: dir, data, train, test, detector }
    })
}

fn statistics(f: &Fixture, kind: ThresholdKind) -> (Vec<f64>, Vec<f64>) {
    let scores = f.detector.score(&f.test).expect("scores");
    let min_steps = f.detector.config.threshold.min_alarm_steps;
    let (mut pos, mut neg) = (Vec::new(), Vec::new());
    for (e, s) in f.test.iter().zip(&scores) {
        let v = s.statistic(kind, min_steps, e.label.onset_s.filter(|_| e.label.is_anomalous()));
        if e.label.is_anomalous() { pos.push(v) } else { neg.push(v) }
    }
    (pos, neg)
}

#[test]
fn training_lowers_the_validation_loss_and_stops_by_the_patience_rule() {
    let f = fixture();
    let stage = f.detector.report.stages.last().expect("a training stage");
    assert!(
        stage.best_valid_loss < stage.initial_valid_loss,
        "validation loss {} not below the untrained {}",
        stage.best_valid_loss,
        stage.initial_valid_loss
    );
    let patience = f.detector.config.training.patience;
    assert!(stage.stopped_early, "ran all {} epochs without stopping early", stage.epochs.len());
    // The rule: the last `patience` epochs did not beat the kept best epoch.
    assert_eq!(stage.best_epoch + patience, stage.epochs.len());
    let best = &stage.epochs[stage.best_epoch - 1];
    assert_eq!(best.valid_loss, stage.best_valid_loss);
    for e in &stage.epochs[stage.best_epoch..] {
        assert!(e.valid_loss >= stage.best_valid_loss);
    }
}

#[test]
fn anomalous_executions_score_higher_than_normal_ones() {
    let f = fixture();
    let (pos, neg) = statistics(f, ThresholdKind::StateBased);
    assert_eq!((pos.len(), neg.len()), (24, NORMAL_TEST as usize));
    let area = auc(&roc(&pos, &neg));
    eprintln!("execution-level AUC, state-based threshold: {area:.3}");
    assert!(area > 0.75, "AUC {area:.3}");
}

/// The state-based threshold follows the score where the model expects it to be high:
/// on normal test executions the SVR's expected score explains much of the score's
/// variation over steps and people, so the state-based margin varies less than the score
/// a fixed threshold is held to. Whether that buys fewer false alarms at equal detection
/// (the paper's Fig. 8) is measured by the studies, with intervals (`thresholds_*.png`,
/// both LSTM-VAE rows of Table I): on 12 normal test executions here the two thresholds'
/// mean false-alarm rates tie (0.067 each, 2026-12-22), a comparison one execution
/// decides.
#[test]
fn the_state_based_threshold_follows_the_expected_score() {
    let f = fixture();
    let normal: Vec<_> = f.test.iter().filter(|e| !e.label.is_anomalous()).cloned().collect();
    let scores = f.detector.score(&normal).expect("scores");
    let variance = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64
    };
    let raw: Vec<f64> = scores.iter().flat_map(|s| s.score.iter().copied()).collect();
    let state: Vec<f64> = scores.iter().flat_map(|s| s.margins(ThresholdKind::StateBased)).collect();
    let (vr, vs) = (variance(&raw), variance(&state));
    let state_roc = roc_of(f, ThresholdKind::StateBased);
    let fixed_roc = roc_of(f, ThresholdKind::Fixed);
    let mean_fpr = |curve: &[feedlab_detector::metrics::RocPoint]| (1..=10).map(|k| fpr_at_tpr(curve, k as f64 / 10.0)).sum::<f64>() / 10.0;
    eprintln!(
        "normal steps: score variance {vr:.3}, state-based margin variance {vs:.3}; mean FPR at TPR 0.1..1.0: state-based {:.3}, fixed {:.3}; AUC {:.3} vs {:.3}",
        mean_fpr(&state_roc),
        mean_fpr(&fixed_roc),
        auc(&state_roc),
        auc(&fixed_roc)
    );
    assert!(vs < 0.8 * vr, "the SVR explains little of the normal score: margin variance {vs:.3} against the score's {vr:.3}");
}

fn roc_of(f: &Fixture, kind: ThresholdKind) -> Vec<feedlab_detector::metrics::RocPoint> {
    let (pos, neg) = statistics(f, kind);
    roc(&pos, &neg)
}

#[test]
fn streaming_equals_batch_scoring_on_every_window_alarms_included() {
    let f = fixture();
    let channels = f.detector.channels().clone();
    let pre = &f.detector.preprocessor;
    // Whole feeding windows as they were logged: stamps that jitter with the logger's
    // loop and lengths that vary with the person. Both paths read them onto the model's
    // clock from the first sample, the stream one sample at a time.
    let windows: Vec<_> = f.test.iter().map(|e| channels.window(e).expect("window")).collect();
    let lengths: Vec<usize> = windows.iter().map(|w| pre.scoring_steps(w)).collect();
    assert!(lengths.iter().min() < lengths.iter().max(), "windows of different lengths are compared: {lengths:?}");
    let batch = f.detector.score_windows(&windows).expect("batch");
    for (kind, c) in
        [(ThresholdKind::StateBased, f.detector.calibration.c_state_based), (ThresholdKind::Fixed, f.detector.calibration.c_fixed)]
    {
        let mut alarms = 0;
        for ((e, window), batch) in f.test.iter().zip(&windows).zip(&batch) {
            let mut stream = f.detector.stream_with_c(kind, c);
            let mut steps = Vec::new();
            for (t, row) in window.times_s.iter().zip(&window.values) {
                steps.extend(stream.push_at(*t, row).expect("step"));
            }
            assert_eq!(steps.len(), batch.score.len(), "execution {}: as many steps streamed as scored", e.info.execution_id);
            let mut streamed_alarm = None;
            for (k, step) in steps.iter().enumerate() {
                // The stream runs the host step (one row, plain loops for the heads), batch
                // scoring burn's batched GEMMs: the means agree to f32 rounding (~1e-7),
                // which the score multiplies by (x - mu) / sigma^2, up to about 1e2 here
                // (measured: largest difference 1.2e-5 on scores near 0.3).
                let tolerance = 1e-4 * batch.score[k].abs().max(1.0);
                assert!((step.score - batch.score[k]).abs() <= tolerance, "step {k}: {} vs {}", step.score, batch.score[k]);
                for (a, b) in step.z.iter().zip(&batch.z[k]) {
                    assert!((a - b).abs() <= 1e-5, "z at step {k}: {a} vs {b}");
                }
                let expected = batch.thresholds(kind, c)[k];
                assert!((step.threshold - expected).abs() <= 1e-4 * expected.abs().max(1.0));
                if step.alarm && streamed_alarm.is_none() {
                    streamed_alarm = Some(k);
                }
            }
            let batch_alarm = batch.alarm_step(kind, c, f.detector.config.threshold.min_alarm_steps);
            assert_eq!(streamed_alarm, batch_alarm, "execution {}: alarm step", e.info.execution_id);
            alarms += usize::from(batch_alarm.is_some());
        }
        assert!(alarms > 0, "{kind:?}: no execution raised an alarm, so alarms were not compared");
    }
}

/// A longer window is the shorter one and more: the steps both have are scored alike,
/// so nothing a window does later (how long it lasts) reaches back into its earlier
/// scores, as a stream could not know it.
#[test]
fn a_window_s_scores_do_not_depend_on_how_long_it_goes_on() {
    let f = fixture();
    let full = f.detector.channels().window(&f.test[0]).expect("window");
    let mut cut = full.clone();
    let keep = full.values.len() * 2 / 3;
    cut.values.truncate(keep);
    cut.times_s.truncate(keep);
    let scored = f.detector.score_windows(&[full, cut]).expect("scored");
    let (long, short) = (&scored[0], &scored[1]);
    assert!(short.score.len() < long.score.len(), "{} and {} steps", short.score.len(), long.score.len());
    assert_eq!(&long.score[..short.score.len()], &short.score[..], "the shared steps' scores");
    assert_eq!(&long.time_s[..short.time_s.len()], &short.time_s[..]);
}

#[test]
fn save_then_load_gives_identical_scores() {
    let f = fixture();
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("model");
    f.detector.save(&path, false).expect("saved");
    assert!(f.detector.save(&path, false).is_err(), "an existing checkpoint is not replaced without force");
    let loaded = LstmVaeDetector::load(&path, Some(&ChannelSet::raw17())).expect("loaded");
    let a = f.detector.score(&f.test[..4]).expect("scores");
    let b = loaded.score(&f.test[..4]).expect("scores");
    for (x, y) in a.iter().zip(&b) {
        assert!(x.score == y.score, "scores differ after loading: {:?}", first_difference(&x.score, &y.score));
        assert!(x.expected == y.expected, "SVR outputs differ after loading: {:?}", first_difference(&x.expected, &y.expected));
        assert!(x.z == y.z, "latent means differ after loading");
    }
    assert_eq!(loaded.calibration, f.detector.calibration);

    let err = LstmVaeDetector::load(&path, Some(&ChannelSet::features4())).expect_err("other channel set");
    assert!(err.to_string().contains("trained on channels `raw17`"), "{err}");
    let header = path.join("checkpoint.json");
    let text = std::fs::read_to_string(&header)
        .expect("header")
        .replace(&format!("\"format_version\": {}", feedlab_detector::lstm_vae::checkpoint::FORMAT_VERSION), "\"format_version\": 99");
    std::fs::write(&header, text).expect("written");
    let err = LstmVaeDetector::load(&path, None).expect_err("other format version");
    assert!(
        err.to_string().contains("format version 99") && err.to_string().contains("feedlab train --data"),
        "refused with the command to refit: {err}"
    );
}

#[test]
fn a_hand_edited_preprocessing_file_is_refused_by_name() {
    let f = fixture();
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("model");
    f.detector.save(&path, false).expect("saved");
    let file = path.join("preprocess.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).expect("read")).expect("JSON");
    v["min"].as_array_mut().expect("min").truncate(3);
    std::fs::write(&file, v.to_string()).expect("written");
    let err = LstmVaeDetector::load(&path, None).expect_err("short min array");
    assert!(err.to_string().contains("preprocess.json") && err.to_string().contains("`min` has 3 values for 17 channels"), "{err}");
}

fn first_difference(a: &[f64], b: &[f64]) -> Option<(usize, f64, f64)> {
    a.iter().zip(b).enumerate().find(|(_, (x, y))| x != y).map(|(i, (x, y))| (i, *x, *y))
}

#[test]
fn wrong_channel_counts_and_nan_are_clear_errors() {
    let f = fixture();
    let mut stream = f.detector.stream(ThresholdKind::StateBased);
    let err = stream.push(&[0.0; 4]).expect_err("4 values for a 17-channel model");
    assert!(err.to_string().contains("expected 17 channels"), "{err}");
    let mut row = vec![0.1; 17];
    row[5] = f64::NAN;
    let err = stream.push(&row).expect_err("NaN");
    assert!(err.to_string().contains("torque_j2_nm") && err.to_string().contains("NaN"), "{err}");

    let mut broken = f.test[0].clone();
    let i = broken.samples.iter().position(|s| s.phase.is_feeding()).expect("feeding samples") + 3;
    broken.samples[i].signals[0] = f64::INFINITY;
    let err = f.detector.score(&[broken]).expect_err("infinite input");
    assert!(err.to_string().contains("sound_energy") && err.to_string().contains("step 3"), "{err}");

    let mut config = small_config();
    config.model.latent = 2;
    let err = LstmVaeDetector::fit(&f.train, &[], &ChannelSet::raw17(), config, &mut |_| {}).expect_err("prior of 3 for latent 2");
    assert!(err.to_string().contains("model.prior_start"), "{err}");
}

#[test]
fn train_score_and_detect_commands_work_together() {
    let f = fixture();
    let dir = tempfile::tempdir().expect("temp dir");
    let config = dir.path().join("detector.toml");
    std::fs::write(&config, "[model]\nhidden = 8\n[training]\nmax_epochs = 3\nbatch_size = 8\n").expect("config");
    let model = dir.path().join("model");
    let (data, model_s, config_s) = (f.data.display().to_string(), model.display().to_string(), config.display().to_string());
    let out = common::feedlab(&["train", "--data", &data, "--channels", "features4", "--config", &config_s, "--out", &model_s]);
    assert!(out.status.success(), "train: {}", common::stderr(&out));
    for file in ["checkpoint.json", "config.json", "preprocess.json", "threshold.json", "training.json", "model.bpk"] {
        assert!(model.join(file).is_file(), "{file} missing");
    }

    let scores = dir.path().join("scores.parquet");
    let scores_s = scores.display().to_string();
    let rrd_path = dir.path().join("scores.rrd");
    let out = common::feedlab(&[
        "score",
        "--model",
        &model_s,
        "--data",
        &data,
        "--set",
        "test",
        "--out",
        &scores_s,
        "--save",
        &rrd_path.display().to_string(),
    ]);
    assert!(out.status.success(), "score: {}", common::stderr(&out));
    let rows = common::rows(&rrd_path, dir.path());
    let trained = LstmVaeDetector::load(&model, None).expect("the trained checkpoint");
    for e in &f.test {
        let root = format!("/executions/{:04}", e.info.execution_id);
        // A score per step of the model's clock over the whole window.
        let steps = trained.preprocessor.scoring_steps(&trained.channels().window(e).expect("window"));
        assert_eq!(common::count(&rows, &format!("{root}/detector/score/score"), "Scalars:scalars"), steps, "{root}");
        assert_eq!(common::count(&rows, &format!("{root}/signals/force/force_z_n"), "Scalars:scalars"), e.samples.len(), "{root}");
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("execution AUC") && stdout.contains("s after the onset"), "{stdout}");
    assert!(scores.is_file());

    // Two executions of three steps each, columns in another order plus an extra one.
    let input = "extra,feat_spoon_mouth_distance_m,feat_accumulated_force_ns,feat_joint1_torque_nm,feat_sound_energy\n\
                 1,0.0,0.0,0.0,0.01\n1,-0.001,0.01,0.02,0.01\n1,-0.002,0.02,0.05,0.01\nreset\n\
                 1,0.0,0.0,0.0,0.01\n1,-0.001,0.01,0.02,0.01\n1,-0.002,0.02,0.05,0.01\n";
    let output = detect(&model_s, input);
    assert!(output.status.success(), "detect: {}", common::stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "execution,step,score,threshold,alarm");
    // Samples without times come at the training data's interval and are read onto the
    // model's clock: as many steps as fit in their 0.1 s.
    let (dt, sample) = (trained.preprocessor.step_secs.expect("clock"), trained.preprocessor.sample_secs.expect("interval"));
    let per_execution = (0..).take_while(|&k| k as f64 * dt <= 2.0 * sample + 1e-6 * dt).count();
    assert!(per_execution >= 2, "{dt} s steps over samples {sample} s apart");
    assert_eq!(lines.len(), 1 + 2 * per_execution, "{text}");
    // The same observations after a reset give the same scores.
    let of = |execution: &str| {
        lines[1..].iter().filter(|l| l.starts_with(&format!("{execution},"))).map(|l| l.split_once(',').map(|x| x.1)).collect::<Vec<_>>()
    };
    assert_eq!(of("0"), of("1"));

    // Trained on 4 people, the checkpoint's c was chosen across them.
    let threshold: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("threshold.json")).expect("threshold.json")).expect("json");
    let across = &threshold["calibration"]["across_people"];
    assert_eq!((across["groups"].as_u64(), across["people"].as_u64()), (Some(2), Some(4)), "{threshold}");
    let c_fixed = threshold["calibration"]["c_fixed"].as_f64().expect("c_fixed");
    let pool_median = across["pool_median_fixed"].as_f64().expect("pool median");

    // --adapt 1: after the first execution c is re-centred by its statistic (the fixed
    // threshold's margin is the score; the statistic its 2nd largest) against the pool's median.
    let output = detect_with(&model_s, &["--fixed", "--adapt", "1"], input);
    assert!(output.status.success(), "detect --adapt: {}", common::stderr(&output));
    let text = String::from_utf8_lossy(&output.stdout);
    let field = |line: &str, k: usize| -> f64 { line.split(',').nth(k).expect("field").parse().expect("number") };
    let lines: Vec<&str> = text.lines().collect();
    let (one, two) = (&lines[1..1 + per_execution], &lines[1 + per_execution..1 + 2 * per_execution]);
    let mut first: Vec<f64> = one.iter().map(|l| field(l, 2)).collect();
    first.sort_by(|a, b| b.total_cmp(a));
    for l in one {
        assert!((field(l, 3) - c_fixed).abs() < 1e-3, "the first execution runs at the checkpoint's c: {l}");
    }
    let adapted = c_fixed + first[1] - pool_median;
    for l in two {
        assert!((field(l, 3) - adapted).abs() < 2e-3, "after one execution c is {adapted:.4}: {l}");
    }
    let output = detect_with(&model_s, &["--adapt", "1", "--c", "2"], input);
    assert!(!output.status.success() && common::stderr(&output).contains("--adapt"), "{}", common::stderr(&output));
    // A checkpoint whose c was chosen within its training people has no pool to adapt against.
    let within = dir.path().join("within");
    f.detector.save(&within, false).expect("saved");
    let output = detect_with(&within.display().to_string(), &["--adapt", "1"], "x\n");
    assert!(!output.status.success() && common::stderr(&output).contains("chosen across people"), "{}", common::stderr(&output));

    let output = detect(&model_s, "feat_sound_energy,feat_joint1_torque_nm\n0,0\n");
    assert!(!output.status.success());
    assert!(common::stderr(&output).contains("lacks channel `feat_accumulated_force_ns`"), "{}", common::stderr(&output));
    let output =
        detect(&model_s, "feat_sound_energy,feat_joint1_torque_nm,feat_accumulated_force_ns,feat_spoon_mouth_distance_m\n0,0,nan,0\n");
    assert!(!output.status.success());
    assert!(common::stderr(&output).contains("line 2"), "{}", common::stderr(&output));
}

fn detect(model: &str, input: &str) -> std::process::Output {
    detect_with(model, &[], input)
}

pub(crate) fn detect_with(model: &str, flags: &[&str], input: &str) -> std::process::Output {
    use std::io::Write;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_feedlab"))
        .args(["detect", "--model", model])
        .args(flags)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("detect starts");
    // Written from another thread: detect answers line by line, and a long stream's
    // answers would fill the stdout pipe while this thread still writes.
    let mut stdin = child.stdin.take().expect("stdin");
    let input = input.to_string();
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let output = child.wait_with_output().expect("detect ends");
    // A refusal before reading all input closes the pipe: the write may fail then.
    let _ = writer.join().expect("writer thread");
    output
}

/// A model of series chunks streams a long series in chunks of its training length: the
/// model restarts every `steps` samples, where batch scoring cuts the series, so the
/// stream's scores are the batch scores of consecutive chunks.
#[test]
fn a_series_model_streams_in_chunks_of_its_training_length() {
    use feedlab_detector::channels::RawWindow;
    let channels = ChannelSet::of_columns("all", &["a".into(), "b".into()]).expect("channels");
    let steps = 20;
    let values: Vec<Vec<f64>> = (0..400)
        .map(|i| {
            let t = i as f64 * 0.3;
            vec![t.sin() + 0.02 * ((i * 7919 % 13) as f64 - 6.0), (0.5 * t).cos() + 0.01 * ((i * 104_729 % 7) as f64)]
        })
        .collect();
    let windows: Vec<RawWindow> = values
        .chunks(steps)
        .enumerate()
        .map(|(k, rows)| RawWindow { id: k as u32, times_s: (0..steps).map(|i| (k * steps + i) as f64).collect(), values: rows.to_vec() })
        .collect();
    let mut config = small_config();
    config.model.steps = steps;
    config.model.hidden = 8;
    config.training.max_epochs = 3;
    let detector = LstmVaeDetector::fit_windows(&windows[..16], &[], &channels, config, &mut |_| {}).expect("training runs");
    let batch = detector.score_windows(&windows).expect("batch");
    let mut stream = detector.stream(ThresholdKind::StateBased);
    let mut restarted = 0;
    for (i, row) in values.iter().enumerate() {
        let step = stream.push(row).expect("step");
        let expected = batch[i / steps].score[i % steps];
        assert!(
            (step.score - expected).abs() <= 1e-4 * expected.abs().max(1.0),
            "sample {i}: {} streamed, {expected} in its chunk",
            step.score
        );
        assert_eq!(step.step, i, "one execution: the steps count on");
        restarted += usize::from(i > 0 && i % steps == 0);
    }
    assert_eq!(restarted, 19, "every chunk boundary of the 400 samples was compared");
}

/// The fixture's test set read from its dataset folder (standing in for another person's
/// pre-training data), and the small config at 3 epochs a stage.
fn pretraining_on_disk(f: &Fixture) -> (feedlab_dataset::selection::Selection, LstmVaeConfig) {
    use feedlab_dataset::selection::Selection;
    use feedlab_dataset::store::Reader;
    let on_disk = Selection::of(Reader::open(&f.data).expect("opens"), |e| e.info.set == "test").expect("selected");
    assert_eq!(on_disk.len(), f.test.len());
    let mut config = small_config();
    config.training.max_epochs = 3;
    (on_disk, config)
}

/// Pre-training read part by part from the dataset folder, with its sequences past a
/// zero memory budget (so in a temporary file), gives the detector that pre-training on
/// executions held in memory gives: the same losses and the same scores, bit for bit.
#[test]
fn pretraining_streamed_from_disk_and_spilled_to_a_file_gives_the_same_detector() {
    use feedlab_detector::window_source::NormalWindows;
    let f = fixture();
    let channels = ChannelSet::raw17();
    let (on_disk, mut config) = pretraining_on_disk(f);
    let held = LstmVaeDetector::fit(&f.train, &f.test, &channels, config.clone(), &mut |_| {}).expect("in memory");
    config.training.pretrain_memory_mib = 0;
    let train = channels.normal_windows(&f.train).expect("windows");
    let streamed =
        LstmVaeDetector::fit_windows(&train, &NormalWindows { executions: &on_disk, channels: &channels }, &channels, config, &mut |_| {})
            .expect("streamed");
    let losses = |d: &LstmVaeDetector| -> Vec<(String, usize, f64, f64)> {
        d.report.stages.iter().flat_map(|s| s.epochs.iter().map(|e| (e.stage.clone(), e.epoch, e.train_loss, e.valid_loss))).collect()
    };
    assert_eq!(held.report.stages[0].stage, "pretrain");
    assert_eq!(held.report.stages[0].train_sequences + held.report.stages[0].valid_sequences, NORMAL_TEST as usize);
    assert_eq!(losses(&held), losses(&streamed));
    let scores =
        |d: &LstmVaeDetector| d.score(&f.test[..4]).expect("scores").into_iter().map(|s| (s.score, s.expected)).collect::<Vec<_>>();
    assert_eq!(scores(&held), scores(&streamed));
}

/// `pretraining = "shared"`: the pre-training set alone sets the preprocessing, and a
/// second fit on other training data starts from the same pre-training (memoised, read
/// from disk) that a fit pre-training for itself (in memory, not memoised) reaches: the
/// same pre-training losses, the same preprocessing, the same scores.
#[test]
fn shared_pretraining_is_fitted_once_and_equals_pretraining_for_each_fit() {
    use feedlab_detector::lstm_vae::Pretraining;
    use feedlab_detector::preprocess::Preprocessor;
    use feedlab_detector::window_source::NormalWindows;
    let f = fixture();
    let channels = ChannelSet::raw17();
    let (on_disk, mut config) = pretraining_on_disk(f);
    config.training.pretraining = Pretraining::Shared;
    let pretrain = NormalWindows { executions: &on_disk, channels: &channels };
    let train = channels.normal_windows(&f.train).expect("windows");
    let mut pretrain_epochs = 0;
    let mut count = |e: &feedlab_detector::lstm_vae::training::EpochReport| pretrain_epochs += usize::from(e.stage == "pretrain");
    let first = LstmVaeDetector::fit_windows(&train, &pretrain, &channels, config.clone(), &mut count).expect("first fit");
    // Another fit on part of the training data, as a cross-fitting group's is.
    let second =
        LstmVaeDetector::fit_windows(&train[..train.len() - 2], &pretrain, &channels, config.clone(), &mut count).expect("second fit");
    assert_eq!(pretrain_epochs, first.report.stages[0].epochs.len(), "the second fit pre-trained again");
    let alone = LstmVaeDetector::fit(&f.train, &f.test, &channels, config, &mut |_| {}).expect("in memory");
    let losses = |d: &LstmVaeDetector| -> Vec<(usize, f64, f64)> {
        d.report.stages[0].epochs.iter().map(|e| (e.epoch, e.train_loss, e.valid_loss)).collect()
    };
    assert_eq!(alone.report.stages[0].stage, "pretrain");
    assert_eq!(losses(&first), losses(&alone));
    assert_eq!(losses(&second), losses(&alone));
    assert_eq!(first.preprocessor, second.preprocessor);
    assert_eq!(first.preprocessor, alone.preprocessor);
    let test_windows = channels.normal_windows(&f.test).expect("windows");
    assert_eq!(
        first.preprocessor,
        Preprocessor::fit_source(&channels, &test_windows, first.preprocessor.steps).expect("fits"),
        "fitted on the pre-training set"
    );
    let scores =
        |d: &LstmVaeDetector| d.score(&f.test[..4]).expect("scores").into_iter().map(|s| (s.score, s.expected)).collect::<Vec<_>>();
    assert_eq!(scores(&first), scores(&alone));
}
