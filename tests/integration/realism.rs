//! The realistic simulator end to end: `ideal = true` gives back the ideal simulator's
//! bytes, the default sensor chains show in the stored signals, a bad knob is named,
//! and the difficulty report's one-liner search never sees the participant it tests.

use crate::common::{feedlab, generate, small_scenario, small_scenario_with_anomalies, stderr, write_scenario};
use feedlab_dataset::channels::index;
use feedlab_dataset::{Execution, store};
use feedlab_detector::bootstrap::BootstrapConfig;
use feedlab_detector::difficulty::assess;
use sha2::{Digest, Sha256};

fn sha256(path: &std::path::Path) -> String {
    Sha256::digest(std::fs::read(path).expect("read")).iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of the tables the ideal simulator writes for [`twelve_types`]. First pinned on
/// 2026-12-16 before the sensor, clock and person models existed (commit 5db3f1d:
/// steps 3e99ada6…, executions 7ed8ce4b…); re-pinned the same day when the arm came to
/// be built from its URDF (issue 18), which moved stored values by float rounding only
/// (at most 4.2e-11 N m, 1.1e-11 N and 7e-14 m on the quick dataset, README).
const IDEAL_STEPS_SHA256: &str = "7da6ea7e85f156883d3c5d72bbfb45226fafb2f55a57d455c0bffb53b70d0adc";
const IDEAL_EXECUTIONS_SHA256: &str = "1a45d6f5c2071eda7abdfc2ebb76c7838e9189bf14365b35dc0c542135c3092d";

/// 3 people, 2 normal executions and one of each of the 12 anomaly types.
fn twelve_types() -> String {
    small_scenario(3, 2).replace("normal = 2", "normal = 2\nanomalous = 12")
}

#[test]
fn ideal_gives_back_the_ideal_simulators_bytes() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "ideal.toml", &(twelve_types() + "\n[realism]\nideal = true\n"));
    let out = tmp.path().join("d");
    generate(&scenario, &out, &["--jobs", "2"]);
    // 30 executions: one part, whose files are what the single tables were before parts.
    let (steps, executions) = feedlab_dataset::parts::files(0);
    assert_eq!(sha256(&out.join(steps)), IDEAL_STEPS_SHA256);
    assert_eq!(sha256(&out.join(executions)), IDEAL_EXECUTIONS_SHA256);
    // The default is not ideal.
    let real = write_scenario(tmp.path(), "real.toml", &twelve_types());
    let out = tmp.path().join("r");
    generate(&real, &out, &["--jobs", "2"]);
    assert_ne!(sha256(&out.join(feedlab_dataset::parts::files(0).0)), IDEAL_STEPS_SHA256);
}

fn window(e: &Execution) -> Vec<&feedlab_dataset::Sample> {
    e.feeding_window().collect()
}

#[test]
fn the_default_sensor_chains_show_in_the_stored_signals() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let scenario = write_scenario(tmp.path(), "s.toml", &small_scenario(3, 9));
    let out = tmp.path().join("d");
    generate(&scenario, &out, &[]);
    let dataset = store::read(&out).expect("dataset");
    let (mut changes, mut back_to_back, mut pairs, mut off_grid, mut samples, mut negative_sound) = (0, 0, 0, 0, 0, 0);
    let mut lengths = std::collections::BTreeSet::new();
    for e in &dataset.executions {
        lengths.insert(window(e).len());
        for w in e.samples.windows(3) {
            let changed = |a: &feedlab_dataset::Sample, b: &feedlab_dataset::Sample| a.signals[index::FORCE] != b.signals[index::FORCE];
            pairs += 1;
            changes += usize::from(changed(&w[0], &w[1]));
            back_to_back += usize::from(changed(&w[0], &w[1]) && changed(&w[1], &w[2]));
        }
        for s in &e.samples {
            samples += 1;
            // F/T resolution: 1/48 N on x and y, 1/16 N on z.
            let (fx, fz) = (s.signals[index::FORCE], s.signals[index::FORCE + 2]);
            assert!((fx * 48.0 - (fx * 48.0).round()).abs() < 1e-9, "force x {fx} is not a multiple of 1/48 N");
            assert!((fz * 16.0 - (fz * 16.0).round()).abs() < 1e-9, "force z {fz} is not a multiple of 1/16 N");
            off_grid += usize::from((s.time_s * 20.0 - (s.time_s * 20.0).round()).abs() > 1e-6);
            negative_sound += usize::from(s.signals[index::SOUND] < 0.0);
        }
    }
    // Published at 10 Hz into a 20 Hz log: the force changes, but (a late logger tick
    // aside) never on two samples in a row.
    assert!(changes as f64 > 0.1 * pairs as f64, "the force changed on {changes} of {pairs} samples");
    assert!((back_to_back as f64) < 0.02 * changes as f64, "{back_to_back} of {changes} changes follow another");
    // The logger's loop wakes late, on the nearest 2 ms physics step: by more than 1 ms
    // in 4.6% of ticks (half-normal jitter of 0.5 ms beyond 2 sigma) plus 1% spikes.
    let late = off_grid as f64 / samples as f64;
    assert!(late > 0.03 && late < 0.09, "{late} of samples are off the 20 Hz grid");
    // Actions start late by varying latencies: feeding windows differ in length.
    assert!(lengths.len() > 1, "every feeding window has {lengths:?} samples");
    // The audio node subtracts 1.2 x the room's floor: quiet buffers read below zero.
    assert!(negative_sound > 0, "no sound energy below zero");
}

fn pearson(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (mx, my) = (pairs.iter().map(|p| p.0).sum::<f64>() / n, pairs.iter().map(|p| p.1).sum::<f64>() / n);
    let cov: f64 = pairs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let (vx, vy): (f64, f64) = (pairs.iter().map(|p| (p.0 - mx).powi(2)).sum(), pairs.iter().map(|p| (p.1 - my).powi(2)).sum());
    cov / (vx * vy).sqrt()
}

#[test]
fn a_planning_robot_holds_the_spoon_until_its_ft_says_the_food_is_taken() {
    // The demo's realistic scenario: its foods and utensils, sensors, clock and people.
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("d");
    generate(&crate::common::root().join("scenarios/quick-realistic.toml"), &out, &["--jobs", "2"]);
    let dataset = store::read(&out).expect("dataset");
    let (mut take_and_hold, mut lengths) = (Vec::new(), Vec::new());
    let timeout_s = feedlab_sim::realism::PlanningSpec::default().dwell_timeout_s;
    for e in dataset.executions.iter().filter(|e| e.label.anomaly_type.is_none()) {
        let b = &e.info.behaviour;
        for name in ["lip_force_n", "acceptance_s", "take_s", "chewing_hz", "lean_m", "head_motion_m", "hold_s"] {
            assert!(
                b.get(name).is_some_and(|v| v.is_finite() && *v >= 0.0),
                "execution {}: behaviour {b:?} lacks {name}",
                e.info.execution_id
            );
        }
        // The approach ends where the camera's estimate put the mouth: the arm reaches
        // each planned pose, and the lips can take the food off the spoon.
        assert!(e.info.max_ik_residual_m < 1e-3, "IK residual {} m", e.info.max_ik_residual_m);
        assert!(e.info.lip_contact && e.info.min_tip_mouth_distance_m < 0.025, "{:?}", e.info);
        take_and_hold.push((b["acceptance_s"] + b["take_s"], b["hold_s"]));
        lengths.push(window(e).len());
    }
    // The robot backs out when its F/T has seen the lips press and let go, or at its
    // timeout: the hold follows the person's take (a robot ignoring its F/T, holding to
    // the timeout, has no correlation), though more loosely than the take itself, since
    // the face resting on the spoon hides some releases (docs/src/realism.md).
    let r = pearson(&take_and_hold);
    assert!(r > 0.4, "hold and take correlate by {r}: {take_and_hold:?}");
    let timed_out = take_and_hold.iter().filter(|(_, hold)| *hold >= timeout_s).count();
    assert!(timed_out * 8 <= take_and_hold.len(), "{timed_out} of {} holds timed out", take_and_hold.len());
    // So the feeding window varies with the take: by seconds, not a few samples.
    let (lo, hi) = (lengths.iter().min().expect("some"), lengths.iter().max().expect("some"));
    assert!(hi - lo >= 15, "feeding windows of {lo}–{hi} samples");

    // With planning off, the scripted timing comes back: windows within a few samples.
    let scripted = write_scenario(tmp.path(), "t.toml", &(small_scenario(2, 4) + "\n[realism]\nideal_parts = [\"planning\"]\n"));
    let out = tmp.path().join("t");
    generate(&scripted, &out, &[]);
    let scripted = store::read(&out).expect("dataset");
    for e in &scripted.executions {
        assert!(e.info.behaviour.contains_key("take_s") && !e.info.behaviour.contains_key("hold_s"), "{:?}", e.info.behaviour);
    }
    let lengths: Vec<usize> = scripted.executions.iter().map(|e| window(e).len()).collect();
    let (lo, hi) = (lengths.iter().min().expect("some"), lengths.iter().max().expect("some"));
    assert!(hi - lo <= 8, "scripted feeding windows of {lo}–{hi} samples");
}

#[test]
fn a_bad_realism_knob_is_named_and_nothing_is_written() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("d");
    let cases: [(&str, &[&str]); 5] = [
        ("[realism.camera]\ndropout = 1.5", &["realism.camera.dropout"]),
        ("[realism.camera]\ndropuot = 0.1", &["dropuot"]),
        // A part that cannot be switched back to ideal is named with the ones that can.
        ("[realism]\nideal_parts = [\"poeple\"]", &["poeple", "people"]),
        // A trait's spread out of bounds is named by its key.
        ("[realism.people.take_s]\nmedian = 0.8\ncv = 0.5\nicc = 1.5\nsession_share = 0.3", &["realism.people.take_s.icc"]),
        // Tissue cannot be more than incompressible.
        ("[realism.contacts]\npoisson_ratio = 0.5", &["realism.contacts.poisson_ratio"]),
    ];
    for (i, (section, named)) in cases.iter().enumerate() {
        let scenario = write_scenario(tmp.path(), &format!("bad{i}.toml"), &format!("{}\n{section}\n", small_scenario(2, 2)));
        let output = feedlab(&["generate", "--scenario", &scenario.display().to_string(), "--out", &out.display().to_string()]);
        assert!(!output.status.success(), "{section}");
        assert!(named.iter().all(|n| stderr(&output).contains(n)), "{section}: {}", stderr(&output));
        assert!(!out.exists(), "{section}");
    }
}

#[test]
fn the_one_liner_search_never_sees_the_participant_it_tests() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let types = ["touch_by_user", "sound_from_user", "system_freeze"];
    let scenario =
        write_scenario(tmp.path(), "s.toml", &small_scenario_with_anomalies(4, 12, &types).replace("anomalous = 3", "anomalous = 12"));
    let out = tmp.path().join("d");
    generate(&scenario, &out, &["--jobs", "2"]);
    let executions = store::read(&out).expect("dataset").executions;
    let bootstrap = BootstrapConfig { resamples: 50, ..BootstrapConfig::default() };
    let before = assess(&executions, &bootstrap);
    for held_out in 0..4u32 {
        // Shuffle the held-out participant's labels (rotate them among its executions).
        let mut shuffled = executions.clone();
        let idx: Vec<usize> = (0..shuffled.len()).filter(|&i| shuffled[i].info.participant_id == held_out).collect();
        let labels: Vec<_> = idx.iter().map(|&i| shuffled[i].label.clone()).collect();
        for (k, &i) in idx.iter().enumerate() {
            shuffled[i].label = labels[(k + 1) % labels.len()].clone();
        }
        assert_ne!(labels, idx.iter().map(|&i| shuffled[i].label.clone()).collect::<Vec<_>>(), "the shuffle changed nothing");
        let after = assess(&shuffled, &bootstrap);
        for t in types {
            let choice = |d: &feedlab_detector::difficulty::Difficulty| {
                d.one_liner_per_type[t].choices.iter().find(|c| c.participant_id == held_out).map(|c| c.cue.clone())
            };
            assert_eq!(choice(&before), choice(&after), "{t}: fold {held_out} chose by its own labels");
        }
        let pooled = |d: &feedlab_detector::difficulty::Difficulty| {
            d.one_liner_pooled.choices.iter().find(|c| c.participant_id == held_out).map(|c| c.cue.clone())
        };
        assert_eq!(pooled(&before), pooled(&after), "pooled: fold {held_out}");
    }
}

/// SHA-256 over the `content_sha256` lines (`path=digest\n`, sorted by path) of the
/// manifest each ideal scenario's dataset gets: its steps and executions, part by part.
/// Pinned from main's build of 8f23c87, before the simulator was split into parts
/// (issue 48); `scenarios/paper-ideal.toml` (98 parts: 970d2b48…) was compared by hand
/// then, being too slow for the suite.
const IDEAL_SCENARIO_DIGESTS: [(&str, &str); 2] = [
    ("quick", "80cb36ab5a2f15ac6c8f4b33f718d4bf707025597352cc8a13ee3e693b779818"),
    ("quick-fr3", "9201e54a18681e2365c3052e449038d01b3f3e9cfa2e3efafee51c134c67f3e3"),
];

#[test]
fn the_ideal_scenarios_give_the_pinned_datasets() {
    for (name, pinned) in IDEAL_SCENARIO_DIGESTS {
        let tmp = tempfile::tempdir().expect("temp dir");
        let out = tmp.path().join("d");
        generate(&crate::common::root().join(format!("scenarios/{name}.toml")), &out, &["--jobs", "2"]);
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("manifest.json")).expect("manifest")).expect("json");
        let parts = manifest["content_sha256"].as_object().expect("content_sha256");
        let mut lines: Vec<String> = parts.iter().map(|(path, digest)| format!("{path}={}\n", digest.as_str().unwrap_or(""))).collect();
        lines.sort();
        let digest: String = Sha256::digest(lines.concat().as_bytes()).iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(digest, pinned, "scenarios/{name}.toml's dataset changed");
    }
}

/// At the last sample before the retreat: the tip's and the true mouth's position along
/// the approach (world x), m, for each execution of `scenario`.
fn tip_and_mouth_at_hold_end(scenario: &str) -> Vec<(f64, f64)> {
    use feedlab_sim::execution::{Observer, SampleView};
    struct Last {
        at_hold: Option<(f64, f64)>,
        retreating: bool,
    }
    impl Observer for Last {
        fn sample(&mut self, view: &SampleView<'_, '_>) {
            let phase = view.sample.phase;
            self.retreating |= phase == feedlab_dataset::Phase::Retreat;
            if phase == feedlab_dataset::Phase::Approach && !self.retreating {
                let tip = view.data.site_xpos()[view.ids.spoon_tip];
                self.at_hold = Some((tip[0], view.true_mouth_m[0]));
            }
        }
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    let path = write_scenario(tmp.path(), "s.toml", scenario);
    let scenario = feedlab_sim::Scenario::load(&path).expect("scenario");
    let scene = feedlab_sim::Scene::for_scenario(&scenario).expect("scene");
    let population = feedlab_sim::population::Population::new(&scenario);
    (0..population.len())
        .map(|id| {
            let mut last = Last { at_hold: None, retreating: false };
            feedlab_sim::generate::simulate_one(&population, id, &scene, Some(&mut last)).expect("simulate");
            last.at_hold.expect("an approach")
        })
        .collect()
}

/// A person's executions are numbered in the order they happen (session, then take): the
/// study's adaptation reads "a person's first k" in execution order.
#[test]
fn a_persons_executions_are_numbered_in_time_order() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let text = small_scenario_with_anomalies(3, 40, &["system_freeze"]) + "\n[realism.session]\nexecutions = 4\n";
    let scenario = feedlab_sim::Scenario::load(&write_scenario(tmp.path(), "s.toml", &text)).expect("scenario");
    let specs = feedlab_sim::population::executions(&scenario);
    for person in 0..3 {
        let order: Vec<(u32, u32)> =
            specs.iter().filter(|s| s.participant.id == person).map(|s| (s.session_index, s.index_in_session)).collect();
        assert!(order.windows(2).all(|w| w[0] < w[1]), "participant {person}: {order:?}");
        assert!(order.last().is_some_and(|l| l.0 >= 2), "participant {person} has several sessions: {order:?}");
    }
}

#[test]
fn a_sessions_next_execution_starts_where_the_last_normal_one_ended() {
    use feedlab_dataset::channels::index::SPOON;
    let tmp = tempfile::tempdir().expect("temp dir");
    let text = small_scenario_with_anomalies(2, 10, &["environmental_collision", "system_freeze"]);
    let path = write_scenario(tmp.path(), "s.toml", &text);
    let scenario = feedlab_sim::Scenario::load(&path).expect("scenario");
    let scene = feedlab_sim::Scene::for_scenario(&scenario).expect("scene");
    let population = feedlab_sim::population::Population::new(&scenario);
    let executions = feedlab_sim::generate::run(&scenario, &scene, 2, &|_| {}).expect("generate");
    let spoon = |e: &Execution, at: usize| -> [f64; 3] { std::array::from_fn(|i| e.samples[at].signals[SPOON + i]) };
    let distance = |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let home = spoon(&executions[0], 0);
    let (mut carried, mut reset) = (0, 0);
    for (id, e) in executions.iter().enumerate() {
        let starts = spoon(e, 0);
        match population.previous_in_session(id).map(|p| (p, &executions[p])) {
            Some((previous, before)) if !before.label.is_anomalous() => {
                carried += 1;
                let ended = spoon(before, before.samples.len() - 1);
                // The same arm angles, seen through the same encoders: within their noise.
                assert!(
                    distance(ended, starts) < 0.002,
                    "execution {id} starts {:.4} m from where {previous} ended",
                    distance(ended, starts)
                );
                assert!(distance(starts, home) > 0.05, "execution {id} starts at home, not where {previous} left the arm");
            }
            next_after => {
                reset += usize::from(next_after.is_some());
                assert!(
                    distance(starts, home) < 0.002,
                    "execution {id} does not start at home ({next_after:?})",
                    next_after = next_after.map(|p| p.0)
                );
            }
        }
    }
    assert!(carried >= 4 && reset >= 1, "{carried} executions carried on from a normal one, {reset} followed an anomalous one");
}

#[test]
fn a_person_who_leans_3_cm_toward_the_spoon_is_reached_where_they_are() {
    let lean = |m: f64| format!("\n[realism.people.lean_m]\nmedian = {m}\ncv = 0.0\nicc = 0.5\nsession_share = 0.5\n");
    let still = tip_and_mouth_at_hold_end(&(small_scenario(3, 6) + &lean(0.0)));
    let leaning = tip_and_mouth_at_hold_end(&(small_scenario(3, 6) + &lean(0.03)));
    let median = |v: &[(f64, f64)], f: &dyn Fn(&(f64, f64)) -> f64| {
        let mut v: Vec<f64> = v.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let tip = |p: &(f64, f64)| p.0;
    let past = |p: &(f64, f64)| p.0 - p.1;
    // The mouth comes toward the robot in the approach's last second. The robot re-targets
    // on its camera and meets it there: its tip ends well short of where a still person's
    // mouth was (a robot aiming at the pause's mouth ends within a few millimetres of it,
    // the face pushed back by the spoon), and no deeper past the mouth than with a still person.
    let followed_m = median(&still, &tip) - median(&leaning, &tip);
    assert!(followed_m > 0.01, "the tip ended {followed_m:.4} m closer to the robot for a 3 cm lean");
    let deeper_m = median(&leaning, &past) - median(&still, &past);
    assert!(deeper_m.abs() < 0.01, "the tip ended {deeper_m:.4} m deeper past a leaning person's mouth");
}
