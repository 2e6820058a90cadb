//! The feedlab simulator: a MuJoCo scene of a robot arm (from its URDF: a PR2 or a
//! Franka FR3) feeding a seated person with a spoon, a scripted feeding controller, simulated sensors, and the generator that
//! turns a scenario into a labelled 17-signal dataset.
//!
//! Data flows scenario → [`population`] → [`execution`] → [`generate`] → dataset;
//! the dataset format itself lives in `feedlab-dataset`, so nothing downstream links
//! MuJoCo.
//!
//! # Example
//!
//! Simulate every execution of a scenario on two threads (what `feedlab generate` does,
//! before it writes the parts of the dataset as they come):
//!
//! ```no_run
//! use feedlab_sim::{Scenario, Scene, generate};
//!
//! let scenario = Scenario::load("scenarios/quick.toml".as_ref())?;
//! let scene = Scene::for_scenario(&scenario)?;
//! let executions = generate::run(&scenario, &scene, 2, &|done| eprintln!("{done} simulated"))?;
//! println!("{} executions, the first with {} samples", executions.len(), executions[0].samples.len());
//! # Ok::<(), feedlab_sim::SimError>(())
//! ```

pub mod anomaly;
pub mod behaviour;
pub mod camera;
pub mod clock;
pub mod controller;
pub mod error;
pub mod execution;
pub mod generate;
pub mod ik;
pub mod microphone;
pub mod person;
pub mod population;
pub mod realism;
pub mod robot;
pub mod scenario;
pub mod scene;
pub mod sensors;
pub mod session;
mod session_starts;
pub mod traits;
pub mod trajectory;

pub use error::SimError;
pub use scenario::Scenario;
pub use scene::Scene;

/// Version of the MuJoCo library this build binds.
pub const MUJOCO_VERSION: &str = "3.17.0";
