//! Errors of the simulator.

use std::path::PathBuf;

/// What went wrong while loading a scenario or simulating.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (shown in the message, so not a `source`).
        error: std::io::Error,
    },
    /// The scenario is not valid TOML or does not match the schema.
    #[error("{path}: {message}")]
    ScenarioSyntax {
        /// The scenario file.
        path: PathBuf,
        /// The parser's message, which names the key and line.
        message: String,
    },
    /// A scenario value is out of range or inconsistent.
    #[error("{path}: `{key}`: {problem}")]
    ScenarioValue {
        /// The scenario file.
        path: PathBuf,
        /// The offending key, dotted.
        key: String,
        /// What is wrong with it.
        problem: String,
    },
    /// MuJoCo could not load the scene.
    #[error("{path}: MuJoCo could not load the scene: {message}")]
    Scene {
        /// The MJCF file.
        path: PathBuf,
        /// MuJoCo's message.
        message: String,
    },
    /// The scene lacks an element the simulator needs.
    #[error("{path}: the scene has no {kind} named `{name}`")]
    MissingElement {
        /// The MJCF file.
        path: PathBuf,
        /// Element kind (body, site, joint, ...).
        kind: &'static str,
        /// Element name.
        name: String,
    },
    /// A robot description (its TOML or its URDF) is malformed or is not a usable arm.
    #[error("{path}: {element}: {problem}")]
    Robot {
        /// The robot TOML or URDF file.
        path: PathBuf,
        /// The element: a key of the TOML, or a URDF link or joint.
        element: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A program registered an anomaly type under a name already taken.
    #[error("an anomaly type named `{name}` is already registered")]
    AnomalyNameTaken {
        /// The name.
        name: String,
    },
    /// Simulating an execution panicked (a bug): reported as that execution's error.
    #[error("execution {execution_id}: the simulator failed ({message}); please report it with the scenario and seed")]
    Panicked {
        /// The execution.
        execution_id: u32,
        /// The panic's message.
        message: String,
    },
    /// The simulation diverged.
    #[error("execution {execution_id}: the simulation diverged at t = {time_s:.3} s ({what})")]
    Diverged {
        /// The execution.
        execution_id: u32,
        /// Simulation time.
        time_s: f64,
        /// What was found.
        what: String,
    },
}
