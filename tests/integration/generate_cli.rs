//! `feedlab generate` and `feedlab inspect` end to end: reproducible bytes, participants
//! that differ, and a dataset that reads back.

use feedlab_dataset::channels::index;
use feedlab_dataset::store;

use crate::common::{feedlab, generate, small_scenario, small_scenario_with_anomalies, stderr, steps_part0, tree, write_scenario};

#[test]
fn same_seed_gives_the_same_bytes_with_one_and_two_jobs() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(3, 6));
    let (one, two) = (tmp.path().join("one"), tmp.path().join("two"));
    generate(&scenario, &one, &["--jobs", "1"]);
    generate(&scenario, &two, &["--jobs", "2"]);
    let (a, b) = (tree(&one), tree(&two));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (file, bytes) in &a {
        assert!(bytes == &b[file], "{} differs between --jobs 1 and --jobs 2", file.display());
    }
    // And a different seed gives different data.
    let other = tmp.path().join("other");
    generate(&scenario, &other, &["--seed", "12"]);
    assert_ne!(std::fs::read(steps_part0(&one)).expect("read"), std::fs::read(steps_part0(&other)).expect("read"));
}

#[test]
fn participants_differ_in_mouth_position_and_signals() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(3, 3));
    let out = tmp.path().join("d");
    generate(&scenario, &out, &["--jobs", "2"]);
    let dataset = store::read(&out).expect("dataset reads back");
    assert_eq!(dataset.executions.len(), 3);
    let mouth = |e: &feedlab_dataset::Execution| {
        let w: Vec<_> = e.feeding_window().collect();
        (0..3).map(|i| w.iter().map(|s| s.signals[index::MOUTH + i]).sum::<f64>() / w.len() as f64).collect::<Vec<_>>()
    };
    let mouths: Vec<Vec<f64>> = dataset.executions.iter().map(mouth).collect();
    let participants: Vec<u32> = dataset.executions.iter().map(|e| e.info.participant_id).collect();
    assert_eq!(participants, vec![0, 1, 2]);
    for a in 0..3 {
        for b in a + 1..3 {
            let d: f64 = (0..3).map(|i| (mouths[a][i] - mouths[b][i]).powi(2)).sum::<f64>().sqrt();
            assert!(d > 0.005, "participants {a} and {b} sit within {d} m of each other");
            let torque_a: Vec<f64> = dataset.executions[a].feeding_window().map(|s| s.signals[index::TORQUE]).collect();
            let torque_b: Vec<f64> = dataset.executions[b].feeding_window().map(|s| s.signals[index::TORQUE]).collect();
            assert_ne!(torque_a, torque_b, "participants {a} and {b} give the same torques");
        }
    }
    let manifest = &dataset.manifest;
    assert_eq!(manifest.signals.len(), 17);
    assert_eq!(manifest.features.len(), 4);
    assert_eq!(manifest.source.mujoco_version, "3.17.0");

    let inspect = feedlab(&["inspect", &out.display().to_string()]);
    assert!(inspect.status.success(), "{}", stderr(&inspect));
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("participant   2: normal 1"), "{text}");
    assert!(text.contains("torque_j1_nm"), "{text}");
}

#[test]
fn inspect_draws_the_anomaly_picture() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let text = small_scenario_with_anomalies(2, 2, &["system_freeze", "sound_from_user"]);
    let scenario = write_scenario(tmp.path(), "s.toml", &text);
    let out = tmp.path().join("d");
    generate(&scenario, &out, &["--jobs", "2"]);
    let png = tmp.path().join("grid.png");
    let output = feedlab(&["inspect", &out.display().to_string(), "--plot", &png.display().to_string()]);
    assert!(output.status.success(), "{}", stderr(&output));
    let bytes = std::fs::read(&png).expect("picture written");
    assert_eq!(&bytes[1..4], b"PNG");
    // Two anomaly rows of four feature charts, and the row labels' strip.
    let width = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let height = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    assert_eq!((width, height), (300 + 4 * 330, 60 + 2 * 210));
    // The same picture as SVG beside it, its text as text.
    let svg = std::fs::read_to_string(png.with_extension("svg")).expect("svg written");
    for text in ["system_freeze", "sound_from_user", "feat_sound_energy", "time in the feeding window (s)", "N m"] {
        assert!(svg.contains(text), "`{text}` not in the SVG");
    }
    let dataset = store::read(&out).expect("dataset");
    let types: Vec<_> = dataset.executions.iter().filter_map(|e| e.label.anomaly_type.clone()).collect();
    assert_eq!(types.len(), 2);
    assert!(types.contains(&"system_freeze".to_string()) && types.contains(&"sound_from_user".to_string()));

    // A dataset without anomalies has nothing to draw: a clear error, no file.
    let normal = tmp.path().join("n");
    let scenario = write_scenario(tmp.path(), "n.toml", &small_scenario(1, 1));
    generate(&scenario, &normal, &[]);
    let none = tmp.path().join("none.png");
    let output = feedlab(&["inspect", &normal.display().to_string(), "--plot", &none.display().to_string()]);
    assert!(!output.status.success());
    assert!(stderr(&output).contains("no anomalous executions"), "{}", stderr(&output));
    assert!(!none.exists());
}
