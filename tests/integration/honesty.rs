//! The simulated robot decides only from what a real one senses: no file of its
//! controller (`sim/src/controller/`) names the physics, the scene, the world or the person.

use crate::common::root;

/// Names a controller may not use: MuJoCo's state and model types, the simulator's world
/// and scene, the person and their lips, the anomaly as the world knows it.
const FORBIDDEN: &[&str] = &[
    "MjData",
    "mujoco_rs",
    "World",
    "Scene",
    "SceneIds",
    "Person",
    "PersonModel",
    "Lips",
    "Behaviour",
    "WorldEdit",
    "Drawn",
    "site_xpos",
    "sensordata",
    "crate::person",
    "crate::behaviour",
    "crate::scene",
    "crate::execution",
    "crate::anomaly",
];

/// The code of a Rust file without its comments (line comments and doc comments).
fn code_of(text: &str) -> String {
    text.lines().map(|line| line.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// Where `name` occurs in `code` as a whole identifier (or path).
fn names(code: &str, name: &str) -> bool {
    code.match_indices(name).any(|(i, _)| {
        let before = code[..i].chars().next_back();
        let after = code[i + name.len()..].chars().next();
        !before.is_some_and(is_ident) && !after.is_some_and(is_ident)
    })
}

fn controller_files() -> Vec<(std::path::PathBuf, String)> {
    let dir = root().join("sim/src/controller");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("sim/src/controller")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "rs"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("read");
            (p, text)
        })
        .collect();
    files.sort();
    files
}

#[test]
fn the_controller_names_nothing_of_the_world_it_cannot_sense() {
    let files = controller_files();
    assert!(files.len() >= 5, "the controller's files: {files:?}");
    for (path, text) in &files {
        let code = code_of(text);
        for name in FORBIDDEN {
            assert!(!names(&code, name), "{} names {name}", path.display());
        }
    }
}

#[test]
fn the_check_finds_a_name_in_code_but_not_in_a_comment_or_inside_another_name() {
    assert!(names(&code_of("let l = person.lips(); let x: Lips = l;"), "Lips"));
    assert!(names(&code_of("fn f(d: &MjData<M>) {}"), "MjData"));
    assert!(!names(&code_of("// the Lips close\nlet ok = 1;"), "Lips"));
    assert!(!names(&code_of("struct PersonView;"), "Person"));
    assert!(names(&code_of("use crate::person::Lips;"), "crate::person"));
}
