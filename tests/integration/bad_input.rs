//! Bad input gets a clear error that names the problem and where, exits non-zero and
//! writes nothing.

use crate::common;
use crate::common::{feedlab, small_scenario, stderr, write_scenario};
use std::path::Path;

fn generate(scenario: &Path, out: &Path) -> std::process::Output {
    feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", &out.display().to_string()])
}

fn generate_force(scenario: &Path, out: &Path) -> std::process::Output {
    feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", &out.display().to_string(), "--force"])
}

fn assert_rejected(text: &str, expect: &[&str]) {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "bad.toml", text);
    let out = tmp.path().join("out");
    let output = generate(&scenario, &out);
    let message = stderr(&output);
    assert!(!output.status.success(), "accepted a bad scenario");
    assert!(message.contains("bad.toml"), "the error names the file: {message}");
    for e in expect {
        assert!(message.contains(e), "the error should mention `{e}`: {message}");
    }
    let left: Vec<_> = std::fs::read_dir(tmp.path()).expect("list").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("bad.toml")], "nothing else is written");
}

#[test]
fn malformed_toml_is_rejected() {
    assert_rejected("name = \"x\"\nseed = [", &["line 2"]);
}

#[test]
fn unknown_key_is_rejected_by_name() {
    let text = small_scenario(2, 2).replace("[population]\n", "[population]\nmouth_heigth_m = 0.3\n");
    assert_rejected(&text, &["mouth_heigth_m"]);
}

#[test]
fn negative_count_is_rejected() {
    let text = small_scenario(2, 2).replace("normal = 2", "normal = -3");
    assert_rejected(&text, &["normal"]);
}

#[test]
fn out_of_range_value_is_rejected_by_key() {
    let text = small_scenario(2, 2).replace("lip_force_n = [0.8, 2.5]", "lip_force_n = [2.5, 0.8]");
    assert_rejected(&text, &["lip_force_n"]);
    let text = small_scenario(2, 2).replace("participants = [0, 1]", "participants = [0, 5]");
    assert_rejected(&text, &["set[0].participants", "participant 5"]);
}

#[test]
fn an_unknown_robot_is_rejected_by_name() {
    let text = small_scenario(1, 1).replace("scene = \"SCENE\"", "scene = \"SCENE\"\nrobot = \"kuka\"");
    assert_rejected(&text, &["`robot`", "`kuka`: no such robot", "robots/kuka/robot.toml"]);
}

#[test]
fn missing_scene_is_rejected() {
    let text = small_scenario(1, 1).replace("scene = \"SCENE\"", "scene = \"nowhere.xml\"");
    assert_rejected(&text, &["scene", "nowhere.xml"]);
}

#[test]
fn an_existing_dataset_is_not_overwritten_without_force() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(1, 1));
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).expect("mkdir");
    std::fs::write(out.join("keep.txt"), "precious").expect("write");
    let output = generate(&scenario, &out);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("--force"), "{}", stderr(&output));
    assert_eq!(std::fs::read_to_string(out.join("keep.txt")).expect("kept"), "precious");
}

#[test]
fn force_replaces_only_a_feedlab_dataset() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(1, 1));
    // A user's own folder: --force refuses it, names what is there, and keeps it.
    let thesis = tmp.path().join("thesis");
    std::fs::create_dir_all(thesis.join("figures")).expect("mkdir");
    std::fs::write(thesis.join("chapter1.tex"), "precious").expect("write");
    let output = generate_force(&scenario, &thesis);
    assert!(!output.status.success(), "--force replaced a folder feedlab did not write");
    let message = stderr(&output);
    assert!(message.contains("not a feedlab dataset") && message.contains("chapter1.tex"), "{message}");
    assert_eq!(std::fs::read_to_string(thesis.join("chapter1.tex")).expect("kept"), "precious");
    assert!(thesis.join("figures").is_dir());
    let siblings: Vec<_> = std::fs::read_dir(tmp.path()).expect("list").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(siblings.len(), 2, "no staging debris: {siblings:?}");
    // A file is refused too.
    let file = tmp.path().join("notes.txt");
    std::fs::write(&file, "notes").expect("write");
    assert!(!generate_force(&scenario, &file).status.success());
    assert_eq!(std::fs::read_to_string(&file).expect("kept"), "notes");
    // Our own dataset is replaced, and so is an empty folder.
    let out = tmp.path().join("out");
    assert!(generate(&scenario, &out).status.success());
    assert!(generate_force(&scenario, &out).status.success(), "a feedlab dataset is replaced with --force");
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).expect("mkdir");
    assert!(generate_force(&scenario, &empty).status.success());
    // A checkpoint folder is not a dataset: refused.
    let model = tmp.path().join("model");
    std::fs::create_dir(&model).expect("mkdir");
    std::fs::write(model.join("checkpoint.json"), "{}").expect("write");
    let output = generate_force(&scenario, &model);
    assert!(!output.status.success() && stderr(&output).contains("checkpoint.json"), "{}", stderr(&output));
}

#[test]
fn a_truncated_dataset_file_is_reported_by_name() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(1, 1));
    let out = tmp.path().join("out");
    assert!(generate(&scenario, &out).status.success());
    let steps = out.join("steps/part-00000.parquet");
    let bytes = std::fs::read(&steps).expect("read");
    std::fs::write(&steps, &bytes[..bytes.len() / 2]).expect("truncate");
    let output = feedlab(&["inspect", &out.display().to_string()]);
    assert!(!output.status.success());
    let message = stderr(&output);
    assert!(message.contains("steps/part-00000.parquet") && message.contains("truncated"), "{message}");
}

#[test]
fn bad_detector_configs_and_inputs_are_named_and_nothing_is_written() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let model = tmp.path().join("model");
    let (m, d) = (model.display().to_string(), tmp.path().join("no-data").display().to_string());
    let cases: [(&str, &[&str]); 3] = [
        ("[model]\nhiden = 8\n", &["det.toml", "hiden"]),
        ("[training]\nvalidation_fraction = 1.5\n", &["training.validation_fraction", "(0, 1)"]),
        ("[model]\nlatent = 2\n", &["model.prior_start", "2 values"]),
    ];
    for (text, expect) in cases {
        let config = tmp.path().join("det.toml");
        std::fs::write(&config, text).expect("config");
        let output = feedlab(&["train", "--data", &d, "--config", &config.display().to_string(), "--out", &m]);
        assert!(!output.status.success(), "accepted {text:?}");
        for e in expect {
            assert!(stderr(&output).contains(e), "the error should mention `{e}`: {}", stderr(&output));
        }
    }
    let output = feedlab(&["train", "--data", &d, "--channels", "raw17,no_such_channel", "--out", &m]);
    assert!(!output.status.success() && stderr(&output).contains("unknown channel `no_such_channel`"), "{}", stderr(&output));
    let output = feedlab(&["train", "--data", &d, "--out", &m]);
    assert!(!output.status.success() && stderr(&output).contains("no-data"), "{}", stderr(&output));
    let output = feedlab(&["score", "--model", &d, "--data", &d, "--out", &tmp.path().join("s.parquet").display().to_string()]);
    assert!(!output.status.success() && stderr(&output).contains("not a detector checkpoint"), "{}", stderr(&output));
    let left: Vec<_> = std::fs::read_dir(tmp.path()).expect("list").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("det.toml")], "nothing else is written");
}

#[test]
fn bad_experiment_settings_are_named_with_their_file_and_key() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(2, 2));
    // Each case: the methods, the settings' sections, and what the error must name.
    let cases: [(&str, &str, &[&str]); 7] = [
        ("random", "[baselines]\nbatch_size = 0\n", &["baselines.batch_size"]),
        ("random", "[baselines]\nwindow = 0\n", &["baselines.window"]),
        ("random", "[baselines]\nhmm_bandwidth = 0.0\n", &["baselines.hmm_bandwidth"]),
        ("random", "[baselines]\nosvm_nu = 1.5\n", &["baselines.osvm_nu"]),
        ("random", "[evaluation]\ndelay_at_fpr = 0.0\n", &["evaluation.delay_at_fpr"]),
        ("random", "[evaluation.bootstrap]\nresamples = 3\n", &["evaluation.bootstrap.resamples"]),
        // Shared pre-training on an input that does not pre-train: refused before any fold runs.
        (
            "lstm_vae",
            "[lstm_vae.training]\npretraining = \"shared\"\n",
            &["lstm_vae.training.pretraining", "pretrain_inputs", "`features4`"],
        ),
    ];
    for (method, section, keys) in cases {
        let path = tmp.path().join("exp.toml");
        let text = format!(
            "name = \"e\"\nscenario = {:?}\ndataset = \"data\"\ninputs = [\"features4\"]\nmethods = [\"{method}\"]\n{section}",
            scenario.display().to_string()
        );
        std::fs::write(&path, text).expect("experiment");
        let out = tmp.path().join("results");
        let output = feedlab(&["experiment", &path.display().to_string(), "--out", &out.display().to_string()]);
        assert!(!output.status.success(), "accepted {section:?}");
        let message = stderr(&output);
        assert!(message.contains("exp.toml") && keys.iter().all(|k| message.contains(k)), "{section:?}: {message}");
        assert!(!out.exists() && !tmp.path().join("data").exists(), "{section:?}: something was written");
    }
    let output = feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", "unused", "--jobs", "0"]);
    assert!(!output.status.success() && stderr(&output).contains("--jobs"), "--jobs 0: {}", stderr(&output));
}

/// A small tmpfs mounted for one test, unmounted when dropped.
struct Tmpfs {
    dir: tempfile::TempDir,
}

impl Tmpfs {
    /// `None` when this process may not mount (not root): the test then says so.
    fn mount(size_kib: u32) -> Option<Tmpfs> {
        let dir = tempfile::tempdir().expect("temp dir");
        let status = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size_kib}k"), "tmpfs", &dir.path().display().to_string()])
            .status()
            .ok()?;
        status.success().then_some(Tmpfs { dir })
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(self.dir.path()).status();
    }
}

#[test]
fn a_full_disk_names_the_path_and_keeps_the_previous_output() {
    let Some(disk) = Tmpfs::mount(256) else {
        eprintln!("not run: mounting a tmpfs needs root (CI runs as root)");
        return;
    };
    let tmp = tempfile::tempdir().expect("temp dir");
    let small = write_scenario(tmp.path(), "small.toml", &small_scenario(1, 1));
    let large = write_scenario(tmp.path(), "large.toml", &small_scenario(2, 8));
    let out = disk.dir.path().join("data");
    assert!(generate(&small, &out).status.success(), "the small dataset fits");
    let before = common::tree(&out);
    // About 400 KiB: does not fit beside the first one.
    let output = generate_force(&large, &out);
    assert!(!output.status.success(), "a write that could not fit succeeded");
    let message = stderr(&output);
    assert!(message.contains("No space left on device") && message.contains(&disk.dir.path().display().to_string()), "{message}");
    assert!(common::tree(&out) == before, "the previous dataset changed");
    let left: Vec<_> = std::fs::read_dir(disk.dir.path()).expect("list").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("data")], "staging debris on the full disk");
    assert!(feedlab(&["inspect", &out.display().to_string()]).status.success(), "the previous dataset still reads");
}

#[test]
fn inputs_beyond_the_limits_are_refused_up_front() {
    // 4 x 10^9 executions: refused at load, before any plan is drawn.
    let text = small_scenario(2, 2).replace("normal = 2", "normal = 4000000000");
    assert_rejected(&text, &["set", "more than the 100000000"]);
    // A 1 GiB + 1 byte CSV (sparse: it takes no disk) is refused before it is read.
    let tmp = tempfile::tempdir().expect("temp dir");
    let big = tmp.path().join("big.csv");
    std::fs::File::create(&big).expect("create").set_len((1 << 30) + 1).expect("sparse file");
    let out = tmp.path().join("out");
    let output = feedlab(&["import", "--input", &big.display().to_string(), "--out", &out.display().to_string(), "--train-rows", "10"]);
    let message = stderr(&output);
    assert!(!output.status.success() && message.contains("big.csv") && message.contains("larger than the 1073741824 bytes"), "{message}");
    assert!(!out.exists());
}
