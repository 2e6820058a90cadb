//! The guide cannot rot: every relative link and image in `README.md` and `docs/`
//! resolves (files, and `#anchors` to headings), every `feedlab` command line in the
//! README and the guide (`docs/src/`) names a sub-command and flags the binary has (its
//! own `--help`), and every `cargo run --example NAME` names an example that exists. The
//! lab log (`docs/log/`) records commands as they were run on their day, so only its
//! links are checked.

use crate::common::root;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// One thing wrong in a Markdown file.
#[derive(Debug, Clone, PartialEq)]
struct Problem {
    file: String,
    line: usize,
    what: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.what)
    }
}

/// The sub-commands of the binary and each one's flags, read from its `--help`.
struct Cli {
    top: BTreeSet<String>,
    commands: BTreeMap<String, BTreeSet<String>>,
}

fn help(args: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_feedlab")).args(args).output().expect("feedlab runs");
    assert!(output.status.success(), "feedlab {args:?} failed");
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn flags_in(text: &str) -> BTreeSet<String> {
    let mut flags = BTreeSet::new();
    for (i, _) in text.match_indices("--") {
        let rest = &text[i + 2..];
        let name: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '-').collect();
        if name.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            flags.insert(format!("--{name}"));
        }
    }
    flags
}

impl Cli {
    fn read() -> Cli {
        let top_help = help(&["--help"]);
        let mut commands = BTreeMap::new();
        let listed = top_help.split("Commands:").nth(1).and_then(|t| t.split("Options:").next()).unwrap_or_default();
        for line in listed.lines() {
            let Some(name) = line.split_whitespace().next() else { continue };
            let flags = if name == "help" { BTreeSet::new() } else { flags_in(&help(&[name, "--help"])) };
            commands.insert(name.to_string(), flags);
        }
        assert!(commands.len() > 10, "feedlab --help lists its sub-commands: {top_help}");
        Cli { top: flags_in(&top_help), commands }
    }

    /// The problem with one command line's sub-command and flags, if any.
    fn check(&self, words: &[String]) -> Option<String> {
        let Some(first) = words.first() else { return Some("`feedlab` with no sub-command".into()) };
        if first.starts_with('-') {
            return words.iter().find(|w| !self.top.contains(*w)).map(|w| format!("feedlab has no flag {w}"));
        }
        if first == "help" {
            return words.get(1).filter(|w| !self.commands.contains_key(*w)).map(|w| format!("feedlab has no sub-command {w}"));
        }
        let Some(flags) = self.commands.get(first) else { return Some(format!("feedlab has no sub-command `{first}`")) };
        let flags_used = words[1..].iter().filter(|w| w.starts_with("--"));
        flags_used.into_iter().find(|w| !flags.contains(*w)).map(|w| format!("`feedlab {first}` has no flag {w}"))
    }
}

/// Lines of a Markdown file, each with its line number.
type Numbered = Vec<(usize, String)>;

/// A Markdown file's fenced code lines and its prose (text outside fences), each with the
/// line number where it starts.
fn split_fences(text: &str) -> (Numbered, Numbered) {
    let (mut code, mut prose) = (Vec::new(), Vec::new());
    let mut in_fence = false;
    let mut continued: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            let (start, mut joined) = continued.take().unwrap_or((i + 1, String::new()));
            let trimmed = line.trim_end();
            if let Some(head) = trimmed.strip_suffix('\\') {
                joined.push_str(head);
                joined.push(' ');
                continued = Some((start, joined));
            } else {
                joined.push_str(trimmed);
                code.push((start, joined));
            }
        } else {
            prose.push((i + 1, line.to_string()));
        }
    }
    (code, prose)
}

/// Inline code spans of the prose (they may wrap across lines), with their first line.
fn code_spans(prose: &[(usize, String)]) -> Vec<(usize, String)> {
    let mut spans = Vec::new();
    let mut open: Option<(usize, String)> = None;
    for (number, line) in prose {
        for (k, piece) in line.split('`').enumerate() {
            if k > 0 {
                match open.take() {
                    Some(span) => spans.push(span),
                    None => open = Some((*number, String::new())),
                }
            }
            if let Some((_, span)) = open.as_mut() {
                if k == 0 {
                    span.push(' ');
                }
                span.push_str(piece);
            }
        }
        // A paragraph break closes an unbalanced span (a stray backtick).
        if line.trim().is_empty() {
            open = None;
        }
    }
    spans
}

/// The words after each `feedlab` (or `cargo run --`) that stands where a shell command
/// starts (the line's start, after `&&`, `;`, a pipe, `$ `, `time` or `VAR=value`), up
/// to the end of that command or a comment, with usage brackets and `=values` stripped.
/// A `feedlab` elsewhere (prose in a layout block, "a feedlab dataset") is a name.
fn feedlab_invocations(line: &str) -> Vec<Vec<String>> {
    let tokens: Vec<&str> = line.split_whitespace().collect();
    let separator = |t: &str| ["&&", ";", "||", "|", "then", "do"].contains(&t);
    let mut found = Vec::new();
    let mut at_command = true;
    let mut i = 0;
    while i < tokens.len() {
        let t = tokens[i];
        if t.starts_with('#') {
            break;
        }
        if separator(t) {
            at_command = true;
            i += 1;
            continue;
        }
        if at_command && (t == "$" || t == "time" || (t.contains('=') && !t.starts_with('-') && !t.contains('/'))) {
            i += 1;
            continue;
        }
        let word = t.trim_matches(|c| c == '"' || c == '\'' || c == '(' || c == '`');
        let is_feedlab =
            word == "feedlab" || word.ends_with("/feedlab") || word == "$(FEEDLAB)" || word == "$FEEDLAB" || word == "$feedlab";
        let cargo_run = t == "cargo" && tokens.get(i + 1) == Some(&"run");
        let start = if !at_command {
            None
        } else if is_feedlab {
            Some(i + 1)
        } else if cargo_run {
            // `cargo run [cargo's flags] -- SUB ...`; `cargo run --example` is checked elsewhere.
            tokens[i..].iter().position(|t| *t == "--").map(|p| i + p + 1).filter(|_| !tokens[i..].contains(&"--example"))
        } else {
            None
        };
        at_command = false;
        let Some(start) = start else {
            i += 1;
            continue;
        };
        let mut words = Vec::new();
        let mut depth = 0i32;
        let mut j = start;
        while j < tokens.len() {
            let t = tokens[j];
            if t.starts_with('#') || (separator(t) && (t != "|" || depth == 0)) {
                break;
            }
            depth += t.matches(['[', '(']).count() as i32 - t.matches([']', ')']).count() as i32;
            let bare = t.trim_matches(|c: char| "[]()|,`\"'".contains(c));
            let bare = bare.split('=').next().unwrap_or_default();
            // Upper-case words are placeholders (DIR, FILE.toml, SUB), never flags or commands.
            let placeholder = bare.chars().next().is_some_and(|c| c.is_ascii_uppercase());
            if !bare.is_empty() && bare != "…" && bare != "..." && !placeholder {
                words.push(bare.to_string());
            }
            j += 1;
        }
        // A bare `feedlab` is the program's name.
        if !words.is_empty() {
            found.push(words);
        }
        i = j;
    }
    found
}

/// `cargo run [-p PKG] --example NAME` names an example of the workspace.
fn example_exists(root: &Path, name: &str) -> bool {
    ["", "sim/", "detector/", "dataset/"].iter().any(|krate| {
        let dir = root.join(format!("{krate}examples"));
        dir.join(format!("{name}.rs")).is_file() || dir.join(name).join("main.rs").is_file()
    })
}

fn examples_named(line: &str) -> Vec<String> {
    let tokens: Vec<&str> = line.split_whitespace().collect();
    tokens.windows(2).filter(|w| w[0] == "--example").map(|w| w[1].trim_matches(|c| c == '`' || c == '"').to_string()).collect()
}

/// GitHub's anchor for a heading: lower case, spaces to hyphens, punctuation dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

fn anchors(text: &str) -> BTreeSet<String> {
    let (_, prose) = split_fences(text);
    prose.iter().filter_map(|(_, l)| l.trim_start().strip_prefix('#')).map(|h| slug(h.trim_start_matches('#'))).collect()
}

/// Link and image targets of the prose: `](target)` and `src="target"`.
fn link_targets(prose: &[(usize, String)]) -> Vec<(usize, String)> {
    let mut targets = Vec::new();
    for (number, line) in prose {
        for (i, _) in line.match_indices("](") {
            let rest = &line[i + 2..];
            if let Some(end) = rest.find(')') {
                targets.push((*number, rest[..end].split_whitespace().next().unwrap_or_default().to_string()));
            }
        }
        for (i, _) in line.match_indices("src=\"") {
            let rest = &line[i + 5..];
            if let Some(end) = rest.find('"') {
                targets.push((*number, rest[..end].to_string()));
            }
        }
    }
    targets
}

/// Every problem of one Markdown file: `path` is where it lives (links resolve from its
/// folder), `label` how problems name it, `cli` the binary's commands when its command
/// lines are to be checked.
fn check_file(root: &Path, path: &Path, label: &str, text: &str, cli: Option<&Cli>) -> Vec<Problem> {
    let mut problems = Vec::new();
    let mut report = |line: usize, what: String| problems.push(Problem { file: label.to_string(), line, what });
    let (code, prose) = split_fences(text);
    let dir = path.parent().unwrap_or(Path::new("."));
    for (line, target) in link_targets(&prose) {
        if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (file, anchor) = target.split_once('#').map_or((target.as_str(), None), |(f, a)| (f, Some(a)));
        let resolved = if file.is_empty() { path.to_path_buf() } else { dir.join(file) };
        if !resolved.exists() {
            report(line, format!("broken link: {target} ({} does not exist)", resolved.display()));
            continue;
        }
        if let Some(anchor) = anchor.filter(|_| resolved.extension().is_some_and(|e| e == "md")) {
            let linked = if file.is_empty() { text.to_string() } else { std::fs::read_to_string(&resolved).unwrap_or_default() };
            if !anchors(&linked).contains(anchor) {
                report(line, format!("broken link: {target} (no heading #{anchor} in {})", resolved.display()));
            }
        }
    }
    let mut lines: Vec<(usize, String)> = code;
    lines.extend(code_spans(&prose));
    for (line, text) in &lines {
        for name in examples_named(text) {
            if !example_exists(root, &name) {
                report(*line, format!("`cargo run --example {name}`: no such example"));
            }
        }
        let Some(cli) = cli else { continue };
        for words in feedlab_invocations(text) {
            if let Some(what) = cli.check(&words) {
                report(*line, format!("{what} (in `{}`)", text.trim()));
            }
        }
    }
    problems
}

fn markdown_under(dir: &Path, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() && path.file_name().is_some_and(|n| n != "book") {
            markdown_under(&path, found);
        } else if path.extension().is_some_and(|e| e == "md") {
            found.push(path);
        }
    }
}

/// The README and every Markdown file of `docs/` (not mdBook's built `docs/book/`).
fn documentation(root: &Path) -> Vec<PathBuf> {
    let mut files = vec![root.join("README.md")];
    markdown_under(&root.join("docs"), &mut files);
    files.sort();
    files.dedup();
    files
}

#[test]
fn readme_and_guide_have_no_broken_links_commands_or_examples() {
    let root = root();
    let cli = Cli::read();
    let files = documentation(&root);
    assert!(files.len() > 15, "README.md and the guide's chapters are found: {files:?}");
    let mut problems = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).expect("a documentation file reads");
        let label = path.strip_prefix(&root).unwrap_or(path).display().to_string();
        let commands_checked = !label.starts_with("docs/log/");
        problems.extend(check_file(&root, path, &label, &text, commands_checked.then_some(&cli)));
    }
    let listed: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
    assert!(problems.is_empty(), "{} problems in the documentation:\n{}", problems.len(), listed.join("\n"));
}

#[test]
fn every_chapter_is_in_the_summary() {
    let src = root().join("docs/src");
    let summary = std::fs::read_to_string(src.join("SUMMARY.md")).expect("docs/src/SUMMARY.md reads");
    let mut chapters = Vec::new();
    markdown_under(&src, &mut chapters);
    for chapter in chapters {
        let name = chapter.strip_prefix(&src).expect("under src").display().to_string();
        if name == "SUMMARY.md" || name.starts_with("results/") {
            continue;
        }
        assert!(summary.contains(&format!("({name})")), "docs/src/{name} is not in SUMMARY.md");
    }
}

#[test]
fn readme_is_a_front_door() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md reads");
    let lines = readme.lines().count();
    assert!(lines <= 300, "README.md has {lines} lines; the guide (docs/) holds the rest");
    assert!(readme.contains("make demo") && readme.contains("make test"), "the README gives the two commands");
}

/// The checker itself finds what it should: a broken link, a missing anchor, an unknown
/// flag, an unknown sub-command and a missing example; a valid file passes.
#[test]
fn the_checker_finds_broken_links_flags_and_examples() {
    let root = root();
    let cli = Cli::read();
    let path = root.join("docs/src/getting-started.md");
    let check = |text: &str| check_file(&root, &path, "t.md", text, Some(&cli));

    let good = "# Title\n\nSee [the detector](detector.md), [a heading](#title) and ![a picture](pictures/anomalies.png).\n\n\
                ```sh\nfeedlab generate --scenario scenarios/quick.toml --out out/quick \\\n    --jobs 2 --force\n\
                cargo run --example task_reach\n```\n\nInline: `feedlab inspect DIR --plot FILE.png [--raw]`.\n";
    assert_eq!(check(good), Vec::new());

    let broken_link = check("See [the lost chapter](no-such-chapter.md).\n");
    assert_eq!(broken_link.len(), 1, "{broken_link:?}");
    assert!(broken_link[0].what.contains("broken link: no-such-chapter.md"), "{broken_link:?}");

    let broken_anchor = check("# Title\n\n[here](#nowhere)\n");
    assert!(broken_anchor.len() == 1 && broken_anchor[0].what.contains("no heading #nowhere"), "{broken_anchor:?}");

    let bad_flag = check("```sh\nfeedlab generate --scenario s.toml --out o \\\n  --turbo\n```\n");
    assert_eq!(bad_flag.len(), 1, "{bad_flag:?}");
    assert!(bad_flag[0].what.contains("`feedlab generate` has no flag --turbo") && bad_flag[0].line == 2, "{bad_flag:?}");

    let inline_flag = check("Run `feedlab view out/quick\n--execution 4 --colour red`.\n");
    assert!(inline_flag.len() == 1 && inline_flag[0].what.contains("has no flag --colour"), "{inline_flag:?}");

    let bad_command = check("```\ncargo run -- teleport --out x\n```\n");
    assert!(bad_command.len() == 1 && bad_command[0].what.contains("no sub-command `teleport`"), "{bad_command:?}");

    let bad_example = check("`cargo run --release --example warp_drive`\n");
    assert!(bad_example.len() == 1 && bad_example[0].what.contains("warp_drive"), "{bad_example:?}");
}
