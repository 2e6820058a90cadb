//! Each of the 12 anomaly types, injected into the same execution seed: identical
//! before its onset, and after it different in the channels the type should affect and
//! not in those it should not.

use feedlab_dataset::Execution;
use feedlab_sim::anomaly::{AnomalyKind, AnomalyRanges, Injection};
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
    check(AnomalyKind::TouchByUser, &[Torque, Spoon], &[]);
}

#[test]
fn aggressive_eating() {
    check(AnomalyKind::AggressiveEating, &[Force, Torque, Mouth], &[]);
}

#[test]
fn utensil_collision_by_user() {
    check(AnomalyKind::UtensilCollisionByUser, &[Force, Mouth], &[]);
}

#[test]
fn sound_from_user() {
    check(AnomalyKind::SoundFromUser, &[Sound], &[Force, Torque, Spoon, Mouth]);
}

#[test]
fn face_occlusion() {
    check(AnomalyKind::FaceOcclusion, &[Mouth], &[Sound, Force, Torque, Spoon]);
}

#[test]
fn utensil_miss_by_user() {
    check(AnomalyKind::UtensilMissByUser, &[Force, Mouth], &[]);
}

#[test]
fn unreachable_location() {
    let pair = pair(AnomalyKind::UnreachableLocation);
    assert!(pair.with.info.max_ik_residual_m > 0.02, "IK residual {}", pair.with.info.max_ik_residual_m);
    assert!(!pair.with.info.lip_contact, "the spoon should not reach the lips");
    check(AnomalyKind::UnreachableLocation, &[Torque, Spoon, Mouth], &[]);
}

#[test]
fn environmental_collision() {
    check(AnomalyKind::EnvironmentalCollision, &[Torque, Spoon], &[]);
}

#[test]
fn environmental_noise() {
    check(AnomalyKind::EnvironmentalNoise, &[Sound], &[Force, Torque, Spoon, Mouth]);
}

#[test]
fn utensil_miss_by_system_fault() {
    let pair = pair(AnomalyKind::UtensilMissBySystemFault);
    assert!(!pair.with.info.lip_contact, "a miss leaves the lips untouched");
    check(AnomalyKind::UtensilMissBySystemFault, &[Force, Spoon], &[]);
}

#[test]
fn utensil_collision_by_system_fault() {
    check(AnomalyKind::UtensilCollisionBySystemFault, &[Force, Spoon], &[]);
}

#[test]
fn system_freeze() {
    check(AnomalyKind::SystemFreeze, &[Torque, Spoon], &[]);
}

/// Each type's signature, as in the PR2's tests above.
const SIGNATURES: [(AnomalyKind, &[Group], &[Group]); 12] = [
    (AnomalyKind::TouchByUser, &[Torque, Spoon], &[]),
    (AnomalyKind::AggressiveEating, &[Force, Torque, Mouth], &[]),
    (AnomalyKind::UtensilCollisionByUser, &[Force, Mouth], &[]),
    (AnomalyKind::SoundFromUser, &[Sound], &[Force, Torque, Spoon, Mouth]),
    (AnomalyKind::FaceOcclusion, &[Mouth], &[Sound, Force, Torque, Spoon]),
    (AnomalyKind::UtensilMissByUser, &[Force, Mouth], &[]),
    (AnomalyKind::UnreachableLocation, &[Torque, Spoon, Mouth], &[]),
    (AnomalyKind::EnvironmentalCollision, &[Torque, Spoon], &[]),
    (AnomalyKind::EnvironmentalNoise, &[Sound], &[Force, Torque, Spoon, Mouth]),
    (AnomalyKind::UtensilMissBySystemFault, &[Force, Spoon], &[]),
    (AnomalyKind::UtensilCollisionBySystemFault, &[Force, Spoon], &[]),
    (AnomalyKind::SystemFreeze, &[Torque, Spoon], &[]),
];

#[test]
fn every_anomaly_type_leaves_its_signature_when_the_fr3_feeds() {
    for (kind, affected, unaffected) in SIGNATURES {
        check_with("fr3", kind, affected, unaffected);
    }
    let unreachable = pair_with("fr3", AnomalyKind::UnreachableLocation);
    assert!(unreachable.with.info.max_ik_residual_m > 0.02, "IK residual {}", unreachable.with.info.max_ik_residual_m);
    assert!(!unreachable.with.info.lip_contact, "the spoon should not reach the lips");
    let miss = pair_with("fr3", AnomalyKind::UtensilMissBySystemFault);
    assert!(!miss.with.info.lip_contact, "a miss leaves the lips untouched");
}

#[test]
fn injected_magnitudes_span_the_configured_range_with_subtle_draws() {
    let mut rng = population::stream_rng(3, 9);
    for kind in AnomalyKind::ALL {
        let ranges = kind.default_ranges();
        let draws: Vec<Injection> = (0..300).map(|_| Injection::draw(kind, &ranges, 10.7, 17.7, &mut rng)).collect();
        let (lo, hi) = (ranges.magnitude.lo, ranges.magnitude.hi);
        let min = draws.iter().map(|d| d.magnitude).fold(f64::INFINITY, f64::min);
        let max = draws.iter().map(|d| d.magnitude).fold(f64::NEG_INFINITY, f64::max);
        assert!(min >= lo && max <= hi, "{kind:?}: draws outside [{lo}, {hi}]");
        let width = hi - lo;
        assert!(min <= lo + 0.05 * width, "{kind:?}: no subtle draw near {lo} (smallest {min})");
        assert!(max >= hi - 0.05 * width, "{kind:?}: no strong draw near {hi} (largest {max})");
        for d in &draws {
            assert!(d.onset_s <= d.end_s && d.end_s <= 17.7, "{kind:?}: onset {} end {}", d.onset_s, d.end_s);
        }
    }
}
