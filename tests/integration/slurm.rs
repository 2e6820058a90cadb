//! The job scripts of `deploy/slurm/` on a real Slurm: a single-node cluster started on
//! this machine (installed from Debian's packages if missing), the quick scenario as a
//! 4-task generation array and its merge, then the quick study as a 4-task array and its
//! report, chained with `afterok`; the results must equal a one-process run's.

use crate::common::{dataset_content, feedlab, result_rows, root, stderr, tree};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A running local cluster, stopped (by its daemons' pids) when dropped.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let output = Command::new(root().join("deploy/slurm/local-cluster.sh"))
            .args(["start", &dir.display().to_string()])
            .output()
            .expect("script runs");
        assert!(output.status.success(), "the local cluster did not start: {}{}", stderr(&output), String::from_utf8_lossy(&output.stdout));
        Cluster { dir: dir.to_path_buf(), conf: dir.join("slurm.conf") }
    }

    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf).env("FEEDLAB", env!("CARGO_BIN_EXE_feedlab")).current_dir(root());
        c
    }

    /// Submits `deploy/slurm/submit.sh KIND FILE 4 OUT [AFTER]`; returns its closing job's id.
    fn submit(&self, kind: &str, file: &Path, out: &Path, after: Option<&str>) -> String {
        let script = root().join("deploy/slurm/submit.sh").display().to_string();
        let mut c = self.command(&script);
        c.args([kind, &file.display().to_string(), "4", &out.display().to_string()]);
        c.args(after);
        let output = c.output().expect("submit.sh runs");
        assert!(output.status.success(), "submit.sh {kind}: {}", stderr(&output));
        String::from_utf8_lossy(&output.stdout).trim().to_string()
    }

    /// The state Slurm reports for job `id` once it has ended.
    fn wait(&self, id: &str, limit: Duration) -> String {
        let started = Instant::now();
        loop {
            let output = self.command("scontrol").args(["show", "job", id, "-o"]).output().expect("scontrol runs");
            let text = String::from_utf8_lossy(&output.stdout).into_owned();
            let state = text.split_whitespace().find_map(|f| f.strip_prefix("JobState=")).unwrap_or("UNKNOWN").to_string();
            if !["PENDING", "RUNNING", "CONFIGURING", "COMPLETING", "UNKNOWN"].contains(&state.as_str()) || started.elapsed() > limit {
                return state;
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new(root().join("deploy/slurm/local-cluster.sh")).args(["stop", &self.dir.display().to_string()]).status();
    }
}

/// What each log folder's jobs printed, for a failure message.
fn logs(dirs: &[PathBuf]) -> String {
    dirs.iter().flat_map(|d| tree(d)).map(|(f, b)| format!("--- {}\n{}", f.display(), String::from_utf8_lossy(&b))).collect()
}

#[test]
fn the_quick_scenario_and_study_run_as_slurm_arrays_and_equal_one_process() {
    let _cores = crate::common::exclusive();
    // Only root can install and start the daemons (CI runs as root).
    let uid = Command::new("id").arg("-u").output().expect("id runs");
    if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
        eprintln!("not run: starting Slurm needs root");
        return;
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    let cluster = Cluster::start(&tmp.path().join("cluster"));
    let (data, results) = (tmp.path().join("data"), tmp.path().join("results"));
    let scenario = root().join("scenarios/quick.toml");
    let experiment = tmp.path().join("quick.toml");
    let text = std::fs::read_to_string(root().join("experiments/quick.toml"))
        .expect("quick experiment")
        .replace("scenario = \"../scenarios/quick.toml\"", &format!("scenario = {:?}", scenario.display().to_string()))
        .replace("dataset = \"../out/quick\"", &format!("dataset = {:?}", data.display().to_string()));
    std::fs::write(&experiment, text).expect("experiment written");

    let merged = cluster.submit("generate", &scenario, &data, None);
    let reported = cluster.submit("study", &experiment, &results, Some(&merged));
    let log_dirs = [tmp.path().join("data.logs"), tmp.path().join("results.logs")];
    let state = cluster.wait(&reported, Duration::from_secs(1200));
    assert_eq!(state, "COMPLETED", "the chain did not complete:\n{}", logs(&log_dirs));
    let names: Vec<String> = log_dirs.iter().flat_map(|d| tree(d).into_keys()).map(|p| p.display().to_string()).collect();
    for (job, tasks) in [("feedlab-generate", 4), ("feedlab-merge", 1), ("feedlab-study", 4), ("feedlab-report", 1)] {
        assert_eq!(names.iter().filter(|n| n.starts_with(job)).count(), tasks, "{job}: {names:?}");
    }

    // One process: the same dataset content and the same study results.
    let whole = tmp.path().join("whole");
    let output = feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", &whole.display().to_string()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let (a, b) = (dataset_content(&whole), dataset_content(&data));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    assert!(a == b, "the dataset of 4 Slurm tasks differs from one process's");
    let one = tmp.path().join("one-process");
    let output = feedlab(&["experiment", &experiment.display().to_string(), "--out", &one.display().to_string(), "--jobs", "2"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(
        result_rows(&results.join("results.json")),
        result_rows(&one.join("results.json")),
        "the study of 4 Slurm tasks differs from one process's"
    );
}
