//! Each of the 12 anomaly types, injected into the same execution seed: identical
//! before its onset, and after it different in the channels the type should affect and
//! not in those it should not.

use feedlab_dataset::Execution;
use feedlab_sim::anomaly::{self, AnomalyKind, AnomalyRanges, DrawContext};
use feedlab_sim::scenario::Range;
use feedlab_sim::{Scenario, Scene, execution, population};

use crate::common;

/// Channel groups of the 17 signals, with the smallest difference that counts as a
/// signature and the largest that counts as "unaffected".
#[derive(Debug, Clone, Copy, PartialEq)]
enum Group {
    Sound,
    Force,
    Torque,
    Spoon,
    Mouth,
}

impl Group {
    fn channels(self) -> std::ops::Range<usize> {
        match self {
            Group::Sound => 0..1,
            Group::Force => 1..4,
            Group::Torque => 4..11,
            Group::Spoon => 11..14,
            Group::Mouth => 14..17,
        }
    }
    /// (signature, unaffected) thresholds in the group's unit.
    fn thresholds(self) -> (f64, f64) {
        match self {
            Group::Sound => (0.005, 1e-4),
            Group::Force => (0.3, 0.02),
            Group::Torque => (0.3, 0.02),
            Group::Spoon => (0.004, 2e-4),
            Group::Mouth => (0.004, 2e-4),
        }
    }
    const ALL: [Group; 5] = [Group::Sound, Group::Force, Group::Torque, Group::Spoon, Group::Mouth];
}

/// The registered type `name`.
fn kind(name: &str) -> AnomalyKind {
    AnomalyKind::parse(name).unwrap_or_else(|| panic!("no anomaly type {name}"))
}

struct Pair {
    with: Execution,
    without: Execution,
    onset_s: f64,
}

/// Simulates a normal execution of the quick scenario with and without `kind`, its
/// magnitude drawn from the upper part of the default range so the signature is clear.
fn pair(kind: AnomalyKind) -> Pair {
    pair_with("pr2", kind)
}

/// [`pair`] with `robot` feeding.
fn pair_with(robot: &str, kind: AnomalyKind) -> Pair {
    let path = common::root().join("scenarios/quick.toml");
    let text = std::fs::read_to_string(&path).expect("quick scenario");
    let text = text.replacen("\n[population]", &format!("robot = \"{robot}\"\n\n[population]"), 1);
    let scenario = Scenario::parse(&path, &text).expect("quick scenario");
    let scene = Scene::for_scenario(&scenario).expect("scene");
    let base = population::executions(&scenario).into_iter().find(|s| s.anomaly.is_none()).expect("a normal execution");
    let d = kind.default_ranges();
    let magnitude = Range { lo: d.magnitude.lo + 0.7 * (d.magnitude.hi - d.magnitude.lo), hi: d.magnitude.hi };
    let ranges = AnomalyRanges { magnitude, ..d };
    let mut spec = base.clone();
    spec.anomaly = Some((kind, ranges));
    let with = execution::simulate(&scene, &spec).expect("with the anomaly");
    let without = execution::simulate(&scene, &base).expect("without it");
    assert_eq!(with.label.anomaly_type.as_deref(), Some(kind.name()));
    let onset_s = with.label.onset_s.expect("onset");
    Pair { with, without, onset_s }
}

fn max_diff(pair: &Pair, group: Group, after: bool) -> f64 {
    pair.with
        .samples
        .iter()
        .zip(&pair.without.samples)
        .filter(|(a, _)| (a.time_s >= pair.onset_s) == after)
        .flat_map(|(a, b)| group.channels().map(move |c| (a.signals[c] - b.signals[c]).abs()))
        .fold(0.0, f64::max)
}

fn check(kind: AnomalyKind, affected: &[Group], unaffected: &[Group]) {
    check_with("pr2", kind, affected, unaffected);
}

fn check_with(robot: &str, kind: AnomalyKind, affected: &[Group], unaffected: &[Group]) {
    let pair = pair_with(robot, kind);
    let report: Vec<String> = Group::ALL.iter().map(|g| format!("{g:?} {:.4}", max_diff(&pair, *g, true))).collect();
    for g in Group::ALL {
        assert_eq!(max_diff(&pair, g, false), 0.0, "{robot} {kind:?}: {g:?} differs before the onset at {} s", pair.onset_s);
    }
    for &g in affected {
        let (signature, _) = g.thresholds();
        assert!(max_diff(&pair, g, true) > signature, "{robot} {kind:?}: no {g:?} signature after the onset ({report:?})");
    }
    for &g in unaffected {
        let (_, quiet) = g.thresholds();
        assert!(max_diff(&pair, g, true) <= quiet, "{robot} {kind:?}: {g:?} should be unaffected ({report:?})");
    }
    assert_eq!(pair.with.samples.len(), pair.without.samples.len());
}

use Group::*;

#[test]
fn touch_by_user() {
    check(kind("touch_by_user"), &[Torque, Spoon], &[]);
}

#[test]
fn aggressive_eating() {
    check(kind("aggressive_eating"), &[Force, Torque, Mouth], &[]);
}

#[test]
fn utensil_collision_by_user() {
    check(kind("utensil_collision_by_user"), &[Force, Mouth], &[]);
}

#[test]
fn sound_from_user() {
    check(kind("sound_from_user"), &[Sound], &[Force, Torque, Spoon, Mouth]);
}

#[test]
fn face_occlusion() {
    check(kind("face_occlusion"), &[Mouth], &[Sound, Force, Torque, Spoon]);
}

#[test]
fn utensil_miss_by_user() {
    check(kind("utensil_miss_by_user"), &[Force, Mouth], &[]);
}

#[test]
fn unreachable_location() {
    let pair = pair(kind("unreachable_location"));
    assert!(pair.with.info.max_ik_residual_m > 0.02, "IK residual {}", pair.with.info.max_ik_residual_m);
    assert!(!pair.with.info.lip_contact, "the spoon should not reach the lips");
    check(kind("unreachable_location"), &[Torque, Spoon, Mouth], &[]);
}

#[test]
fn environmental_collision() {
    check(kind("environmental_collision"), &[Torque, Spoon], &[]);
}

#[test]
fn environmental_noise() {
    check(kind("environmental_noise"), &[Sound], &[Force, Torque, Spoon, Mouth]);
}

#[test]
fn utensil_miss_by_system_fault() {
    let pair = pair(kind("utensil_miss_by_system_fault"));
    assert!(!pair.with.info.lip_contact, "a miss leaves the lips untouched");
    check(kind("utensil_miss_by_system_fault"), &[Force, Spoon], &[]);
}

#[test]
fn utensil_collision_by_system_fault() {
    check(kind("utensil_collision_by_system_fault"), &[Force, Spoon], &[]);
}

#[test]
fn system_freeze() {
    check(kind("system_freeze"), &[Torque, Spoon], &[]);
}

/// Each type's signature, as in the PR2's tests above.
const SIGNATURES: [(&str, &[Group], &[Group]); 12] = [
    ("touch_by_user", &[Torque, Spoon], &[]),
    ("aggressive_eating", &[Force, Torque, Mouth], &[]),
    ("utensil_collision_by_user", &[Force, Mouth], &[]),
    ("sound_from_user", &[Sound], &[Force, Torque, Spoon, Mouth]),
    ("face_occlusion", &[Mouth], &[Sound, Force, Torque, Spoon]),
    ("utensil_miss_by_user", &[Force, Mouth], &[]),
    ("unreachable_location", &[Torque, Spoon, Mouth], &[]),
    ("environmental_collision", &[Torque, Spoon], &[]),
    ("environmental_noise", &[Sound], &[Force, Torque, Spoon, Mouth]),
    ("utensil_miss_by_system_fault", &[Force, Spoon], &[]),
    ("utensil_collision_by_system_fault", &[Force, Spoon], &[]),
    ("system_freeze", &[Torque, Spoon], &[]),
];

#[test]
fn every_anomaly_type_leaves_its_signature_when_the_fr3_feeds() {
    for (name, affected, unaffected) in SIGNATURES {
        check_with("fr3", kind(name), affected, unaffected);
    }
    let unreachable = pair_with("fr3", kind("unreachable_location"));
    assert!(unreachable.with.info.max_ik_residual_m > 0.02, "IK residual {}", unreachable.with.info.max_ik_residual_m);
    assert!(!unreachable.with.info.lip_contact, "the spoon should not reach the lips");
    let miss = pair_with("fr3", kind("utensil_miss_by_system_fault"));
    assert!(!miss.with.info.lip_contact, "a miss leaves the lips untouched");
}

#[test]
fn injected_magnitudes_span_the_configured_range_with_subtle_draws() {
    let mut rng = population::stream_rng(3, 9);
    let at = DrawContext { feeding_start_s: 10.7, end_of_run_s: 17.7 };
    for kind in anomaly::builtin() {
        let ranges = kind.default_ranges();
        let draws: Vec<_> = (0..300).map(|_| kind.draw(&ranges, &at, &mut rng)).collect();
        let (lo, hi) = (ranges.magnitude.lo, ranges.magnitude.hi);
        let min = draws.iter().map(|d| d.magnitude).fold(f64::INFINITY, f64::min);
        let max = draws.iter().map(|d| d.magnitude).fold(f64::NEG_INFINITY, f64::max);
        assert!(min >= lo && max <= hi, "{kind:?}: draws outside [{lo}, {hi}]");
        let width = hi - lo;
        assert!(min <= lo + 0.05 * width, "{kind:?}: no subtle draw near {lo} (smallest {min})");
        assert!(max >= hi - 0.05 * width, "{kind:?}: no strong draw near {hi} (largest {max})");
        for d in &draws {
            let w = d.window;
            assert!(w.onset_s <= w.end_s && w.end_s <= 17.7, "{kind:?}: onset {} end {}", w.onset_s, w.end_s);
        }
    }
}

/// A type the tests register: a push on the spoon's head along the world's z.
struct TestPush;

struct Push {
    force_n: f64,
}

impl anomaly::AnomalyType for TestPush {
    fn name(&self) -> &'static str {
        "test_push"
    }
    fn magnitude_meaning(&self) -> &'static str {
        "force_n"
    }
    fn gross_ranges(&self) -> AnomalyRanges {
        AnomalyRanges::of([1.0, 1.0], [1.0, 1.0], [0.5, 0.5])
    }
    fn graded_magnitude_lo(&self) -> f64 {
        0.5
    }
    fn draw(&self, magnitude: f64, _: &DrawContext, _: &mut rand_chacha::ChaCha8Rng) -> Box<dyn anomaly::Anomaly> {
        Box::new(Push { force_n: magnitude })
    }
}

impl anomaly::Anomaly for Push {
    fn forces(&mut self, now: anomaly::Moment, world: &mut anomaly::WorldEdit<'_, '_>) {
        if now.active() {
            world.data.xfrc_applied_mut()[world.ids.utensil_head_body][2] += self.force_n;
        }
    }
}

static TEST_PUSH: TestPush = TestPush;

#[test]
fn a_registered_type_is_named_by_a_scenario_and_acts_only_after_its_onset() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let text = common::small_scenario_with_anomalies(1, 1, &["test_push"])
        .replace("SCENE", &common::root().join("assets/feeding_scene.xml").display().to_string());
    let path = tmp.path().join("s.toml");
    std::fs::write(&path, &text).expect("write");
    // Before it is registered, the scenario is refused with the registered types listed.
    let err = Scenario::load(&path).expect_err("an unknown type").to_string();
    assert!(err.contains("unknown anomaly type `test_push`") && err.contains("touch_by_user") && err.contains("system_freeze"), "{err}");
    let registered = anomaly::register(&TEST_PUSH).expect("register");
    assert!(anomaly::register(&TEST_PUSH).is_err(), "a name is registered once");
    assert!(anomaly::builtin().iter().all(|k| *k != registered), "the 12 stay the default cycle");
    let scenario = Scenario::load(&path).expect("now it loads");
    let scene = Scene::for_scenario(&scenario).expect("scene");
    let specs = population::executions(&scenario);
    let with = specs.iter().find(|s| s.anomaly.is_some()).expect("the anomalous execution");
    let mut without = with.clone();
    without.anomaly = None;
    let (a, b) = (execution::simulate(&scene, with).expect("with"), execution::simulate(&scene, &without).expect("without"));
    assert_eq!(a.label.anomaly_type.as_deref(), Some("test_push"));
    assert_eq!(a.label.params.get("force_n"), Some(&0.5));
    let onset = a.label.onset_s.expect("onset");
    let differs =
        |after: bool| a.samples.iter().zip(&b.samples).filter(|(x, _)| (x.time_s >= onset) == after).any(|(x, y)| x.signals != y.signals);
    assert!(!differs(false), "the push changed the run before its onset");
    assert!(differs(true), "the push left no trace");
}
