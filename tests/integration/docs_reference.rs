//! One reference page per command, from the binary's own `--help`: each
//! `docs/src/commands/NAME.md` is generated from `feedlab NAME --help`, so a flag added,
//! renamed or re-described without its page fails this test.
//! `FEEDLAB_BLESS=1 cargo test --test integration docs_reference` rewrites the pages.

use crate::common::root;
use std::process::Command;

fn help(args: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_feedlab")).args(args).output().expect("feedlab runs");
    assert!(output.status.success(), "feedlab {args:?} failed");
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// The sub-commands `feedlab --help` lists, with their one-line summaries.
fn commands() -> Vec<(String, String)> {
    let top = help(&["--help"]);
    let listed = top.split("Commands:").nth(1).and_then(|t| t.split("Options:").next()).unwrap_or_default();
    listed
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            let (name, about) = l.split_once(char::is_whitespace)?;
            (name != "help").then(|| (name.to_string(), about.trim().to_string()))
        })
        .collect()
}

/// The page of command `name`.
fn page(name: &str) -> String {
    let text = help(&[name, "--help"]);
    format!(
        "# feedlab {name}\n\n```text\n{}\n```\n\nGenerated from `feedlab {name} --help`; \
         [Command reference](../commands.md) has what every command shares.\n",
        text.trim_end()
    )
}

#[test]
fn every_command_has_a_reference_page_from_its_help() {
    let dir = root().join("docs/src/commands");
    let bless = std::env::var_os("FEEDLAB_BLESS").is_some();
    let commands = commands();
    assert!(commands.len() > 10, "feedlab --help lists its sub-commands");
    let summary = std::fs::read_to_string(root().join("docs/src/SUMMARY.md")).expect("SUMMARY.md");
    let index = std::fs::read_to_string(root().join("docs/src/commands.md")).expect("commands.md");
    let mut problems = Vec::new();
    for (name, _) in &commands {
        let path = dir.join(format!("{name}.md"));
        let expected = page(name);
        if bless {
            std::fs::create_dir_all(&dir).expect("docs/src/commands");
            std::fs::write(&path, &expected).expect("writes the page");
        }
        match std::fs::read_to_string(&path) {
            Ok(found) if found == expected => {}
            Ok(_) => problems.push(format!("{} differs from `feedlab {name} --help`", path.display())),
            Err(_) => problems.push(format!("{} is missing", path.display())),
        }
        if !summary.contains(&format!("(commands/{name}.md)")) || !index.contains(&format!("(commands/{name}.md)")) {
            problems.push(format!("commands/{name}.md is not linked from SUMMARY.md and commands.md"));
        }
    }
    let pages = std::fs::read_dir(&dir).map(|d| d.filter_map(Result::ok).count()).unwrap_or(0);
    if pages != commands.len() {
        problems.push(format!("docs/src/commands/ has {pages} pages for {} commands", commands.len()));
    }
    assert!(
        problems.is_empty(),
        "{}\n(FEEDLAB_BLESS=1 cargo test --test integration docs_reference rewrites the pages)",
        problems.join("\n")
    );
}
