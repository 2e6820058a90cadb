//! The README states today's numbers once, from their results file: its results table
//! must equal `experiments/baselines/paper_table1.json` (AUC and its interval, rounded to
//! three decimals), and it carries no dated run stories (those go to `docs/log/`).

use crate::common::root;
use serde_json::Value;

/// The README's table rows, keyed by their first cell, each with its further cells.
fn readme_rows(readme: &str) -> Vec<(String, Vec<String>)> {
    readme
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("|---"))
        .map(|l| {
            let cells: Vec<String> = l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect();
            (cells[0].clone(), cells[1..].to_vec())
        })
        .collect()
}

/// The row of `input` as the README should print it, in the README header's method order.
fn expected_cells(results: &Value, input: &str, methods: &[&str]) -> Vec<String> {
    let rows = results["rows"].as_array().expect("rows");
    methods
        .iter()
        .map(|m| {
            let row = rows.iter().find(|r| r["input"] == input && r["method"] == *m).unwrap_or_else(|| panic!("no {input} {m} row"));
            let s = &row["summary"];
            let f = |v: &Value| v.as_f64().expect("a number");
            format!("{:.3} [{:.3}, {:.3}]", f(&s["auc"]), f(&s["auc_interval"]["lo"]), f(&s["auc_interval"]["hi"]))
        })
        .collect()
}

/// Problems with the README's results table against `results` (empty if none).
fn table_problems(readme: &str, results: &Value) -> Vec<String> {
    let methods = ["random", "nominal_band", "osvm", "hmm_gp", "ae", "encdec_ad", "lstm_vae", "lstm_vae_fixed"];
    let rows = readme_rows(readme);
    let mut problems = Vec::new();
    for (input, label) in [("raw17", "17 signals, simulated"), ("features4", "4 features, simulated")] {
        match rows.iter().find(|(first, _)| first == label) {
            None => problems.push(format!("no `{label}` row in the README's results table")),
            Some((_, cells)) => {
                let expected = expected_cells(results, input, &methods);
                if cells != &expected {
                    problems.push(format!("`{label}`: the README says {cells:?}, paper_table1.json {expected:?}"));
                }
            }
        }
    }
    problems
}

/// Dates (YYYY-MM-DD) in `text`.
fn dates(text: &str) -> Vec<String> {
    let b = text.as_bytes();
    let digit = |i: usize| b.get(i).is_some_and(u8::is_ascii_digit);
    (0..b.len().saturating_sub(9))
        .filter(|&i| {
            (0..4).all(|k| digit(i + k))
                && b[i + 4] == b'-'
                && digit(i + 5)
                && digit(i + 6)
                && b[i + 7] == b'-'
                && digit(i + 8)
                && digit(i + 9)
        })
        .filter(|&i| i == 0 || !digit(i - 1))
        .map(|i| text[i..i + 10].to_string())
        .collect()
}

#[test]
fn the_readme_results_table_equals_its_results_file() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md reads");
    let results: Value =
        serde_json::from_slice(&std::fs::read(root().join("experiments/baselines/paper_table1.json")).expect("results")).expect("json");
    let problems = table_problems(&readme, &results);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    // The check itself: a changed digit, a dropped row.
    let first = expected_cells(&results, "raw17", &["lstm_vae"]).remove(0);
    let bumped = first.replacen(&first[..5], &format!("{:.3}", first[..5].parse::<f64>().expect("auc") + 0.001), 1);
    assert_eq!(table_problems(&readme.replacen(&first, &bumped, 1), &results).len(), 1, "a changed AUC goes unnoticed");
    let dropped: String = readme.lines().filter(|l| !l.starts_with("| 4 features, simulated")).map(|l| format!("{l}\n")).collect();
    assert_eq!(table_problems(&dropped, &results).len(), 1, "a dropped row goes unnoticed");
}

#[test]
fn the_readme_tells_no_dated_stories() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md reads");
    assert_eq!(dates(&readme), Vec::<String>::new(), "dated runs belong in docs/log/");
    assert_eq!(dates("run on 2026-12-25, commit 1a2b3c4; 12026-1-1"), vec!["2026-12-25".to_string()]);
}
