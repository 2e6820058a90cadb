//! A nominal feeding execution does what the study's robot did.

use feedlab_dataset::channels::{N_SIGNALS, SIGNALS, index};
use feedlab_sim::{Scenario, Scene, execution, population};

use crate::common;

/// The quick scenario with `robot` feeding.
fn quick(robot: &str) -> Scenario {
    let path = common::root().join("scenarios/quick.toml");
    let text = std::fs::read_to_string(&path).expect("quick scenario");
    let text = text.replacen("\n[population]", &format!("robot = \"{robot}\"\n\n[population]"), 1);
    Scenario::parse(&path, &text).expect("quick scenario")
}

/// Simulates the `n`-th non-anomalous execution of the quick scenario.
fn simulate(n: usize) -> feedlab_dataset::Execution {
    simulate_with("pr2", n)
}

/// Simulates the `n`-th non-anomalous execution of the quick scenario with `robot`.
fn simulate_with(robot: &str, n: usize) -> feedlab_dataset::Execution {
    let scenario = quick(robot);
    let scene = Scene::for_scenario(&scenario).expect("scene");
    let specs: Vec<_> = population::executions(&scenario).into_iter().filter(|s| s.anomaly.is_none()).collect();
    let e = execution::simulate(&scene, &specs[n]).expect("simulation");
    assert!(!e.label.is_anomalous());
    e
}

#[test]
fn the_spoon_reaches_the_true_mouth_and_the_lips_take_the_food() {
    nominal_feeding_checks("pr2");
}

#[test]
fn the_fr3_feeds_as_the_pr2_does() {
    nominal_feeding_checks("fr3");
}

fn nominal_feeding_checks(robot: &str) {
    for id in [0, 1, 2, 3] {
        let e = simulate_with(robot, id);
        assert!(e.info.min_tip_mouth_distance_m < 0.02, "{robot} execution {id}: closest approach {} m", e.info.min_tip_mouth_distance_m);
        assert!(e.info.lip_contact, "{robot} execution {id}: the lips never touched the spoon");
        assert!(e.info.max_contact_force_n < 20.0, "{robot} execution {id}: contact force {} N", e.info.max_contact_force_n);
        assert_eq!(e.info.mujoco_warnings, 0, "{robot} execution {id}: MuJoCo warnings");
        assert!(e.info.max_ik_residual_m < 0.005, "{robot} execution {id}: IK residual {}", e.info.max_ik_residual_m);
    }
}

#[test]
fn signals_are_seventeen_finite_channels_at_20_hz() {
    seventeen_signals("pr2");
}

#[test]
fn the_fr3s_signals_are_seventeen_channels_with_its_own_joint_torques() {
    seventeen_signals("fr3");
    // "Joint torque" is the FR3's 7 servo torques: within its limits (87 N m for the
    // first four joints, 12 N m for the wrist), and each joint working at some point.
    let e = simulate_with("fr3", 0);
    let limits = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0];
    for (j, limit) in limits.iter().enumerate() {
        let torques: Vec<f64> = e.samples.iter().map(|s| s.signals[index::TORQUE + j]).collect();
        let largest = torques.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        assert!(largest <= *limit + 1e-9, "joint {j}: {largest} N m beyond its {limit} N m");
        let spread = torques.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - torques.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(spread > 0.01, "joint {j}: torque constant ({spread} N m of spread)");
    }
}

fn seventeen_signals(robot: &str) {
    let e = simulate_with(robot, 0);
    assert_eq!(SIGNALS.len(), N_SIGNALS);
    for pair in e.samples.windows(2) {
        assert!((pair[1].time_s - pair[0].time_s - 0.05).abs() < 1e-9, "20 Hz spacing");
    }
    assert!(e.samples.iter().all(|s| s.signals.iter().all(|v| v.is_finite())));
    let window: Vec<_> = e.feeding_window().collect();
    assert!((138..=142).contains(&window.len()), "feeding window of {} samples", window.len());
    assert!(window.iter().all(|s| s.features.is_some()), "features over the whole window");
    assert!(e.samples.iter().filter(|s| !s.phase.is_feeding()).all(|s| s.features.is_none()));
}

#[test]
fn lip_contact_shows_in_the_force_signal() {
    let e = simulate(1);
    let force = |s: &feedlab_dataset::Sample| (0..3).map(|i| s.signals[index::FORCE + i].powi(2)).sum::<f64>().sqrt();
    let pause: Vec<f64> = e.samples.iter().filter(|s| s.phase == feedlab_dataset::Phase::Pause).map(force).collect();
    let resting = pause.iter().sum::<f64>() / pause.len() as f64;
    let peak = e.feeding_window().map(force).fold(0.0, f64::max);
    // The lips press on the spoon: the F/T force departs from the spoon's resting weight.
    assert!(peak > resting + 0.3, "peak {peak} N vs resting {resting} N");
    assert!(peak < 20.0, "no contact spike above tens of newtons: {peak} N");
}

#[test]
fn a_soft_utensil_gives_under_the_lips_and_a_stiff_one_does_not() {
    let scenario = Scenario::load(&common::root().join("scenarios/quick.toml")).expect("quick scenario");
    let scene = Scene::for_scenario(&scenario).expect("scene");
    let spec = population::executions(&scenario).into_iter().find(|s| s.anomaly.is_none()).expect("normal");
    let with_stiffness = |k: f64| {
        let mut s = spec.clone();
        s.utensil.stiffness_nm_per_rad = k;
        execution::simulate(&scene, &s).expect("simulation")
    };
    let (soft, stiff) = (with_stiffness(0.6), with_stiffness(150.0));
    let deflection = |e: &feedlab_dataset::Execution| {
        // Tip height relative to its value at the start of the feeding window.
        let w: Vec<_> = e.feeding_window().collect();
        w.iter().map(|s| (s.signals[index::SPOON + 2] - w[0].signals[index::SPOON + 2]).abs()).fold(0.0, f64::max)
    };
    let gap: f64 = soft
        .feeding_window()
        .zip(stiff.feeding_window())
        .map(|(a, b)| (a.signals[index::SPOON + 2] - b.signals[index::SPOON + 2]).abs())
        .fold(0.0, f64::max);
    // The upper lip presses harder than the lower one supports: a net bending moment of a
    // few hundredths of a newton metre, which bends a silicone neck (0.6 N m/rad) by
    // about a millimetre at the tip and a metal one by nothing measurable.
    assert!(gap > 0.0005, "the soft spoon's tip should bend away from the stiff one's (gap {gap} m)");
    assert!(soft.info.lip_contact && stiff.info.lip_contact);
    assert!(deflection(&soft) > deflection(&stiff), "soft {} vs stiff {}", deflection(&soft), deflection(&stiff));
}
