//! Scenario files: the population, foods, utensils and sets of executions to simulate.
//!
//! A scenario is parsed strictly (unknown keys are errors) and then checked once,
//! linfa-style, into a [`Scenario`] that the simulator trusts.

use crate::anomaly::{AnomalyKind, AnomalyOverrides, AnomalyRanges};
use crate::error::SimError;
use crate::realism::RealismSpec;
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The most executions a scenario may ask for: execution ids are `u32`, a generation
/// holds a byte per execution for its plan (100 MB here), and the dataset would be about
/// 5 TB of Parquet.
pub const MAX_EXECUTIONS: u64 = 100_000_000;

/// A closed interval `[lo, hi]` that a value is drawn from uniformly.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "[f64; 2]")]
pub struct Range {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

impl TryFrom<[f64; 2]> for Range {
    type Error = String;
    fn try_from([lo, hi]: [f64; 2]) -> Result<Self, Self::Error> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(format!("bounds must be finite, got [{lo}, {hi}]"));
        }
        if lo > hi {
            return Err(format!("lower bound {lo} is above upper bound {hi}"));
        }
        Ok(Range { lo, hi })
    }
}

/// How the simulated participants differ, as ranges their parameters are drawn from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationSpec {
    /// Number of participants to draw.
    pub participants: u32,
    /// Offset of the mouth from the scene's nominal mouth, torso x (toward the person), m.
    pub mouth_offset_x_m: Range,
    /// Offset of the mouth, torso y, m.
    pub mouth_offset_y_m: Range,
    /// Offset of the mouth (mouth height), torso z, m.
    pub mouth_offset_z_m: Range,
    /// How much a participant's seating varies between executions (std. dev. per axis), m.
    pub seating_jitter_m: Range,
    /// Resting head yaw, rad.
    pub head_yaw_rad: Range,
    /// Resting head pitch, rad.
    pub head_pitch_rad: Range,
    /// Amplitude of slow head sway, m.
    pub head_sway_m: Range,
    /// Frequency of head sway, Hz.
    pub head_sway_hz: Range,
    /// Amplitude of head tremor, rad.
    pub tremor_rad: Range,
    /// Force of each lip when taking the food, N.
    pub lip_force_n: Range,
    /// Delay from the spoon reaching the mouth to the lips closing, s.
    pub take_delay_s: Range,
    /// How long the lips stay closed on the spoon, s.
    pub take_duration_s: Range,
}

/// A food and how it behaves on the spoon.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoodSpec {
    /// Name, referenced by sets.
    pub name: String,
    /// Mass of one spoonful, kg.
    pub mass_kg: f64,
    /// Viscous resistance when scooping, N s/m.
    pub viscosity_ns_per_m: f64,
}

/// A utensil held in the gripper.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UtensilSpec {
    /// Name, referenced by sets.
    pub name: String,
    /// Length from the F/T sensor to the tip, m.
    pub length_m: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Width of the bowl (or tines), m.
    pub bowl_width_m: f64,
    /// Bending stiffness of the neck between handle and bowl, N m/rad (silicone is soft).
    #[serde(default = "rigid_nm_per_rad")]
    pub stiffness_nm_per_rad: f64,
}

fn default_robot() -> String {
    "pr2".into()
}

fn rigid_nm_per_rad() -> f64 {
    100.0
}

/// A set of executions: who, with what, how many.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetSpec {
    /// Name stored in the `set` column (e.g. `train`, `pretrain`).
    pub name: String,
    /// Participant indices (0-based) into the population.
    pub participants: Vec<u32>,
    /// Food names, cycled through.
    pub foods: Vec<String>,
    /// Utensil names, cycled through.
    pub utensils: Vec<String>,
    /// Number of non-anomalous executions.
    pub normal: u32,
    /// Number of anomalous executions.
    #[serde(default)]
    pub anomalous: u32,
    /// Anomaly types the anomalous executions cycle through (all 12 when left out).
    #[serde(default)]
    pub anomaly_types: Option<Vec<String>>,
}

impl SetSpec {
    /// Executions in the set, normal and anomalous.
    pub fn executions(&self) -> usize {
        self.normal as usize + self.anomalous as usize
    }

    /// The anomaly types of the set, in cycling order (names checked at load).
    pub fn kinds(&self) -> Vec<AnomalyKind> {
        match &self.anomaly_types {
            None => crate::anomaly::builtin(),
            Some(names) => names.iter().filter_map(|n| AnomalyKind::parse(n)).collect(),
        }
    }
}

/// The scenario file as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Scenario name.
    pub name: String,
    /// Seed of every random draw.
    pub seed: u64,
    /// MJCF scene (the world the robot feeds in), relative to the scenario file.
    pub scene: PathBuf,
    /// The robot: a name of the scene's `robots/` folder (`pr2`, `fr3`) or a robot TOML's
    /// path relative to the scenario file.
    #[serde(default = "default_robot")]
    pub robot: String,
    /// The population.
    pub population: PopulationSpec,
    /// Foods.
    pub food: Vec<FoodSpec>,
    /// Utensils.
    pub utensil: Vec<UtensilSpec>,
    /// Sets of executions.
    pub set: Vec<SetSpec>,
    /// Overrides of the anomaly types' default ranges, by type name.
    #[serde(default)]
    pub anomaly: BTreeMap<String, AnomalyOverrides>,
    /// Sensors, clock and people as measured, or ideal (left out: the sourced defaults).
    #[serde(default)]
    pub realism: RealismSpec,
}

/// A checked scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The validated content.
    pub file: ScenarioFile,
    /// The scenario file's path.
    pub path: PathBuf,
    /// The scene's resolved path.
    pub scene_path: PathBuf,
    /// The robot TOML's resolved path.
    pub robot_path: PathBuf,
    /// The scenario file's text, verbatim (recorded in the manifest).
    pub text: String,
}

impl Scenario {
    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, SimError> {
        let text = std::fs::read_to_string(path).map_err(|error| SimError::Io { path: path.to_path_buf(), error })?;
        Scenario::parse(path, &text)
    }

    /// Parses and checks scenario text; `path` names it in errors and anchors `scene`.
    pub fn parse(path: &Path, text: &str) -> Result<Scenario, SimError> {
        let file: ScenarioFile = toml::from_str(text)
            .map_err(|e| SimError::ScenarioSyntax { path: path.to_path_buf(), message: e.to_string().trim_end().to_string() })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let scene_path = base.join(&file.scene);
        let robot_path = if file.robot.ends_with(".toml") {
            base.join(&file.robot)
        } else {
            scene_path.parent().unwrap_or(Path::new(".")).join("robots").join(&file.robot).join("robot.toml")
        };
        let scenario = Scenario { file, path: path.to_path_buf(), scene_path, robot_path, text: text.to_string() };
        scenario.check()?;
        Ok(scenario)
    }

    fn error(&self, key: impl Into<String>, problem: impl Into<String>) -> SimError {
        SimError::ScenarioValue { path: self.path.clone(), key: key.into(), problem: problem.into() }
    }

    fn check(&self) -> Result<(), SimError> {
        let f = &self.file;
        if !self.scene_path.is_file() {
            return Err(self.error("scene", format!("no such file {}", self.scene_path.display())));
        }
        if !self.robot_path.is_file() {
            return Err(self.error("robot", format!("`{}`: no such robot ({} does not exist)", f.robot, self.robot_path.display())));
        }
        self.check_population()?;
        self.check_props()?;
        self.check_sets()?;
        self.check_anomalies()
    }

    /// The population's ranges.
    fn check_population(&self) -> Result<(), SimError> {
        let f = &self.file;
        let p = &f.population;
        if p.participants == 0 {
            return Err(self.error("population.participants", "must be at least 1"));
        }
        let ranges: [(&str, Range, f64, f64); 12] = [
            ("mouth_offset_x_m", p.mouth_offset_x_m, -0.15, 0.15),
            ("mouth_offset_y_m", p.mouth_offset_y_m, -0.15, 0.15),
            ("mouth_offset_z_m", p.mouth_offset_z_m, -0.15, 0.15),
            ("seating_jitter_m", p.seating_jitter_m, 0.0, 0.05),
            ("head_yaw_rad", p.head_yaw_rad, -0.6, 0.6),
            ("head_pitch_rad", p.head_pitch_rad, -0.4, 0.4),
            ("head_sway_m", p.head_sway_m, 0.0, 0.03),
            ("head_sway_hz", p.head_sway_hz, 0.0, 3.0),
            ("tremor_rad", p.tremor_rad, 0.0, 0.1),
            ("lip_force_n", p.lip_force_n, 0.0, 8.0),
            ("take_delay_s", p.take_delay_s, 0.0, 1.5),
            ("take_duration_s", p.take_duration_s, 0.1, 2.5),
        ];
        for (key, range, lo, hi) in ranges {
            if range.lo < lo || range.hi > hi {
                return Err(
                    self.error(format!("population.{key}"), format!("[{}, {}] is outside the supported [{lo}, {hi}]", range.lo, range.hi))
                );
            }
        }
        Ok(())
    }

    /// The foods and utensils.
    fn check_props(&self) -> Result<(), SimError> {
        let f = &self.file;
        let positive = |key: String, v: f64, max: f64| {
            if v.is_finite() && v > 0.0 && v <= max { Ok(()) } else { Err(self.error(key, format!("{v} is not in (0, {max}]"))) }
        };
        if f.food.is_empty() {
            return Err(self.error("food", "at least one [[food]] is needed"));
        }
        for (i, food) in f.food.iter().enumerate() {
            positive(format!("food[{i}].mass_kg"), food.mass_kg, 0.1)?;
            positive(format!("food[{i}].viscosity_ns_per_m"), food.viscosity_ns_per_m, 50.0)?;
        }
        if f.utensil.is_empty() {
            return Err(self.error("utensil", "at least one [[utensil]] is needed"));
        }
        for (i, u) in f.utensil.iter().enumerate() {
            if !(0.12..=0.25).contains(&u.length_m) {
                return Err(self.error(format!("utensil[{i}].length_m"), format!("{} is not in [0.12, 0.25]", u.length_m)));
            }
            positive(format!("utensil[{i}].mass_kg"), u.mass_kg, 0.2)?;
            positive(format!("utensil[{i}].stiffness_nm_per_rad"), u.stiffness_nm_per_rad, 1000.0)?;
            if !(0.01..=0.06).contains(&u.bowl_width_m) {
                return Err(self.error(format!("utensil[{i}].bowl_width_m"), format!("{} is not in [0.01, 0.06]", u.bowl_width_m)));
            }
        }
        unique(f.food.iter().map(|x| x.name.as_str()), |name| self.error("food.name", format!("`{name}` is defined twice")))?;
        unique(f.utensil.iter().map(|x| x.name.as_str()), |name| self.error("utensil.name", format!("`{name}` is defined twice")))?;
        Ok(())
    }

    /// The sets: sizes, participants, foods, utensils and anomaly types they name.
    fn check_sets(&self) -> Result<(), SimError> {
        let f = &self.file;
        if f.set.is_empty() {
            return Err(self.error("set", "at least one [[set]] is needed"));
        }
        let total: u64 = f.set.iter().map(|s| s.executions() as u64).sum();
        if total > MAX_EXECUTIONS {
            return Err(self.error(
                "set",
                format!("{total} executions in all: more than the {MAX_EXECUTIONS} a scenario may hold (about 5 TB of Parquet; split the study into several scenarios)"),
            ));
        }
        for (i, set) in f.set.iter().enumerate() {
            let key = |k: &str| format!("set[{i}].{k}");
            if set.executions() == 0 {
                return Err(self.error(key("normal"), "the set needs at least one execution (normal + anomalous)"));
            }
            if let Some(names) = &set.anomaly_types {
                if names.is_empty() && set.anomalous > 0 {
                    return Err(self.error(key("anomaly_types"), "must name at least one type when `anomalous` > 0"));
                }
                if let Some(bad) = names.iter().find(|n| AnomalyKind::parse(n).is_none()) {
                    return Err(self.error(key("anomaly_types"), unknown_type(bad)));
                }
            }
            if set.participants.is_empty() {
                return Err(self.error(key("participants"), "must name at least one participant"));
            }
            if let Some(&bad) = set.participants.iter().find(|&&p| p >= f.population.participants) {
                return Err(
                    self.error(key("participants"), format!("participant {bad} is not in a population of {}", f.population.participants))
                );
            }
            for (list, k, known) in [
                (&set.foods, "foods", f.food.iter().map(|x| x.name.as_str()).collect::<BTreeSet<_>>()),
                (&set.utensils, "utensils", f.utensil.iter().map(|x| x.name.as_str()).collect()),
            ] {
                if list.is_empty() {
                    return Err(self.error(key(k), "must name at least one"));
                }
                if let Some(bad) = list.iter().find(|n| !known.contains(n.as_str())) {
                    return Err(self.error(key(k), format!("`{bad}` is not defined")));
                }
            }
        }
        Ok(())
    }

    /// The realism knobs and the anomaly tables.
    fn check_anomalies(&self) -> Result<(), SimError> {
        let f = &self.file;
        if let Err((key, problem)) = f.realism.check() {
            return Err(self.error(format!("realism.{key}"), problem));
        }
        for (name, overrides) in &f.anomaly {
            let Some(kind) = AnomalyKind::parse(name) else {
                return Err(self.error(format!("anomaly.{name}"), unknown_type(name)));
            };
            let r = overrides.apply(kind, f.realism.magnitudes());
            let checks = [("onset_s", r.onset_s, 0.0, 7.0), ("duration_s", r.duration_s, 0.0, 7.0)];
            for (k, range, lo, hi) in checks {
                if range.lo < lo || range.hi > hi {
                    return Err(self.error(
                        format!("anomaly.{name}.{k}"),
                        format!("[{}, {}] is outside the supported [{lo}, {hi}]", range.lo, range.hi),
                    ));
                }
            }
            if r.magnitude.lo < 0.0 {
                return Err(self.error(format!("anomaly.{name}.magnitude"), "must not be negative"));
            }
        }
        Ok(())
    }

    /// The ranges an anomaly type is drawn from in this scenario.
    pub fn anomaly_ranges(&self, kind: AnomalyKind) -> AnomalyRanges {
        self.file.anomaly.get(kind.name()).copied().unwrap_or_default().apply(kind, self.file.realism.magnitudes())
    }

    /// Total number of executions over all sets.
    pub fn execution_count(&self) -> usize {
        self.file.set.iter().map(SetSpec::executions).sum()
    }
}

/// The refusal of an anomaly type name nobody registered, listing those registered.
fn unknown_type(name: &str) -> String {
    let known: Vec<&str> = crate::anomaly::registered().iter().map(|k| k.name()).collect();
    format!("unknown anomaly type `{name}`; the registered types are {}", known.join(", "))
}

fn unique<'a>(names: impl Iterator<Item = &'a str>, err: impl Fn(&str) -> SimError) -> Result<(), SimError> {
    let mut seen = BTreeSet::new();
    for name in names {
        if !seen.insert(name) {
            return Err(err(name));
        }
    }
    Ok(())
}
