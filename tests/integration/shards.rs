//! Generation and studies split into shards (as a Slurm array runs them), through the
//! binary: the same bytes as one process, resumable after SIGKILL, and every mismatch,
//! duplicate and gap refused by name with nothing overwritten.

use crate::common;

use crate::common::{
    dataset_content, feedlab, generate, result_rows, root, small_scenario, small_scenario_with_anomalies, stderr, tree, write_scenario,
};
use feedlab_dataset::shards::GENERATION_FILE;
use feedlab_dataset::store::{self, MANIFEST_FILE};
use std::path::{Path, PathBuf};

fn shard(scenario: &Path, out: &Path, k: usize, n: usize, extra: &[&str]) -> std::process::Output {
    let (scenario, out, spec) = (scenario.display().to_string(), out.display().to_string(), format!("{k}/{n}"));
    let mut args = vec!["generate", "--scenario", &scenario, "--out", &out, "--shard", &spec, "--jobs", "1"];
    args.extend_from_slice(extra);
    feedlab(&args)
}

fn merge(out: &Path) -> std::process::Output {
    feedlab(&["merge", &out.display().to_string()])
}

/// 100 executions of 3 people: 4 parts (the last one short).
fn hundred(dir: &Path) -> PathBuf {
    write_scenario(dir, "s.toml", &small_scenario_with_anomalies(3, 97, &["system_freeze", "touch_by_user", "sound_from_user"]))
}

#[test]
fn shards_in_any_order_merge_into_the_bytes_of_one_process() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = hundred(tmp.path());
    let whole = tmp.path().join("whole");
    generate(&scenario, &whole, &["--jobs", "2"]);
    let split = tmp.path().join("split");
    for k in [2, 0, 3] {
        let output = shard(&scenario, &split, k, 4, &[]);
        assert!(output.status.success(), "shard {k}: {}", stderr(&output));
    }
    // A reader and a merge before the last shard: refused, naming what is missing.
    let inspect = feedlab(&["inspect", &split.display().to_string()]);
    assert!(!inspect.status.success() && stderr(&inspect).contains("3 of its 4 shards"), "{}", stderr(&inspect));
    let early = merge(&split);
    assert!(!early.status.success() && stderr(&early).contains("shard 1/4"), "{}", stderr(&early));
    assert!(!split.join(MANIFEST_FILE).exists(), "an incomplete merge wrote a manifest");
    assert!(shard(&scenario, &split, 1, 4, &[]).status.success());
    let merged = merge(&split);
    assert!(merged.status.success(), "{}", stderr(&merged));
    let (a, b) = (dataset_content(&whole), dataset_content(&split));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (file, bytes) in &a {
        assert!(bytes == &b[file], "{} differs between one process and 4 shards", file.display());
    }
    assert_eq!(a.keys().filter(|f| f.starts_with("steps")).count(), 4, "100 executions make 4 parts");
    assert_eq!(store::read(&split).expect("reads").executions, store::read(&whole).expect("reads").executions);
    // Merging again changes nothing.
    assert!(merge(&split).status.success());
    assert!(dataset_content(&split) == b);
}

#[test]
fn mismatched_duplicate_and_malformed_shards_are_refused_and_nothing_is_overwritten() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(2, 40));
    let out = tmp.path().join("d");
    assert!(shard(&scenario, &out, 0, 2, &[]).status.success());
    let before = tree(&out);
    let other_text = write_scenario(tmp.path(), "t.toml", &small_scenario(2, 40).replace("seed = 11", "seed = 11\n# edited"));
    let cases: [(&Path, usize, usize, &[&str], &str); 5] = [
        (&scenario, 1, 2, &["--seed", "12"], "seed 11 (this run: 12)"),
        (&scenario, 1, 3, &[], "N = 2 (this run: 3)"),
        (&other_text, 1, 2, &[], "another scenario text"),
        (&scenario, 0, 2, &[], "shard 0/2 of"),
        (&scenario, 1, 2, &["--force"], "does not go with --shard"),
    ];
    for (scenario, k, n, extra, expected) in cases {
        let output = shard(scenario, &out, k, n, extra);
        assert!(!output.status.success(), "{k}/{n} {extra:?} was accepted");
        assert!(stderr(&output).contains(expected), "{k}/{n} {extra:?}: {}", stderr(&output));
        assert!(tree(&out) == before, "{k}/{n} {extra:?} changed the folder");
    }
    // A finished shard is skipped with --resume; K/N is checked before anything runs.
    let resumed = shard(&scenario, &out, 0, 2, &["--resume"]);
    assert!(resumed.status.success() && String::from_utf8_lossy(&resumed.stdout).contains("already finished"), "{}", stderr(&resumed));
    for bad in ["2/2", "0/0", "1", "a/2"] {
        let output =
            feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", &out.display().to_string(), "--shard", bad]);
        assert!(!output.status.success() && stderr(&output).contains(bad), "--shard {bad}: {}", stderr(&output));
    }
    assert!(tree(&out) == before);
    // A generation started by another build of feedlab.
    let generation = out.join(GENERATION_FILE);
    let text = std::fs::read_to_string(&generation).expect("generation.json");
    let program = text.lines().find(|l| l.contains("\"program\"")).expect("program line").to_string();
    std::fs::write(&generation, text.replace(&program, "  \"program\": \"feedlab 0.0.9 build 000000000000\",")).expect("edit");
    let output = shard(&scenario, &out, 1, 2, &[]);
    assert!(!output.status.success() && stderr(&output).contains("another build of feedlab"), "{}", stderr(&output));
    assert!(!out.join("shards/1-of-2.json").exists());
    // A user's folder is not a generation to add to.
    let thesis = tmp.path().join("thesis");
    std::fs::create_dir(&thesis).expect("mkdir");
    std::fs::write(thesis.join("chapter1.tex"), "text").expect("write");
    let output = shard(&scenario, &thesis, 0, 2, &[]);
    assert!(!output.status.success() && stderr(&output).contains("thesis"), "{}", stderr(&output));
    assert_eq!(tree(&thesis).len(), 1, "files were added to a user's folder");
}

#[test]
fn a_merge_names_a_shard_whose_part_changed_after_it_was_recorded() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(2, 70));
    let out = tmp.path().join("d");
    for k in 0..3 {
        assert!(shard(&scenario, &out, k, 3, &[]).status.success());
    }
    let part = out.join("steps/part-00001.parquet");
    let bytes = std::fs::read(&part).expect("read");
    std::fs::write(&part, &bytes[..bytes.len() / 2]).expect("truncate");
    let output = merge(&out);
    assert!(!output.status.success(), "merged a truncated part");
    let message = stderr(&output);
    assert!(message.contains("part-00001.parquet") && message.contains("rerun shard 1/3"), "{message}");
    assert!(!out.join(MANIFEST_FILE).exists());
}

#[test]
fn a_generation_killed_with_sigkill_resumes_to_the_same_bytes() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = hundred(tmp.path());
    let whole = tmp.path().join("whole");
    generate(&scenario, &whole, &["--jobs", "2"]);
    let expected = dataset_content(&whole);
    let mut interrupted = 0;
    // Killed at three points drawn from seeds: once 1, 2 and 3 of its 4 parts are
    // written, plus 0-299 ms, so a kill lands anywhere in the next part.
    for (parts, seed) in (1..=3).zip([7u64, 11, 13]) {
        let extra = std::time::Duration::from_millis((seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 32) % 300);
        let out = tmp.path().join(format!("killed-{parts}"));
        let args =
            ["generate", "--scenario", &scenario.display().to_string(), "--out", &out.display().to_string(), "--resume", "--jobs", "2"]
                .map(String::from);
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_feedlab"))
            .args(&args)
            .current_dir(root())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawned");
        let written = || {
            std::fs::read_dir(out.join("executions"))
                .map_or(0, |d| d.filter_map(Result::ok).filter(|e| e.file_name().to_string_lossy().ends_with(".parquet")).count())
        };
        let started = std::time::Instant::now();
        while written() < parts && !out.join(MANIFEST_FILE).exists() && started.elapsed().as_secs() < 120 {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        std::thread::sleep(extra);
        child.kill().expect("SIGKILL");
        child.wait().expect("reaped");
        interrupted += usize::from(!out.join(MANIFEST_FILE).exists());
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let output = feedlab(&refs);
        assert!(output.status.success(), "rerun after a kill at {parts} parts: {}", stderr(&output));
        let kept = String::from_utf8_lossy(&output.stdout).contains("kept");
        let again = dataset_content(&out);
        assert_eq!(again.keys().collect::<Vec<_>>(), expected.keys().collect::<Vec<_>>(), "killed at {parts} parts");
        for (file, bytes) in &expected {
            assert!(bytes == &again[file], "killed at {parts} parts (kept finished parts: {kept}): {} differs", file.display());
        }
        let debris: Vec<_> = tree(&out).into_keys().filter(|p| p.to_string_lossy().contains(".partial-")).collect();
        assert!(debris.is_empty(), "killed at {parts} parts, left {debris:?}");
    }
    assert!(interrupted > 0, "no kill landed half-way through the generation");
}

#[test]
fn a_study_run_as_shards_gives_the_results_of_one_process() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let study = common::small_study(tmp.path());
    let (study, split) = (study.display().to_string(), tmp.path().join("split"));
    // A shard does not generate the dataset (several would race): it says how.
    let early = feedlab(&["experiment", &study, "--out", &split.display().to_string(), "--shard", "0/3"]);
    assert!(!early.status.success() && stderr(&early).contains("feedlab generate"), "{}", stderr(&early));
    let whole = tmp.path().join("whole");
    let output = feedlab(&["experiment", &study, "--out", &whole.display().to_string(), "--jobs", "2"]);
    assert!(output.status.success(), "{}", stderr(&output));
    for k in [1, 2, 0] {
        let output = feedlab(&["experiment", &study, "--out", &split.display().to_string(), "--shard", &format!("{k}/3"), "--jobs", "1"]);
        assert!(output.status.success(), "shard {k}: {}", stderr(&output));
        assert!(!split.join("results.json").exists(), "a shard wrote the report");
    }
    let folds = tree(&split.join("folds"));
    let cross_fit = |p: &&PathBuf| p.starts_with("cross-fits");
    assert_eq!(folds.keys().filter(|p| !cross_fit(p)).count(), 24, "the 3 shards ran the study's 24 fold jobs");
    let names = |t: &std::collections::BTreeMap<PathBuf, Vec<u8>>| t.keys().filter(cross_fit).cloned().collect::<Vec<_>>();
    assert_eq!(names(&folds), names(&tree(&whole.join("folds"))), "the shards fitted the cross-fits one process does");
    let report = feedlab(&["experiment", &study, "--out", &split.display().to_string(), "--jobs", "2"]);
    assert!(report.status.success(), "{}", stderr(&report));
    assert_eq!(result_rows(&split.join("results.json")), result_rows(&whole.join("results.json")));
    assert!(tree(&split.join("folds")) == folds, "the report run recomputed folds the shards had cached");
}

#[test]
fn a_resume_removes_the_record_copy_a_run_killed_before_linking_it_left_and_goes_on() {
    // Killed while writing generation.json: only its private copy is in the folder.
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(2, 2));
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).expect("out");
    let mut child = std::process::Command::new("true").spawn().expect("spawn");
    let gone = child.id();
    child.wait().expect("wait");
    let left = out.join(format!("{GENERATION_FILE}.partial-{gone}"));
    std::fs::write(&left, "{\"half\": ").expect("write");
    let run = feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", &out.display().to_string(), "--resume"]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(!left.exists(), "the dead run's copy stayed");
    store::read(&out).expect("a dataset");
    // A copy whose writer still runs is not ours to remove: the folder is refused.
    let other = tmp.path().join("other");
    std::fs::create_dir_all(&other).expect("other");
    let live = other.join(format!("{GENERATION_FILE}.partial-{}", std::process::id()));
    std::fs::write(&live, "{").expect("write");
    let run = feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", &other.display().to_string(), "--resume"]);
    assert!(!run.status.success() && live.exists(), "{}", stderr(&run));
}
