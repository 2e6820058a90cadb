//! In-memory form of a dataset: executions made of 20 Hz samples.

use crate::channels::{N_FEATURES, N_SIGNALS};
use serde::{Deserialize, Serialize};

/// The phase of the feeding task a sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Scooping food from the bowl.
    Scoop,
    /// Moving to the pre-feeding pose 15 cm in front of the mouth.
    Transport,
    /// Pausing at the pre-feeding pose while the mouth is observed.
    Pause,
    /// Straight-line approach to the mouth (part of the feeding window).
    Approach,
    /// Straight-line retreat from the mouth (part of the feeding window).
    Retreat,
}

impl Phase {
    /// All phases in task order.
    pub const ALL: [Phase; 5] = [Phase::Scoop, Phase::Transport, Phase::Pause, Phase::Approach, Phase::Retreat];

    /// The name stored in the `phase` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Scoop => "scoop",
            Phase::Transport => "transport",
            Phase::Pause => "pause",
            Phase::Approach => "approach",
            Phase::Retreat => "retreat",
        }
    }

    /// Parses a `phase` column value.
    pub fn parse(s: &str) -> Option<Phase> {
        Phase::ALL.into_iter().find(|p| p.as_str() == s)
    }

    /// Whether the phase belongs to the detector's feeding window.
    pub fn is_feeding(self) -> bool {
        matches!(self, Phase::Approach | Phase::Retreat)
    }
}

/// Anomaly labels of an execution (filled by the anomaly injections).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Label {
    /// Anomaly type name, `None` for a non-anomalous execution.
    pub anomaly_type: Option<String>,
    /// Onset time in seconds from the start of the execution.
    pub onset_s: Option<f64>,
    /// End time in seconds from the start of the execution.
    pub end_s: Option<f64>,
    /// The magnitude parameters drawn for the anomaly, by name (SI-unit suffixes).
    pub params: std::collections::BTreeMap<String, f64>,
}

impl Label {
    /// Whether the execution is anomalous.
    pub fn is_anomalous(&self) -> bool {
        self.anomaly_type.is_some()
    }

    /// The anomaly's size: the parameter its type is graded by (the freeze by its
    /// duration), where the label has it.
    pub fn severity(&self) -> Option<f64> {
        let key = severity_key(self.anomaly_type.as_deref()?)?;
        self.params.get(key).copied()
    }
}

/// The label parameter an anomaly type's size is measured by (the simulator's
/// `AnomalyKind::magnitude_meaning`, the freeze's duration where it has none).
pub fn severity_key(anomaly_type: &str) -> Option<&'static str> {
    Some(match anomaly_type {
        "touch_by_user" => "push_depth_m",
        "aggressive_eating" => "lunge_m",
        "utensil_collision_by_user" => "head_shift_m",
        "sound_from_user" => "voice_rms_counts",
        "face_occlusion" => "estimate_jump_m",
        "utensil_miss_by_user" => "head_withdrawal_m",
        "unreachable_location" => "extra_distance_m",
        "environmental_collision" => "obstacle_intrusion_m",
        "environmental_noise" => "peak_counts",
        "utensil_miss_by_system_fault" | "utensil_collision_by_system_fault" => "offset_scale",
        "system_freeze" => "duration_s",
        _ => return None,
    })
}

/// One 20 Hz sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Seconds since the start of the execution.
    pub time_s: f64,
    /// Task phase.
    pub phase: Phase,
    /// The 17 raw signals, in [`crate::channels::SIGNALS`] order.
    pub signals: [f64; N_SIGNALS],
    /// The 4 features, defined inside the feeding window only.
    pub features: Option<[f64; N_FEATURES]>,
}

/// Per-execution facts that are not signals: where it came from and how it went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExecutionInfo {
    /// Execution id, unique in the dataset and equal to its position.
    pub execution_id: u32,
    /// Participant id.
    pub participant_id: u32,
    /// Which set the execution belongs to (e.g. `train`, `pretrain`).
    pub set: String,
    /// Food name.
    pub food: String,
    /// Utensil name.
    pub utensil: String,
    /// Ground truth: the smallest distance from the spoon tip to the true mouth
    /// target during the feeding window, in metres.
    pub min_tip_mouth_distance_m: f64,
    /// Ground truth: the largest contact force on the utensil, in newtons.
    pub max_contact_force_n: f64,
    /// Ground truth: whether the lips touched the spoon during the feeding window.
    pub lip_contact: bool,
    /// Largest inverse-kinematics residual of the execution, in metres.
    pub max_ik_residual_m: f64,
    /// MuJoCo warnings raised while simulating the execution.
    pub mujoco_warnings: u32,
    /// Ground truth: what the simulated person and robot drew for this execution, by
    /// name (SI-unit suffixes: `lip_force_n`, `take_s`, `hold_s`, …). Empty when ideal
    /// or imported.
    pub behaviour: std::collections::BTreeMap<String, f64>,
}

/// One execution: its facts, labels and samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Execution {
    /// Facts about the execution.
    pub info: ExecutionInfo,
    /// Anomaly labels.
    pub label: Label,
    /// The samples in time order.
    pub samples: Vec<Sample>,
}

impl Execution {
    /// The samples of the feeding window (approach and retreat).
    pub fn feeding_window(&self) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(|s| s.phase.is_feeding())
    }
}
