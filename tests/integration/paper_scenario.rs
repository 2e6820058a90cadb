//! `scenarios/paper.toml` has the study's composition.

use feedlab_sim::anomaly::AnomalyKind;
use feedlab_sim::{Scenario, population};
use std::collections::{BTreeMap, BTreeSet};

use crate::common;

#[test]
fn the_paper_scenario_has_the_study_composition() {
    let scenario = Scenario::load(&common::root().join("scenarios/paper.toml")).expect("paper scenario");
    let specs = population::executions(&scenario);
    assert_eq!(specs.len(), 1555);
    let train: Vec<_> = specs.iter().filter(|s| s.set == "train").collect();
    let pretrain: Vec<_> = specs.iter().filter(|s| s.set == "pretrain").collect();
    assert_eq!(train.len(), 352);
    assert_eq!(pretrain.len(), 1203);
    assert_eq!(train.iter().filter(|s| s.anomaly.is_some()).count(), 160);
    assert!(pretrain.iter().all(|s| s.anomaly.is_none()), "pre-training data is non-anomalous");

    let mut per_type: BTreeMap<AnomalyKind, usize> = BTreeMap::new();
    for s in &train {
        if let Some((kind, _)) = s.anomaly {
            *per_type.entry(kind).or_default() += 1;
        }
    }
    assert_eq!(per_type.len(), 12, "all 12 types occur");
    assert!(per_type.values().all(|&n| n == 13 || n == 14), "about equally often: {per_type:?}");

    let people = |set: &[&population::ExecutionSpec]| set.iter().map(|s| s.participant.id).collect::<BTreeSet<_>>();
    assert_eq!(people(&train).len(), 8);
    assert_eq!(people(&pretrain).len(), 16);
    assert!(people(&train).is_disjoint(&people(&pretrain)));
    assert!(train.iter().all(|s| s.food.name == "yogurt" && s.utensil.name == "silicone_spoon"));
    let foods: BTreeSet<_> = pretrain.iter().map(|s| s.food.name.as_str()).collect();
    let utensils: BTreeSet<_> = pretrain.iter().map(|s| s.utensil.name.as_str()).collect();
    assert_eq!(foods.len(), 6);
    assert_eq!(utensils.len(), 5);
    // Normal and anomalous executions are mixed, not in two blocks.
    let first_anomalous = train.iter().position(|s| s.anomaly.is_some()).expect("anomalous");
    assert!(first_anomalous < 20, "anomalous executions start at position {first_anomalous}");
}

#[test]
fn participants_differ_the_way_people_do() {
    let scenario = Scenario::load(&common::root().join("scenarios/paper.toml")).expect("paper scenario");
    let people = population::participants(&scenario);
    assert_eq!(people.len(), 24);
    let spread = |f: fn(&population::Participant) -> f64| {
        let v: Vec<f64> = people.iter().map(f).collect();
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    assert!(spread(|p| p.mouth_offset_m[2]) > 0.05, "mouth heights vary");
    assert!(spread(|p| p.lip_force_n) > 1.0, "lip forces vary");
    assert!(spread(|p| p.take_duration_s) > 0.4, "speed of taking the food varies");
    assert!(spread(|p| p.tremor_rad) > 0.005, "tremor varies");
}
