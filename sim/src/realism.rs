//! The `[realism]` section of a scenario: how the sensors, the clock and the people
//! depart from an ideal simulation, each a named knob with a default taken from a
//! public specification or, where none exists, a stated estimate (docs/src/realism.md).
//!
//! Left out, the section means the sourced defaults. `ideal = true` turns every model
//! off and gives back the simulator's ideal sensors, exact clock, scripted person and
//! gross anomaly magnitudes, byte for byte.

use crate::traits::PeopleSpec;
use serde::Deserialize;

/// Which magnitude ranges the anomaly types are drawn from by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnomalyMagnitudes {
    /// From where a type's signature is comparable to nominal variation up to gross.
    Graded,
    /// The ideal simulator's ranges: every anomaly is gross.
    Gross,
}

/// A part of the realism that can be switched back to ideal on its own (an ablation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    /// People's traits, their own motion and their sessions: the scripted person.
    People,
    /// The planning robot: the scripted timing.
    Planning,
    /// The F/T, joint effort, camera and microphone models (and joint friction): exact values.
    Sensors,
    /// Loop jitter and action latencies: an exact clock.
    Clock,
    /// Soft tissue under the face and the hand, and the robot's own joint controller:
    /// rigid contacts and the stiff servos the inverse kinematics was tuned with.
    Contacts,
}

/// The parts switched back to ideal, from a list of [`Part`] names.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(from = "Vec<Part>")]
pub struct IdealParts {
    people: bool,
    planning: bool,
    sensors: bool,
    clock: bool,
    contacts: bool,
}

impl From<Vec<Part>> for IdealParts {
    fn from(parts: Vec<Part>) -> Self {
        let has = |p| parts.contains(&p);
        IdealParts {
            people: has(Part::People),
            planning: has(Part::Planning),
            sensors: has(Part::Sensors),
            clock: has(Part::Clock),
            contacts: has(Part::Contacts),
        }
    }
}

impl Part {
    /// Every part, in report order.
    pub const ALL: [Part; 5] = [Part::People, Part::Planning, Part::Sensors, Part::Clock, Part::Contacts];

    /// The part's name in scenario and experiment files.
    pub fn name(self) -> &'static str {
        match self {
            Part::People => "people",
            Part::Planning => "planning",
            Part::Sensors => "sensors",
            Part::Clock => "clock",
            Part::Contacts => "contacts",
        }
    }
}

impl IdealParts {
    /// Whether `part` is switched back to ideal.
    pub fn contains(&self, part: Part) -> bool {
        match part {
            Part::People => self.people,
            Part::Planning => self.planning,
            Part::Sensors => self.sensors,
            Part::Clock => self.clock,
            Part::Contacts => self.contacts,
        }
    }
}

/// The ATI Nano25 F/T sensor behind a Net F/T box.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceTorqueSpec {
    /// Resolution of Fx and Fy, N (ATI: 1/48 N with calibration SI-125-3).
    pub resolution_xy_n: f64,
    /// Resolution of Fz, N (ATI: 1/16 N).
    pub resolution_z_n: f64,
    /// White noise per axis, N (\[EST\] 1.5 counts of 1/192 N).
    pub noise_n: f64,
    /// Bias at the start of an execution, std. dev. per axis, N (\[EST\]; removed offline by taring).
    pub bias_n: f64,
    /// Drift over an execution, std. dev. of the rate per axis, N/s (\[EST\] 0.02 N per 30 s).
    pub drift_n_per_s: f64,
    /// Rate the driver publishes at, Hz (HRL feeding launch file: 10 Hz).
    pub publish_hz: f64,
}

impl Default for ForceTorqueSpec {
    fn default() -> Self {
        ForceTorqueSpec {
            resolution_xy_n: 1.0 / 48.0,
            resolution_z_n: 1.0 / 16.0,
            noise_n: 1.5 / 192.0,
            bias_n: 0.3,
            drift_n_per_s: 0.02 / 30.0,
            publish_hz: 10.0,
        }
    }
}

/// The PR2's joint effort: motor current × torque constant × reduction.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointEffortSpec {
    /// Torque at the joint per ampere, N m/A, shoulder pan to wrist roll
    /// (`actuators.conf` Kt × pr2_description reductions).
    pub torque_per_amp_nm: [f64; 7],
    /// Resolution of the current measurement, A (\[EST\]: not published).
    pub current_resolution_a: f64,
    /// White noise of the effort, N m (\[EST\] 0.05–0.2 N m).
    pub noise_nm: f64,
    /// Coulomb friction of each joint, N m (\[EST\] 0.3–1.5 N m proximal), which the
    /// current-based estimate cannot tell from load.
    pub coulomb_nm: [f64; 7],
}

impl Default for JointEffortSpec {
    fn default() -> Self {
        JointEffortSpec {
            torque_per_amp_nm: [3.81, 3.73, 1.97, 2.18, 4.87, 3.24, 3.24],
            current_resolution_a: 0.002,
            noise_nm: 0.1,
            coulomb_nm: [1.0, 1.0, 0.5, 0.5, 0.2, 0.2, 0.1],
        }
    }
}

/// The SR300 RGB-D camera and the face-landmark mouth detector behind it.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Rate of the mouth-pose loop, Hz (HRL `mouth_pose_detector.py`: 10 Hz).
    pub detector_hz: f64,
    /// Exposure-to-output latency, s (\[EST\] 60–150 ms).
    pub latency_s: f64,
    /// Poses in the per-axis median filter (HRL `mouth_pose_filter.py`: 4).
    pub median_of: usize,
    /// Landmark jitter, px (\[EST\] 1–2 px; dlib is deterministic, jitter is pixel noise).
    pub landmark_px: f64,
    /// Focal length of the colour stream, px (SR300 VGA colour, 68° horizontal FoV).
    pub focal_px: f64,
    /// Depth noise coefficient: std. dev. = k × distance², 1/m (\[EST\] 1–3 mm at 0.2–0.5 m).
    pub depth_noise_per_m: f64,
    /// Nearest depth the camera measures, m (SR300: 0.2 m).
    pub min_range_m: f64,
    /// Farthest depth, m (SR300: 1.5 m).
    pub max_range_m: f64,
    /// Half of the depth field of view, rad (SR300: 68° vertical, the narrower axis).
    pub half_fov_rad: f64,
    /// Chance a frame gives no face, nominal (\[EST\] 2–10%).
    pub dropout: f64,
    /// Chance a frame gives no face while the spoon is within `occlusion_radius_m` of the lips (\[EST\]).
    pub occluded_dropout: f64,
    /// Distance from the lips within which the spoon hides them, m (\[EST\]).
    pub occlusion_radius_m: f64,
    /// Chance a frame's landmarks lock onto something else (\[EST\]).
    pub false_detection: f64,
    /// How far a false detection lands from the mouth, m (\[EST\]: a face-sized error).
    pub false_offset_m: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            detector_hz: 10.0,
            latency_s: 0.1,
            median_of: 4,
            landmark_px: 1.5,
            focal_px: 475.0,
            depth_noise_per_m: 0.012,
            min_range_m: 0.2,
            max_range_m: 1.5,
            half_fov_rad: 0.59,
            dropout: 0.05,
            occluded_dropout: 0.3,
            occlusion_radius_m: 0.05,
            false_detection: 0.01,
            false_offset_m: 0.04,
        }
    }
}

/// The wrist microphone and the room it hears.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MicrophoneSpec {
    /// Sensitivity, dBFS at 94 dB SPL (\[EST\] −26 dBFS, a typical MEMS microphone, InvenSense AN-1112).
    pub sensitivity_dbfs: f64,
    /// Self-noise, dBA (\[EST\] 29 dBA).
    pub self_noise_dba: f64,
    /// Room tone of a session, drawn per session, dBA (WHO 1999: 35 dBA; Busch-Vishniac 2005: 50–60 dBA).
    pub room_dba: [f64; 2],
    /// Chance a session has ventilation running (\[EST\]).
    pub hvac_chance: f64,
    /// Ventilation level when running, dBA (\[EST\]).
    pub hvac_dba: [f64; 2],
    /// Distant speech bursts per second in a session, drawn per session (\[EST\]).
    pub speech_per_s: [f64; 2],
    /// Level of distant speech at the microphone, dBA (\[EST\]).
    pub speech_dba: [f64; 2],
    /// Length of a burst of distant speech, s (\[EST\]).
    pub speech_s: [f64; 2],
    /// Floor subtracted: this factor × the mean RMS of the session's first buffers
    /// (HRL `pubWristAudio.py`: 1.2).
    pub floor_factor: f64,
}

impl Default for MicrophoneSpec {
    fn default() -> Self {
        MicrophoneSpec {
            sensitivity_dbfs: -26.0,
            self_noise_dba: 29.0,
            room_dba: [35.0, 60.0],
            hvac_chance: 0.5,
            hvac_dba: [40.0, 50.0],
            speech_per_s: [0.0, 0.1],
            speech_dba: [40.0, 55.0],
            speech_s: [0.5, 3.0],
            floor_factor: 1.2,
        }
    }
}

/// Timing of the robot's loops and actions.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClockSpec {
    /// Jitter of a loop tick, std. dev., s (\[EST\] 0.2–1 ms for a `rospy.Rate` loop).
    pub jitter_s: f64,
    /// Chance a tick is late by a scheduling spike (\[EST\]).
    pub spike_chance: f64,
    /// Size of a spike, s (\[EST\] 5–20 ms).
    pub spike_s: [f64; 2],
    /// Latency from one motion's end to the next one's start (action goal, IK, planning), s (\[EST\]).
    pub action_latency_s: [f64; 2],
}

impl Default for ClockSpec {
    fn default() -> Self {
        ClockSpec { jitter_s: 0.0005, spike_chance: 0.01, spike_s: [0.005, 0.02], action_latency_s: [0.05, 0.3] }
    }
}

/// How a seated person asked not to move the upper body still moves (what every person
/// shares; what differs between people is [`PeopleSpec`]).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PersonSpec {
    /// Correlation time of head motion, s (\[EST\]: 0.1–1 Hz).
    pub head_motion_time_s: f64,
    /// Breathing rate, Hz (\[EST\] 0.2–0.3 Hz).
    pub breathing_hz: [f64; 2],
    /// Fore-aft head motion of breathing, amplitude, m (\[EST\]).
    pub breathing_m: f64,
    /// Posture corrections per second (\[EST\]).
    pub corrections_per_s: f64,
    /// Size of a posture correction, std. dev. per axis, m (\[EST\]).
    pub correction_m: f64,
    /// Chance the lips close a second time on the spoon (\[EST\]).
    pub retake_chance: f64,
    /// Still chewing the last spoonful when the next execution starts, s, drawn per take (\[EST\]).
    pub chewing_s: [f64; 2],
    /// Chewing sound at the microphone, dBA (\[EST\]).
    pub chewing_dba: f64,
    /// Spoonful size, share of the food's nominal mass, drawn per take (\[EST\]).
    pub spoonful: [f64; 2],
}

impl Default for PersonSpec {
    fn default() -> Self {
        PersonSpec {
            head_motion_time_s: 1.0,
            breathing_hz: [0.2, 0.3],
            breathing_m: 0.001,
            corrections_per_s: 0.05,
            correction_m: 0.003,
            retake_chance: 0.05,
            chewing_s: [0.0, 4.0],
            chewing_dba: 40.0,
            spoonful: [0.6, 1.4],
        }
    }
}

/// How a participant's sessions differ.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SessionSpec {
    /// Executions of one participant in one session.
    pub executions: u32,
    /// Seat (and so mouth) offset of a session, std. dev. per axis, m (\[EST\]).
    pub seat_m: f64,
    /// Where the bowl is put on the table in a session, std. dev. per horizontal axis, m
    /// (\[EST\]: placed by hand in the same spot on a table, a couple of centimetres).
    pub bowl_m: f64,
}

impl Default for SessionSpec {
    fn default() -> Self {
        SessionSpec { executions: 12, seat_m: 0.005, bowl_m: 0.02 }
    }
}

/// How the robot plans each execution from what it sees (the study's system: a 50 Hz
/// controller that moves at bounded speed to the mouth its camera estimated, holds the
/// spoon there while the person takes the food, then backs out).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanningSpec {
    /// Speed of the straight-line approach to the mouth, m/s (Park's code: 0.15 m in 3 s).
    pub approach_speed_m_per_s: f64,
    /// Speed of the retreat, m/s (Park's code: 0.15 m in 4 s).
    pub retreat_speed_m_per_s: f64,
    /// Mean speed of the transport from the bowl to the pre-feeding pose and of the move
    /// to the bowl, m/s (\[EST\]: Park's 5 s transport over this scene's 0.45 m).
    pub transport_speed_m_per_s: f64,
    /// Longest the spoon is held at the mouth waiting for the person to take the food, s
    /// (\[EST\]: the system then backs out, as a caregiver would after a few seconds).
    pub dwell_timeout_s: f64,
    /// Density of the food, kg/m³ (yogurt ≈ 1,050), from which each scoop lowers the
    /// food's surface for the next one.
    pub food_density_kg_per_m3: f64,
}

impl Default for PlanningSpec {
    fn default() -> Self {
        PlanningSpec {
            approach_speed_m_per_s: 0.05,
            retreat_speed_m_per_s: 0.0375,
            transport_speed_m_per_s: 0.09,
            dwell_timeout_s: 3.0,
            food_density_kg_per_m3: 1050.0,
        }
    }
}

/// Soft tissue where the robot can touch the person: each feature of the face (chin,
/// nose, cheeks) and the hand rests on a compliant mount whose stiffness is the contact
/// stiffness of a rigid flat indenter on an elastic half-space, k = 2 a E / (1 − ν²)
/// (Boussinesq–Sneddon), so a press of depth δ into it takes k δ.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactsSpec {
    /// Young's modulus of the facial soft tissue, Pa (Luboz, Promayon & Payan 2014, in
    /// vivo aspiration on 16 people: cheek, cheekbone, forehead and lower lip 31–42 kPa;
    /// the middle of that range).
    pub face_modulus_pa: f64,
    /// Young's modulus of the hand's soft tissue, Pa (Oprişan et al. 2016, IOP Conf. Ser.
    /// Mater. Sci. Eng. 147 012058: fingers under a steel cylinder loaded to 10 N, Hertz
    /// fit, 0.07–0.2 MPa; the middle of that range).
    pub hand_modulus_pa: f64,
    /// Poisson's ratio of soft tissue (\[EST\]: nearly incompressible, 0.45–0.5 is what
    /// tissue models use).
    pub poisson_ratio: f64,
    /// Radius of the patch a spoon's rim or handle presses with, m (\[EST\]: a 6 mm
    /// handle or a bowl's rim a few millimetres into tissue).
    pub contact_radius_m: f64,
    /// Thickness of the tissue over bone: beyond it a press meets the rigid skeleton, m
    /// (\[EST\]: facial soft tissue over the chin and cheeks is 10–15 mm thick).
    pub face_thickness_m: f64,
    /// Thickness of the hand's tissue over bone, m (\[EST\]: 5–10 mm over the knuckles
    /// and the palm's edge).
    pub hand_thickness_m: f64,
    /// Mass of tissue that moves with a press, kg (\[EST\]: a few grams to tens of grams
    /// under a 1 cm patch).
    pub tissue_mass_kg: f64,
    /// Damping ratio of the tissue's spring (\[EST\]: tissue is strongly viscoelastic;
    /// 80% hysteretic loss under large deformation, Wang & Hayward 2007).
    pub damping_ratio: f64,
}

impl Default for ContactsSpec {
    fn default() -> Self {
        ContactsSpec {
            face_modulus_pa: 36_500.0,
            hand_modulus_pa: 135_000.0,
            poisson_ratio: 0.49,
            contact_radius_m: 0.005,
            face_thickness_m: 0.012,
            hand_thickness_m: 0.008,
            tissue_mass_kg: 0.02,
            damping_ratio: 0.5,
        }
    }
}

impl ContactsSpec {
    /// Contact stiffness of tissue of Young's modulus `modulus_pa`, N/m.
    pub fn stiffness_n_per_m(&self, modulus_pa: f64) -> f64 {
        2.0 * self.contact_radius_m * modulus_pa / (1.0 - self.poisson_ratio * self.poisson_ratio)
    }

    /// Damping of a mount of stiffness `stiffness_n_per_m`, N s/m.
    pub fn damping_n_s_per_m(&self, stiffness_n_per_m: f64) -> f64 {
        2.0 * self.damping_ratio * (stiffness_n_per_m * self.tissue_mass_kg).sqrt()
    }
}

/// The `[realism]` section (every part at its sourced default; not ideal).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealismSpec {
    /// Everything ideal: exact sensors, exact clock, the scripted person.
    pub ideal: bool,
    /// Parts switched back to ideal while the others stay real (e.g. `["people"]`): what
    /// each part does to detection is measured by switching it off.
    pub ideal_parts: IdealParts,
    /// Magnitude ranges of the anomalies (default: `graded`, or `gross` when ideal).
    pub anomaly_magnitudes: Option<AnomalyMagnitudes>,
    /// F/T sensor.
    pub force_torque: ForceTorqueSpec,
    /// Joint effort.
    pub joint_effort: JointEffortSpec,
    /// Camera and mouth detector.
    pub camera: CameraSpec,
    /// Microphone and room.
    pub microphone: MicrophoneSpec,
    /// Loop timing.
    pub clock: ClockSpec,
    /// The person's own motion.
    pub person: PersonSpec,
    /// Sessions.
    pub session: SessionSpec,
    /// What differs between people, and between a person's sessions and executions.
    pub people: PeopleSpec,
    /// How the robot plans from what it sees.
    pub planning: PlanningSpec,
    /// Soft tissue where the robot touches the person.
    pub contacts: ContactsSpec,
}

impl RealismSpec {
    /// Whether `part` is modelled (not ideal, nor switched back to ideal).
    pub fn is_real(&self, part: Part) -> bool {
        !self.ideal && !self.ideal_parts.contains(part)
    }

    /// The magnitude ranges in force.
    pub fn magnitudes(&self) -> AnomalyMagnitudes {
        self.anomaly_magnitudes.unwrap_or(if self.ideal { AnomalyMagnitudes::Gross } else { AnomalyMagnitudes::Graded })
    }

    /// Checks every knob; `Err((key, problem))` names the first bad one.
    pub fn check(&self) -> Result<(), (String, String)> {
        let mut c = Checker::default();
        let f = &self.force_torque;
        c.within("force_torque.resolution_xy_n", f.resolution_xy_n, 0.0, 1.0);
        c.within("force_torque.resolution_z_n", f.resolution_z_n, 0.0, 1.0);
        c.within("force_torque.noise_n", f.noise_n, 0.0, 1.0);
        c.within("force_torque.bias_n", f.bias_n, 0.0, 10.0);
        c.within("force_torque.drift_n_per_s", f.drift_n_per_s, 0.0, 1.0);
        c.within("force_torque.publish_hz", f.publish_hz, 1.0, 7000.0);
        let j = &self.joint_effort;
        for (i, (k, mu)) in j.torque_per_amp_nm.iter().zip(j.coulomb_nm).enumerate() {
            c.within(&format!("joint_effort.torque_per_amp_nm[{i}]"), *k, 0.01, 100.0);
            c.within(&format!("joint_effort.coulomb_nm[{i}]"), mu, 0.0, 5.0);
        }
        c.within("joint_effort.current_resolution_a", j.current_resolution_a, 0.0, 0.5);
        c.within("joint_effort.noise_nm", j.noise_nm, 0.0, 5.0);
        let m = &self.camera;
        c.within("camera.detector_hz", m.detector_hz, 1.0, 60.0);
        c.within("camera.latency_s", m.latency_s, 0.0, 1.0);
        c.within("camera.median_of", m.median_of as f64, 1.0, 20.0);
        c.within("camera.landmark_px", m.landmark_px, 0.0, 20.0);
        c.within("camera.focal_px", m.focal_px, 50.0, 5000.0);
        c.within("camera.depth_noise_per_m", m.depth_noise_per_m, 0.0, 1.0);
        c.within("camera.min_range_m", m.min_range_m, 0.0, 1.0);
        c.within("camera.max_range_m", m.max_range_m, m.min_range_m, 10.0);
        c.within("camera.half_fov_rad", m.half_fov_rad, 0.05, 1.5);
        c.within("camera.dropout", m.dropout, 0.0, 1.0);
        c.within("camera.occluded_dropout", m.occluded_dropout, 0.0, 1.0);
        c.within("camera.occlusion_radius_m", m.occlusion_radius_m, 0.0, 0.5);
        c.within("camera.false_detection", m.false_detection, 0.0, 1.0);
        c.within("camera.false_offset_m", m.false_offset_m, 0.0, 0.5);
        let a = &self.microphone;
        c.within("microphone.sensitivity_dbfs", a.sensitivity_dbfs, -80.0, 0.0);
        c.within("microphone.self_noise_dba", a.self_noise_dba, 0.0, 80.0);
        c.range("microphone.room_dba", a.room_dba, 0.0, 100.0);
        c.within("microphone.hvac_chance", a.hvac_chance, 0.0, 1.0);
        c.range("microphone.hvac_dba", a.hvac_dba, 0.0, 100.0);
        c.range("microphone.speech_per_s", a.speech_per_s, 0.0, 5.0);
        c.range("microphone.speech_dba", a.speech_dba, 0.0, 100.0);
        c.range("microphone.speech_s", a.speech_s, 0.05, 30.0);
        c.within("microphone.floor_factor", a.floor_factor, 0.0, 5.0);
        self.check_rest(&mut c);
        c.first.map_or(Ok(()), Err)
    }

    /// The clock, person, session, people, planning and contacts knobs.
    fn check_rest(&self, c: &mut Checker) {
        let k = &self.clock;
        c.within("clock.jitter_s", k.jitter_s, 0.0, 0.01);
        c.within("clock.spike_chance", k.spike_chance, 0.0, 1.0);
        c.range("clock.spike_s", k.spike_s, 0.0, 0.024);
        c.range("clock.action_latency_s", k.action_latency_s, 0.0, 2.0);
        let p = &self.person;
        c.within("person.head_motion_time_s", p.head_motion_time_s, 0.05, 30.0);
        c.range("person.breathing_hz", p.breathing_hz, 0.05, 1.0);
        c.within("person.breathing_m", p.breathing_m, 0.0, 0.01);
        c.within("person.corrections_per_s", p.corrections_per_s, 0.0, 2.0);
        c.within("person.correction_m", p.correction_m, 0.0, 0.02);
        c.within("person.retake_chance", p.retake_chance, 0.0, 1.0);
        c.range("person.chewing_s", p.chewing_s, 0.0, 6.0);
        c.within("person.chewing_dba", p.chewing_dba, 0.0, 100.0);
        c.range("person.spoonful", p.spoonful, 0.0, 3.0);
        let s = &self.session;
        c.within("session.executions", f64::from(s.executions), 1.0, 1e6);
        c.within("session.seat_m", s.seat_m, 0.0, 0.03);
        c.within("session.bowl_m", s.bowl_m, 0.0, 0.05);
        for (name, t, lo, hi) in self.people.traits() {
            c.within(&format!("people.{name}.median"), t.median, lo, hi);
            c.within(&format!("people.{name}.cv"), t.cv, 0.0, 2.0);
            c.within(&format!("people.{name}.icc"), t.icc, 0.0, 1.0);
            c.within(&format!("people.{name}.session_share"), t.session_share, 0.0, 1.0);
        }
        let g = &self.planning;
        c.within("planning.approach_speed_m_per_s", g.approach_speed_m_per_s, 0.005, 0.5);
        c.within("planning.retreat_speed_m_per_s", g.retreat_speed_m_per_s, 0.005, 0.5);
        c.within("planning.transport_speed_m_per_s", g.transport_speed_m_per_s, 0.01, 1.0);
        c.within("planning.dwell_timeout_s", g.dwell_timeout_s, 0.0, 30.0);
        c.within("planning.food_density_kg_per_m3", g.food_density_kg_per_m3, 100.0, 5000.0);
        let t = &self.contacts;
        c.within("contacts.face_modulus_pa", t.face_modulus_pa, 1e3, 1e7);
        c.within("contacts.hand_modulus_pa", t.hand_modulus_pa, 1e3, 1e7);
        c.within("contacts.poisson_ratio", t.poisson_ratio, 0.0, 0.499);
        c.within("contacts.contact_radius_m", t.contact_radius_m, 0.0005, 0.05);
        c.within("contacts.face_thickness_m", t.face_thickness_m, 0.001, 0.05);
        c.within("contacts.hand_thickness_m", t.hand_thickness_m, 0.001, 0.05);
        c.within("contacts.tissue_mass_kg", t.tissue_mass_kg, 0.001, 0.5);
        c.within("contacts.damping_ratio", t.damping_ratio, 0.0, 2.0);
    }
}

/// Collects the first out-of-bounds knob.
#[derive(Default)]
struct Checker {
    first: Option<(String, String)>,
}

impl Checker {
    fn within(&mut self, key: &str, v: f64, lo: f64, hi: f64) {
        if self.first.is_none() && !(v.is_finite() && v >= lo && v <= hi) {
            self.first = Some((key.to_string(), format!("{v} is not in [{lo}, {hi}]")));
        }
    }

    fn range(&mut self, key: &str, [a, b]: [f64; 2], lo: f64, hi: f64) {
        self.within(key, a, lo, hi);
        self.within(key, b, lo, hi);
        if self.first.is_none() && a > b {
            self.first = Some((key.to_string(), format!("lower bound {a} is above upper bound {b}")));
        }
    }
}

/// Decibels (A-weighted SPL at the microphone) to 16-bit RMS counts:
/// dBFS = L − 94 + S, RMS = 10^(dBFS/20) × 0.707 of full scale (AN-1112).
pub fn dba_to_counts(level_dba: f64, sensitivity_dbfs: f64) -> f64 {
    32_768.0 * 0.707 * 10f64.powf((level_dba - 94.0 + sensitivity_dbfs) / 20.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_convert_as_the_application_note_says() {
        // A 35 dBA room ≈ 1.3 counts, a 55 dBA room ≈ 13 counts at −26 dBFS.
        assert!((dba_to_counts(35.0, -26.0) - 1.3).abs() < 0.05);
        assert!((dba_to_counts(55.0, -26.0) - 13.0).abs() < 0.2);
    }

    #[test]
    fn the_defaults_pass_their_own_checks_and_bad_knobs_are_named() {
        assert_eq!(RealismSpec::default().check(), Ok(()));
        let mut bad = RealismSpec::default();
        bad.camera.dropout = 1.5;
        assert_eq!(bad.check().map_err(|(k, _)| k), Err("camera.dropout".to_string()));
        let mut bad = RealismSpec::default();
        bad.microphone.room_dba = [60.0, 35.0];
        assert_eq!(bad.check().map_err(|(k, _)| k), Err("microphone.room_dba".to_string()));
    }
}
