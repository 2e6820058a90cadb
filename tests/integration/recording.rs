//! Rerun recordings written by `feedlab view` and `feedlab generate --save`, read back
//! with the pinned Rerun 0.36.3 command-line tool (`rerun rrd`), which `make setup`
//! installs into `.deps/rerun`.

use crate::common;
use crate::common::{count, feedlab, generate, rows, rrd, small_scenario, small_scenario_with_anomalies, stderr, write_scenario};

#[test]
fn view_writes_a_recording_the_pinned_viewer_reads() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let text = small_scenario_with_anomalies(2, 1, &["touch_by_user"]);
    let scenario = write_scenario(tmp.path(), "s.toml", &text);
    let data = tmp.path().join("d");
    generate(&scenario, &data, &[]);
    let dataset = feedlab_dataset::store::read(&data).expect("dataset");
    let anomalous = dataset.executions.iter().find(|e| e.label.is_anomalous()).expect("an anomalous execution");
    let id = anomalous.info.execution_id;
    let n = anomalous.samples.len();
    let window = anomalous.feeding_window().count();

    let rrd_path = tmp.path().join("e.rrd");
    let out = feedlab(&["view", &data.display().to_string(), "--execution", &id.to_string(), "--save", &rrd_path.display().to_string()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("differs"), "the re-simulation should match the stored execution: {}", stderr(&out));
    let (ok, verify) = rrd("verify", &rrd_path, tmp.path());
    assert!(ok && verify.contains("1 file verified"), "{verify}");

    let rows = rows(&rrd_path, tmp.path());
    let root = format!("/executions/{id:04}");
    for c in feedlab_dataset::channels::SIGNALS.iter().enumerate() {
        let (i, channel) = c;
        let modality = match i {
            0 => "sound",
            1..=3 => "force",
            4..=10 => "joint_torque",
            11..=13 => "spoon_position",
            _ => "mouth_position",
        };
        let entity = format!("{root}/signals/{modality}/{}", channel.name);
        assert_eq!(count(&rows, &entity, "Scalars:scalars"), n, "{entity}");
        assert_eq!(count(&rows, &entity, "SeriesLines:names"), 1, "{entity} has its series name and unit");
    }
    for f in &feedlab_dataset::channels::FEATURES {
        assert_eq!(count(&rows, &format!("{root}/features/{}", f.name), "Scalars:scalars"), window, "{}", f.name);
    }
    assert_eq!(count(&rows, &format!("{root}/labels/phase"), "StateChange"), 5, "one state per phase");
    assert_eq!(count(&rows, &format!("{root}/labels/anomaly"), "TextLog:text"), 2, "onset and end events");
    for entity in [
        "world/bodies/utensil",
        "world/bodies/head",
        "world/bodies/hand",
        "world/utensil_force",
        "world/mouth_estimate",
        "world/spoon_tip_path",
    ] {
        assert_eq!(count(&rows, &format!("{root}/{entity}"), ""), n, "{entity}");
    }
    assert!(count(&rows, &format!("{root}/world/bodies/utensil_head/utensil_bowl"), "Boxes3D") == 1, "the spoon's bowl geometry");
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .expect("list")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "no half-written recording is left");
}

#[test]
fn generate_can_record_every_execution() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(2, 2));
    let data = tmp.path().join("d");
    let rrd_path = tmp.path().join("all.rrd");
    generate(&scenario, &data, &["--save", &rrd_path.display().to_string()]);
    let rows = rows(&rrd_path, tmp.path());
    let dataset = feedlab_dataset::store::read(&data).expect("dataset");
    for (id, e) in dataset.executions.iter().enumerate() {
        let n = e.samples.len();
        let entity = format!("/executions/{id:04}/signals/force/force_z_n");
        assert_eq!(count(&rows, &entity, "Scalars:scalars"), n, "{entity}");
        assert!(count(&rows, &format!("/executions/{id:04}/world/bodies/utensil"), "Transform3D") >= n);
    }
    // A recording costs nothing when not asked for: the same dataset bytes either way.
    let plain = tmp.path().join("p");
    generate(&scenario, &plain, &[]);
    assert_eq!(common::tree(&plain), common::tree(&data));
}

#[test]
fn view_with_a_model_shows_the_detectors_score_thresholds_latent_state_and_alarm() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let text = small_scenario_with_anomalies(2, 6, &["utensil_collision_by_system_fault"]);
    let scenario = write_scenario(tmp.path(), "s.toml", &text);
    let data = tmp.path().join("d");
    generate(&scenario, &data, &[]);
    let config = tmp.path().join("c.toml");
    std::fs::write(&config, "[model]\nhidden = 8\n[training]\nmax_epochs = 5\n").expect("config");
    let model = tmp.path().join("m");
    let (d, m, c) = (data.display().to_string(), model.display().to_string(), config.display().to_string());
    let out = feedlab(&["train", "--data", &d, "--channels", "features4", "--config", &c, "--out", &m]);
    assert!(out.status.success(), "{}", stderr(&out));
    // 3 normal executions per person are too few for a model without either: the
    // checkpoint keeps the within-people c and says why.
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("not chosen across people") && said.contains("at least 4 normal sequences"), "{said}");
    let dataset = feedlab_dataset::store::read(&data).expect("dataset");
    let id = dataset.executions.iter().find(|e| e.label.is_anomalous()).expect("anomalous").info.execution_id;

    let rrd_path = tmp.path().join("e.rrd");
    let out = feedlab(&["view", &d, "--execution", &id.to_string(), "--model", &m, "--save", &rrd_path.display().to_string()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let rows = rows(&rrd_path, tmp.path());
    let root = format!("/executions/{id:04}/detector");
    // One value per step of the model's clock, over the whole feeding window.
    let detector = feedlab_detector::lstm_vae::LstmVaeDetector::load(&model, None).expect("checkpoint");
    let execution = dataset.executions.iter().find(|e| e.info.execution_id == id).expect("execution");
    let steps = detector.preprocessor.scoring_steps(&detector.channels().window(execution).expect("window"));
    for series in ["score/score", "score/threshold", "score/fixed_threshold", "latent/z_0", "latent/z_2"] {
        assert_eq!(count(&rows, &format!("{root}/{series}"), "Scalars:scalars"), steps, "{series}");
    }
    assert!(count(&rows, &format!("{root}/alarm"), "StateChange") >= 1, "the alarm state");
}
