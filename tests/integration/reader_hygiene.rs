//! The readers of user input (files, stdin) hold no `unwrap`, `expect`, `panic!` or
//! `[]` indexing outside their tests: each access to input-derived data is checked and
//! becomes an error that names the place. Counted in the source, so a new one fails CI
//! with its file and line; the fuzz targets (`tests/fuzz.rs`) check the same files by
//! running them.

use crate::common;

/// Every module that turns bytes a user gave into values.
const READERS: &[&str] = &[
    "dataset/src/parquet_io.rs",
    "dataset/src/store.rs",
    "dataset/src/parts.rs",
    "dataset/src/shards.rs",
    "dataset/src/manifest.rs",
    "dataset/src/series.rs",
    "dataset/src/series_store.rs",
    "dataset/src/staging.rs",
    "dataset/src/import/csv_table.rs",
    "dataset/src/import/parquet_table.rs",
    "dataset/src/import/table.rs",
    "dataset/src/import/time.rs",
    "detector/src/lstm_vae/checkpoint.rs",
    "sim/src/scenario.rs",
    "src/commands/detect.rs",
];

/// The code of a line: without its comment and with string literals emptied.
fn code(line: &str) -> String {
    let mut out = String::new();
    let mut chars = line.chars().peekable();
    let mut in_string = false;
    while let Some(c) = chars.next() {
        match (in_string, c) {
            (true, '\\') => {
                chars.next();
            }
            (true, '"') => {
                in_string = false;
                out.push('"');
            }
            (true, _) => {}
            (false, '"') => {
                in_string = true;
                out.push('"');
            }
            (false, '/') if chars.peek() == Some(&'/') => break,
            (false, c) => out.push(c),
        }
    }
    out
}

/// Whether `code` indexes or slices a value: `name[`, `)[` or `][`, but not a macro's
/// `![`, an attribute or a type such as `&[u8]` or `[f64; 3]`.
fn indexes(code: &str) -> bool {
    let bytes = code.as_bytes();
    bytes.windows(2).any(|w| w[1] == b'[' && (w[0].is_ascii_alphanumeric() || w[0] == b'_' || w[0] == b')' || w[0] == b']'))
}

fn hazards(text: &str) -> Vec<(usize, String)> {
    // Tests may unwrap: everything from the first test module on is left out.
    let product = text.split("#[cfg(test)]").next().unwrap_or("");
    product
        .lines()
        .enumerate()
        .filter_map(|(n, line)| {
            let c = code(line);
            if c.trim_start().starts_with("#[") || c.trim_start().starts_with("//") {
                return None;
            }
            let found = [".unwrap()", ".expect(", "panic!(", "unreachable!("].iter().any(|p| c.contains(p)) || indexes(&c);
            found.then(|| (n + 1, line.trim().to_string()))
        })
        .collect()
}

#[test]
fn the_readers_never_unwrap_or_index_input() {
    let mut found = Vec::new();
    for file in READERS {
        let text = std::fs::read_to_string(common::root().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        found.extend(hazards(&text).into_iter().map(|(line, code)| format!("{file}:{line}: {code}")));
    }
    assert!(found.is_empty(), "unchecked access in a reader (use get, iterators or a checked error):\n{}", found.join("\n"));
}

#[test]
fn the_count_sees_what_it_must() {
    let sample = "fn f(v: &[u8], m: [f64; 3]) -> u8 {\n    let x = v[0]; // indexing\n    let s = \"a[0] .unwrap()\";\n    vec![1].len();\n    o.unwrap()\n}\n#[cfg(test)]\nmod tests { fn t() { v[1].unwrap(); } }\n";
    let lines: Vec<usize> = hazards(sample).into_iter().map(|(n, _)| n).collect();
    assert_eq!(lines, vec![2, 5], "v[0] and .unwrap() on lines 2 and 5; not the types, the string, the macro or the test module");
}
