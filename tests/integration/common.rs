//! Helpers shared by the end-to-end tests of the `feedlab` binary.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard};

/// Held by the tests that need both cores for minutes at a time (the Slurm cluster's
/// jobs, the headless browser's software rendering), so that they never run at the same
/// time as each other inside the one test binary.
pub fn exclusive() -> MutexGuard<'static, ()> {
    static CORES: Mutex<()> = Mutex::new(());
    CORES.lock().unwrap_or_else(|e| e.into_inner())
}

/// The project root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the `feedlab` binary with `args` from the project root.
pub fn feedlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_feedlab")).args(args).current_dir(root()).output().expect("the feedlab binary runs")
}

/// Runs `feedlab generate` on `scenario` into `out` with `extra` arguments, asserting
/// that it succeeds.
pub fn generate(scenario: &Path, out: &Path, extra: &[&str]) {
    let (scenario, out) = (scenario.display().to_string(), out.display().to_string());
    let mut args = vec!["generate", "--scenario", &scenario, "--out", &out];
    args.extend_from_slice(extra);
    let output = feedlab(&args);
    assert!(output.status.success(), "generate failed: {}", stderr(&output));
}

/// Standard error as text.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Writes a scenario file next to a copy of nothing else: `scene` is made absolute.
pub fn write_scenario(dir: &Path, name: &str, text: &str) -> PathBuf {
    let scene = root().join("assets/feeding_scene.xml");
    let path = dir.join(name);
    std::fs::write(&path, text.replace("SCENE", &scene.display().to_string())).expect("scenario written");
    path
}

/// [`small_scenario`] with one anomalous execution of each of `types` added to its set.
pub fn small_scenario_with_anomalies(participants: u32, normal: u32, types: &[&str]) -> String {
    let names: Vec<String> = types.iter().map(|t| format!("\"{t}\"")).collect();
    small_scenario(participants, normal).replace(
        &format!("normal = {normal}"),
        &format!("normal = {normal}\nanomalous = {}\nanomaly_types = [{}]", types.len(), names.join(", ")),
    )
}

/// A small valid scenario: `participants` people, `executions` runs.
pub fn small_scenario(participants: u32, executions: u32) -> String {
    let people: Vec<String> = (0..participants).map(|p| p.to_string()).collect();
    format!(
        r#"name = "small"
seed = 11
scene = "SCENE"

[population]
participants = {participants}
mouth_offset_x_m = [-0.03, 0.03]
mouth_offset_y_m = [-0.04, 0.04]
mouth_offset_z_m = [-0.04, 0.04]
seating_jitter_m = [0.002, 0.006]
head_yaw_rad = [-0.15, 0.15]
head_pitch_rad = [-0.1, 0.1]
head_sway_m = [0.0005, 0.003]
head_sway_hz = [0.1, 0.4]
tremor_rad = [0.0, 0.01]
lip_force_n = [0.8, 2.5]
take_delay_s = [0.1, 0.4]
take_duration_s = [0.6, 1.2]

[[food]]
name = "yogurt"
mass_kg = 0.008
viscosity_ns_per_m = 1.5

[[utensil]]
name = "silicone_spoon"
length_m = 0.17
mass_kg = 0.025
bowl_width_m = 0.036
stiffness_nm_per_rad = 0.6

[[set]]
name = "train"
participants = [{}]
foods = ["yogurt"]
utensils = ["silicone_spoon"]
normal = {executions}
"#,
        people.join(", ")
    )
}

/// Keeps the Rerun tool's settings (analytics notice, caches) inside `home`, a test's
/// folder, instead of the user's.
pub fn sandboxed(command: &mut Command, home: &Path) {
    command.env("XDG_CONFIG_HOME", home.join("config")).env("XDG_DATA_HOME", home.join("data")).env("XDG_CACHE_HOME", home.join("cache"));
}

pub fn rerun_cli() -> PathBuf {
    let bin = root().join(".deps/rerun/rerun");
    assert!(bin.exists(), "{} is missing: run `make setup` (scripts/setup-rerun.sh)", bin.display());
    bin
}

/// Runs `rerun rrd SUBCOMMAND FILE` with its settings kept in a temporary folder.
pub fn rrd(subcommand: &str, file: &Path, home: &Path) -> (bool, String) {
    let mut command = Command::new(rerun_cli());
    command.args(["rrd", subcommand]).arg(file);
    sandboxed(&mut command, home);
    let output = command.output().expect("the rerun tool runs");
    let text = String::from_utf8_lossy(&output.stdout).into_owned() + &String::from_utf8_lossy(&output.stderr);
    (output.status.success(), text)
}

/// Rows per (entity path, data columns) in the recording, from `rerun rrd print`.
pub fn rows(file: &Path, home: &Path) -> BTreeMap<(String, String), usize> {
    let (ok, text) = rrd("print", file, home);
    assert!(ok, "rerun rrd print failed: {text}");
    let mut out = BTreeMap::new();
    for line in text.lines().filter(|l| l.starts_with("Chunk(")) {
        // Chunk(ID) with N rows (SIZE) - ENTITY - data columns: [COLUMNS]
        let n: usize =
            line.split(" with ").nth(1).and_then(|r| r.split(' ').next()).and_then(|n| n.replace(' ', "").parse().ok()).unwrap_or(0);
        let mut parts = line.split(" - ");
        let (_, entity, columns) = (parts.next(), parts.next().unwrap_or(""), parts.next().unwrap_or(""));
        *out.entry((entity.to_string(), columns.to_string())).or_default() += n;
    }
    out
}

pub fn count(rows: &BTreeMap<(String, String), usize>, entity: &str, column: &str) -> usize {
    rows.iter().filter(|((e, c), _)| e == entity && c.contains(column)).map(|(_, n)| n).sum()
}

/// Every file under `dir` (recursively) with its bytes, by path relative to `dir`.
pub fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).expect("list") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                walk(root, &path, out);
            } else {
                out.insert(path.strip_prefix(root).expect("inside").to_path_buf(), std::fs::read(&path).expect("read"));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The first part of a dataset's per-sample table (all of a dataset of up to 32 executions).
pub fn steps_part0(dir: &Path) -> PathBuf {
    dir.join(feedlab_dataset::parts::files(0).0)
}

/// A small study of the fast methods on 3 people (24 fold jobs), for killing, resuming
/// and sharding; its dataset goes to `dir/data`.
pub fn small_study(dir: &Path) -> PathBuf {
    let types = ["system_freeze", "sound_from_user", "touch_by_user"];
    let scenario = write_scenario(dir, "small.toml", &small_scenario_with_anomalies(3, 9, &types));
    let path = dir.join("study.toml");
    let text = format!(
        "name = \"small\"\nscenario = {:?}\ndataset = {:?}\ninputs = [\"features4\", \"raw17\"]\nmethods = [\"random\", \"osvm\", \"hmm_gp\", \"ae\"]\n\n[baselines]\nmax_epochs = 5\n",
        scenario.display().to_string(),
        dir.join("data").display().to_string()
    );
    std::fs::write(&path, text).expect("study written");
    path
}

/// A dataset's content: the manifest and every part, without the record of how it was
/// split into shards (generation.json and the shards' records).
pub fn dataset_content(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = tree(dir);
    files.retain(|path, _| {
        !path.starts_with(feedlab_dataset::shards::SHARDS_DIR) && path != Path::new(feedlab_dataset::shards::GENERATION_FILE)
    });
    files
}

/// The (input, method, summary) of every row of a study's results.json: what must be
/// equal between two runs of the same study (wall times aside).
pub fn result_rows(results: &Path) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(results).expect("results.json")).expect("json");
    v["rows"].as_array().expect("rows").iter().map(|r| serde_json::json!([r["input"], r["method"], r["summary"]])).collect()
}
