//! The difficulty report's ablation: the study's dataset regenerated with one part of the
//! simulator's realism switched back to ideal, the nominal band and the LSTM-VAE run on
//! it, and each AUC set against the realistic dataset's with a paired interval. This is
//! measurement: it says which part of reality makes detection hard.

use super::config::Experiment;
use super::results::{Ablation, AblationDifference, MethodId, Row};
use anyhow::{Context, Result};
use feedlab_detector::difficulty::Difficulty;
use feedlab_detector::evaluation::{EvaluationConfig, Positives, paired_difference};
use feedlab_detector::method::Method;
use feedlab_sim::realism::Part;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The methods an ablation runs: the per-step band without learning, and the paper's.
pub const METHODS: [Method; 2] = [Method::NominalBand, Method::LstmVae];

/// Where the dataset with `part` ideal lives: beside the study's, `DATASET-ideal-PART`.
pub fn dataset_dir(exp: &Experiment, part: Part) -> PathBuf {
    let mut name = exp.dataset.file_name().map_or_else(Default::default, |n| n.to_os_string());
    name.push(format!("-ideal-{}", part.name()));
    exp.dataset.with_file_name(name)
}

/// The scenario's text with `part` added to `[realism] ideal_parts` (comments are not
/// kept: the text is what the regenerated dataset's manifest records).
pub fn scenario_text(original: &str, part: Part) -> Result<String> {
    let mut table: toml::Table = toml::from_str(original).context("reading the scenario to ablate")?;
    let realism = table.entry("realism").or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let realism = realism.as_table_mut().context("the scenario's `realism` is not a table")?;
    let parts = realism.entry("ideal_parts").or_insert_with(|| toml::Value::Array(Vec::new()));
    let parts = parts.as_array_mut().context("the scenario's `realism.ideal_parts` is not a list")?;
    let name = toml::Value::String(part.name().to_string());
    if !parts.contains(&name) {
        parts.push(name);
    }
    toml::to_string(&table).context("writing the ablated scenario")
}

/// The ablation entry of `part`: its `rows` against the realistic study's `real` rows.
pub fn entry(
    part: Part,
    content_sha256: &BTreeMap<String, String>,
    rows: Vec<Row>,
    real: &[Row],
    difficulty: &Difficulty,
    evaluation: &EvaluationConfig,
) -> Ablation {
    let differences = rows
        .iter()
        .filter_map(|r| {
            let base = real.iter().find(|b| b.input == r.input && b.method == r.method)?;
            let difference = paired_difference(&r.summary.statistics, &base.summary.statistics, Positives::All, &evaluation.bootstrap);
            Some(AblationDifference { input: r.input.clone(), method: r.method.clone(), difference })
        })
        .collect();
    Ablation {
        part: part.name().to_string(),
        content_sha256: content_sha256.clone(),
        rows,
        differences,
        one_liner_solved: super::difficulty_report::solved_types(difficulty).len(),
    }
}

/// The ablation's method ids, in report order.
pub fn method_ids() -> impl Iterator<Item = MethodId> {
    METHODS.into_iter().map(MethodId::Ours)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_part_joins_the_scenarios_ideal_parts_once_and_nothing_else_changes() {
        let text = "name = \"s\"\nseed = 3\n[realism]\nideal_parts = [\"clock\"]\n[realism.camera]\ndropout = 0.1\n";
        let out = scenario_text(text, Part::People).expect("ablated");
        let t: toml::Table = toml::from_str(&out).expect("valid TOML");
        let realism = t["realism"].as_table().expect("realism");
        assert_eq!(realism["ideal_parts"].as_array().expect("list").len(), 2);
        assert_eq!(realism["camera"]["dropout"].as_float(), Some(0.1));
        assert_eq!(t["seed"].as_integer(), Some(3));
        let again = scenario_text(&out, Part::People).expect("ablated");
        assert_eq!(toml::from_str::<toml::Table>(&again).expect("valid"), t);
        // A scenario without a realism section gets one.
        let out = scenario_text("name = \"s\"\n", Part::Sensors).expect("ablated");
        assert!(out.contains("ideal_parts = [\"sensors\"]"), "{out}");
    }
}
