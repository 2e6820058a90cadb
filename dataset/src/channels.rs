//! The channels of a feeding execution: names, units and order.

/// A named, unit-carrying column of the dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    /// Column name in the Parquet file (snake case, SI-unit suffix).
    pub name: &'static str,
    /// Unit as a short SI string.
    pub unit: &'static str,
    /// What the channel measures.
    pub description: &'static str,
}

const fn ch(name: &'static str, unit: &'static str, description: &'static str) -> Channel {
    Channel { name, unit, description }
}

/// Number of raw signals.
pub const N_SIGNALS: usize = 17;
/// Number of hand-engineered features.
pub const N_FEATURES: usize = 4;

/// The 17 raw signals at 20 Hz, in the order the detector sees them.
pub const SIGNALS: [Channel; N_SIGNALS] = [
    ch("sound_energy", "1", "RMS of the last 1,024-frame 16-bit microphone buffer, normalised by 32,768"),
    ch("force_x_n", "N", "utensil F/T sensor force, x, sensor frame"),
    ch("force_y_n", "N", "utensil F/T sensor force, y, sensor frame"),
    ch("force_z_n", "N", "utensil F/T sensor force, z, sensor frame"),
    ch("torque_j1_nm", "N m", "actuator torque, r_shoulder_pan_joint"),
    ch("torque_j2_nm", "N m", "actuator torque, r_shoulder_lift_joint"),
    ch("torque_j3_nm", "N m", "actuator torque, r_upper_arm_roll_joint"),
    ch("torque_j4_nm", "N m", "actuator torque, r_elbow_flex_joint"),
    ch("torque_j5_nm", "N m", "actuator torque, r_forearm_roll_joint"),
    ch("torque_j6_nm", "N m", "actuator torque, r_wrist_flex_joint"),
    ch("torque_j7_nm", "N m", "actuator torque, r_wrist_roll_joint"),
    ch("spoon_x_m", "m", "spoon tip position, x, torso frame"),
    ch("spoon_y_m", "m", "spoon tip position, y, torso frame"),
    ch("spoon_z_m", "m", "spoon tip position, z, torso frame"),
    ch("mouth_x_m", "m", "mouth position observed by the wrist camera, x, torso frame"),
    ch("mouth_y_m", "m", "mouth position observed by the wrist camera, y, torso frame"),
    ch("mouth_z_m", "m", "mouth position observed by the wrist camera, z, torso frame"),
];

/// The study's 4 hand-engineered features, defined over the feeding window.
pub const FEATURES: [Channel; N_FEATURES] = [
    ch("feat_sound_energy", "1", "sound energy"),
    ch("feat_joint1_torque_nm", "N m", "1st joint torque minus its mean over the window's first 4 samples"),
    ch("feat_accumulated_force_ns", "N s", "running time-integral of |force minus its first-4 mean|"),
    ch("feat_spoon_mouth_distance_m", "m", "spoon-mouth distance minus its first-4 mean"),
];

/// Index helpers into a signal vector.
pub mod index {
    /// Sound energy.
    pub const SOUND: usize = 0;
    /// First of the three force components.
    pub const FORCE: usize = 1;
    /// First of the seven joint torques.
    pub const TORQUE: usize = 4;
    /// First of the three spoon position components.
    pub const SPOON: usize = 11;
    /// First of the three mouth position components.
    pub const MOUTH: usize = 14;
}

/// Sampling rate of the recorded signals.
pub const SAMPLE_RATE_HZ: f64 = 20.0;

/// Looks a signal or feature up by column name.
pub fn find(name: &str) -> Option<Channel> {
    SIGNALS.iter().chain(FEATURES.iter()).copied().find(|c| c.name == name)
}
