//! The robot's sensors as one suite, ideal or real, chosen when the execution is built:
//! each reads the world at its own instants and gives the robot its [`Observation`] and
//! the logger its signals.

use super::world::World;
use crate::camera::{Camera, CameraParams};
use crate::controller::Observation;
use crate::ik::site_rotation;
use crate::microphone::{Microphone, Sound};
use crate::sensors::{force_torque::ForceTorque, joint_effort::JointEffort, mouth_camera, mouth_camera::MouthCamera, room::Room};
use feedlab_dataset::channels::N_SIGNALS;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

/// Microphone noise floor of the ideal microphone, 16-bit counts RMS.
const MIC_FLOOR_COUNTS: f64 = 90.0;
/// 16-bit full scale, the unit of `sound_energy`.
const FULL_SCALE_COUNTS: f64 = 32_768.0;

/// A face occlusion at one instant: `Some(None)` hides the face, `Some(Some(jump))`
/// makes the detector lock onto a hand `jump` away from the mouth.
pub type Occlusion = Option<Option<Vector3<f64>>>;

/// The robot's sensors.
pub trait SensorSuite: Send {
    /// Every physics step: sensors running at their own rate read the world. Returns a
    /// fresh mouth pose if the camera delivered one.
    fn on_physics_step(&mut self, t_s: f64, world: &World<'_>, occlusion: Occlusion) -> Option<Vector3<f64>>;
    /// Every record tick: sensors sampled with the log read the world. Returns a fresh
    /// mouth pose if the camera delivered one.
    fn on_record_tick(
        &mut self,
        world: &World<'_>,
        occlusion: Occlusion,
        rng: &mut ChaCha8Rng,
        anomaly_rng: &mut ChaCha8Rng,
    ) -> Option<Vector3<f64>>;
    /// What the robot senses now.
    fn observation(&self, t_s: f64, world: &World<'_>) -> Observation;
    /// Sounds of the room around the microphone during the buffer at `t_s`.
    fn room_sounds(&mut self, t_s: f64, out: &mut Vec<Sound>);
    /// The microphone's `sound_energy` of one buffer holding `sounds`.
    fn hear(&mut self, sounds: &[Sound], rng: &mut ChaCha8Rng) -> f64;
    /// Replaces the true F/T force and motor torques in `signals` with their measurements.
    fn measure(&mut self, signals: &mut [f64; N_SIGNALS]);
}

/// Exact values: the true F/T force and motor torques, a camera with Gaussian error read
/// at every record tick, and a microphone with a fixed floor.
pub struct IdealSensors {
    camera: Camera,
    microphone: Microphone,
}

impl Default for IdealSensors {
    fn default() -> Self {
        IdealSensors { camera: Camera::new(CameraParams::default()), microphone: Microphone::new(MIC_FLOOR_COUNTS) }
    }
}

impl SensorSuite for IdealSensors {
    fn on_physics_step(&mut self, _t_s: f64, _world: &World<'_>, _occlusion: Occlusion) -> Option<Vector3<f64>> {
        None
    }

    fn on_record_tick(
        &mut self,
        world: &World<'_>,
        occlusion: Occlusion,
        rng: &mut ChaCha8Rng,
        anomaly_rng: &mut ChaCha8Rng,
    ) -> Option<Vector3<f64>> {
        let ids = &world.ids;
        let camera_m = Vector3::from(world.data.site_xpos()[ids.camera]);
        let xmat = site_rotation(&world.data.site_xmat()[ids.camera]);
        match occlusion {
            None => self.camera.observe(camera_m, xmat * Vector3::x(), world.mouth_m(), rng),
            Some(jump) => self.camera.occluded(jump, world.mouth_m(), rng, anomaly_rng),
        }
    }

    fn observation(&self, t_s: f64, world: &World<'_>) -> Observation {
        Observation { t_s, ft_n: world.ft_n(), mouth_m: self.camera.estimate() }
    }

    fn room_sounds(&mut self, _t_s: f64, _out: &mut Vec<Sound>) {}

    fn hear(&mut self, sounds: &[Sound], rng: &mut ChaCha8Rng) -> f64 {
        self.microphone.buffer_energy(sounds, rng)
    }

    fn measure(&mut self, _signals: &mut [f64; N_SIGNALS]) {}
}

/// The measurement chains of the real sensors: the F/T, the joint effort, the wrist
/// camera's detector and the room around the microphone.
pub struct RealSensors {
    /// The F/T sensor.
    pub ft: ForceTorque,
    /// The joint effort.
    pub effort: JointEffort,
    /// The mouth camera.
    pub camera: MouthCamera,
    /// The room.
    pub room: Room,
    /// The microphone (its floor is the room's).
    pub microphone: Microphone,
}

impl SensorSuite for RealSensors {
    fn on_physics_step(&mut self, t_s: f64, world: &World<'_>, occlusion: Occlusion) -> Option<Vector3<f64>> {
        let ids = &world.ids;
        // The camera's and the F/T's inputs are read only at their own instants.
        let frame = || mouth_camera::Frame {
            camera_m: Vector3::from(world.data.site_xpos()[ids.camera]),
            axis: site_rotation(&world.data.site_xmat()[ids.camera]) * Vector3::x(),
            mouth_m: world.mouth_m(),
            tip_m: world.tip_m(),
            occlusion,
        };
        let fresh = self.camera.step(t_s, frame);
        self.ft.step(t_s, || world.ft_n());
        fresh
    }

    fn on_record_tick(&mut self, _: &World<'_>, _: Occlusion, _: &mut ChaCha8Rng, _: &mut ChaCha8Rng) -> Option<Vector3<f64>> {
        None
    }

    fn observation(&self, t_s: f64, _world: &World<'_>) -> Observation {
        Observation { t_s, ft_n: self.ft.latest_n(), mouth_m: self.camera.estimate() }
    }

    fn room_sounds(&mut self, t_s: f64, out: &mut Vec<Sound>) {
        out.extend(self.room.sounds(t_s));
    }

    fn hear(&mut self, sounds: &[Sound], rng: &mut ChaCha8Rng) -> f64 {
        self.microphone.buffer_energy(sounds, rng) - self.room.floor_counts() / FULL_SCALE_COUNTS
    }

    fn measure(&mut self, signals: &mut [f64; N_SIGNALS]) {
        signals[1..4].copy_from_slice(&self.ft.latest_n());
        let motors: [f64; 7] = std::array::from_fn(|j| signals[4 + j]);
        signals[4..11].copy_from_slice(&self.effort.measure(motors));
    }
}
