//! The simulated world of one execution: the MuJoCo state, the food on the spoon, the
//! contacts the spoon makes and the sounds the scene makes. Only the world side of an
//! execution (person, anomalies, sensors, recorder) reads it; the robot never does.

use crate::microphone::Sound;
use crate::person::Lips;
use crate::scene::SceneIds;
use feedlab_dataset::channels::N_SIGNALS;
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use nalgebra::Vector3;

/// The food on and around the spoon.
#[derive(Debug)]
pub struct Food {
    /// Centre of the food in the bowl, world, m.
    pub centre_m: Vector3<f64>,
    /// Radius of the food, m.
    pub radius_m: f64,
    /// Half the food's depth, m.
    pub half_height_m: f64,
    /// Mass of a spoonful, kg.
    pub mass_kg: f64,
    /// Viscous resistance to the spoon, N s/m.
    pub viscosity: f64,
    was_in: bool,
    loaded_kg: f64,
}

impl Food {
    /// Food of `mass_kg` a spoonful and `viscosity`, in the volume the scene's food site marks.
    pub fn new(centre_m: Vector3<f64>, size: [f64; 3], mass_kg: f64, viscosity: f64) -> Self {
        Food { centre_m, radius_m: size[0], half_height_m: size[1], mass_kg, viscosity, was_in: false, loaded_kg: 0.0 }
    }
}

/// What the utensil touched at one control tick.
#[derive(Debug, Clone, Copy)]
pub struct UtensilContact {
    /// Sum of the contact forces on the utensil, N.
    pub total_n: f64,
    /// Whether it touched the lips.
    pub lips: bool,
}

/// One execution's world.
pub struct World<'m> {
    /// The simulation state.
    pub data: MjData<&'m MjModel>,
    /// The scene's ids.
    pub ids: SceneIds,
    food: Food,
    contact_since_sample_n: f64,
    last_contact_n: f64,
}

impl<'m> World<'m> {
    /// The world of `data` with `food` in the bowl.
    pub fn new(data: MjData<&'m MjModel>, ids: SceneIds, food: Food) -> Self {
        World { data, ids, food, contact_since_sample_n: 0.0, last_contact_n: 0.0 }
    }

    /// The true mouth target, world, m.
    pub fn mouth_m(&self) -> Vector3<f64> {
        Vector3::from(self.data.site_xpos()[self.ids.mouth])
    }

    /// The true spoon tip, world, m.
    pub fn tip_m(&self) -> Vector3<f64> {
        Vector3::from(self.data.site_xpos()[self.ids.spoon_tip])
    }

    /// The F/T's true force, sensor frame, N.
    pub fn ft_n(&self) -> [f64; 3] {
        let adr = self.ids.ft_force_adr;
        std::array::from_fn(|i| self.data.sensordata()[adr + i])
    }

    /// The arm's joint angles, rad.
    pub fn arm_q_rad(&self) -> [f64; 7] {
        let qpos = self.data.qpos();
        std::array::from_fn(|i| qpos[self.ids.arm_qpos[i]])
    }

    /// Sets the person's head and lip actuators.
    pub fn command_person(&mut self, head: [f64; 6], lips: [f64; 2]) {
        let ctrl = self.data.ctrl_mut();
        for (a, v) in self.ids.head_actuators.iter().zip(head) {
            ctrl[*a] = v;
        }
        for (a, v) in self.ids.lip_actuators.iter().zip(lips) {
            ctrl[*a] = v;
        }
    }

    /// Sets the arm's joint position targets.
    pub fn command_arm(&mut self, q: [f64; 7]) {
        let ctrl = self.data.ctrl_mut();
        for (a, v) in self.ids.arm_actuators.iter().zip(q) {
            ctrl[*a] = v;
        }
    }

    /// The utensil's contacts now, also kept for the next sample's impact sound.
    pub fn sample_contacts(&mut self) -> UtensilContact {
        let contact = utensil_contacts(&self.data, &self.ids.utensil_geoms, &self.ids.lip_geoms);
        self.contact_since_sample_n = self.contact_since_sample_n.max(contact.total_n);
        contact
    }

    /// The scene's own sounds during the buffer ending now: an impact when the utensil's
    /// contact force rose since the last sample, the arm's motors, the spoon in the food.
    pub fn sounds(&mut self, out: &mut Vec<Sound>) {
        let rise = self.contact_since_sample_n - self.last_contact_n;
        if rise > 0.02 {
            out.push(Sound::Impact { amplitude: (900.0 * rise).min(20_000.0), frequency_hz: 1_800.0, decay_s: 0.012 });
        }
        self.last_contact_n = self.contact_since_sample_n;
        self.contact_since_sample_n = 0.0;
        let arm_speed: f64 = self.ids.arm_dof.iter().map(|&d| self.data.qvel()[d].powi(2)).sum::<f64>().sqrt();
        out.push(Sound::Noise { rms: 60.0 * arm_speed });
        if in_food(&self.food, &self.data, self.ids.spoon_bowl) {
            let v = self.data.object_velocity(MjtObjBase::mjOBJ_SITE, self.ids.spoon_bowl, false);
            let speed = (v[3] * v[3] + v[4] * v[4] + v[5] * v[5]).sqrt();
            out.push(Sound::Noise { rms: 4_000.0 * speed });
        }
    }

    /// The 17 signals of one sample as the ideal sensors give them, in the dataset's
    /// channel order: `sound`, the true F/T force, the motors' torques, and the tip and
    /// mouth estimate in the arm's base frame.
    pub fn signals(&self, sound: f64, tip_base_m: Vector3<f64>, mouth_base_m: Vector3<f64>) -> [f64; N_SIGNALS] {
        let mut signals = [0.0; N_SIGNALS];
        signals[0] = sound;
        signals[1..4].copy_from_slice(&self.ft_n());
        for (i, a) in self.ids.arm_actuators.iter().enumerate() {
            signals[4 + i] = self.data.actuator_force()[*a];
        }
        signals[11..14].copy_from_slice(tip_base_m.as_slice());
        signals[14..17].copy_from_slice(mouth_base_m.as_slice());
        signals
    }

    /// Sets the food's forces on the spoon for the next physics step, the lips being `lips`.
    pub fn apply_food_forces(&mut self, lips: Lips, take_duration_s: f64, t_s: f64) {
        apply_food_forces(&mut self.food, &mut self.data, &self.ids, lips, take_duration_s, t_s);
    }

    /// Runs `mj_step`.
    pub fn mj_step(&mut self) {
        self.data.step();
    }
}

fn utensil_contacts<M: mujoco_rs::wrappers::mj_model::traits::ModelType>(
    data: &MjData<M>,
    utensil: &[usize; 2],
    lips: &[usize; 2],
) -> UtensilContact {
    let mut out = UtensilContact { total_n: 0.0, lips: false };
    for (i, c) in data.contact().iter().enumerate() {
        let (g1, g2) = (c.geom[0] as usize, c.geom[1] as usize);
        let ours = utensil.contains(&g1) || utensil.contains(&g2);
        if !ours {
            continue;
        }
        let f = data.contact_force(i);
        let mag = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        out.total_n += mag;
        out.lips |= lips.contains(&g1) || lips.contains(&g2);
    }
    out
}

fn in_food<M: mujoco_rs::wrappers::mj_model::traits::ModelType>(food: &Food, data: &MjData<M>, bowl_site: usize) -> bool {
    let p = Vector3::from(data.site_xpos()[bowl_site]);
    let d = p - food.centre_m;
    d.xy().norm() < food.radius_m && d.z.abs() < food.half_height_m
}

/// Viscous resistance while the spoon is in the food, and the spoonful's weight once
/// scooped; the lips take the food off the spoon while they are closed.
fn apply_food_forces<M: mujoco_rs::wrappers::mj_model::traits::ModelType>(
    food: &mut Food,
    data: &mut MjData<M>,
    ids: &SceneIds,
    lips: Lips,
    take_duration_s: f64,
    t: f64,
) {
    let inside = in_food(food, data, ids.spoon_bowl);
    let mut force = Vector3::zeros();
    if inside {
        let v = data.object_velocity(MjtObjBase::mjOBJ_SITE, ids.spoon_bowl, false);
        force -= Vector3::new(v[3], v[4], v[5]) * food.viscosity;
    } else if food.was_in && food.loaded_kg == 0.0 {
        food.loaded_kg = food.mass_kg;
    }
    food.was_in |= inside;
    match lips {
        Lips::Closed { since_s } => {
            let left = 1.0 - ((t - since_s) / take_duration_s).clamp(0.0, 1.0);
            food.loaded_kg = food.loaded_kg.min(food.mass_kg * left);
        }
        Lips::Done => food.loaded_kg = 0.0,
        Lips::Waiting | Lips::Arrived { .. } => {}
    }
    force.z -= food.loaded_kg * 9.81;
    let p = Vector3::from(data.site_xpos()[ids.spoon_bowl]);
    let com = Vector3::from(data.xipos()[ids.utensil_head_body]);
    let torque = (p - com).cross(&force);
    data.xfrc_applied_mut()[ids.utensil_head_body] = [force.x, force.y, force.z, torque.x, torque.y, torque.z];
}
