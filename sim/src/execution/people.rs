//! The person as the execution runs them: the scripted person of the ideal simulator,
//! or the same person with a real person's own motion and takes on top. The person
//! reacts to where the spoon is (from the physics), never to the robot's plan.

use crate::behaviour::{Behaviour, LEAN_S, Lean, Take};
use crate::microphone::Sound;
use crate::person::{Lips, Person, TAKE_RADIUS_M};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

/// A spoon held still this close to the mouth draws a real person's lean, m (\[EST\]).
const HELD_NEAR_M: f64 = 0.05;
/// Closing speed below which the spoon counts as receding, m/s (head sway is slower).
const RECEDING_M_PER_S: f64 = -0.01;

/// What the person perceives of the spoon at a control tick.
#[derive(Debug, Clone, Copy)]
pub struct PersonView {
    /// Distance of the spoon's tip from the mouth, m.
    pub tip_to_mouth_m: f64,
    /// Time since the last tick, s.
    pub dt_s: f64,
}

/// What the person commands: head (x, y, z in m; yaw, pitch, roll in rad) and lips (upper, lower, N).
#[derive(Debug, Clone, Copy)]
pub struct PersonCommand {
    /// Head actuator targets.
    pub head: [f64; 6],
    /// Lip forces.
    pub lips: [f64; 2],
}

/// A person model.
pub trait PersonModel: Send {
    /// The commands at the control tick at `t_s`; `rng` is the execution's main stream.
    fn act(&mut self, t_s: f64, view: &PersonView, rng: &mut ChaCha8Rng) -> PersonCommand;
    /// What the lips are doing.
    fn lips(&self) -> Lips;
    /// How long the lips take to take the food off the spoon, s.
    fn take_duration_s(&self) -> f64;
    /// The person's own sound during the buffer at `t_s`.
    fn sound(&self, t_s: f64) -> Option<Sound>;
    /// The take's traits, for the execution's record.
    fn record(&self, behaviour: &mut BTreeMap<String, f64>);
}

/// The scripted person: posture, sway and tremor, and a take when the spoon arrives.
pub struct ScriptedPerson {
    person: Person,
}

impl ScriptedPerson {
    /// The scripted `person`.
    pub fn new(person: Person) -> Self {
        ScriptedPerson { person }
    }
}

impl PersonModel for ScriptedPerson {
    fn act(&mut self, t_s: f64, view: &PersonView, rng: &mut ChaCha8Rng) -> PersonCommand {
        let head = self.person.head_targets(t_s, view.dt_s, rng);
        let (lips, _) = self.person.lip_forces(t_s, view.tip_to_mouth_m);
        PersonCommand { head, lips }
    }

    fn lips(&self) -> Lips {
        self.person.lips()
    }

    fn take_duration_s(&self) -> f64 {
        self.person.take_duration_s()
    }

    fn sound(&self, _t_s: f64) -> Option<Sound> {
        None
    }

    fn record(&self, _behaviour: &mut BTreeMap<String, f64>) {}
}

/// A real person: the scripted one plus wandering, breathing, corrections, chewing and a
/// lean toward a spoon that is about to arrive.
pub struct RealPerson {
    person: Person,
    behaviour: Behaviour,
    take: Take,
    sensitivity_dbfs: f64,
    last_tip_to_mouth_m: Option<f64>,
}

impl RealPerson {
    /// `person` behaving as `behaviour` says, heard by a microphone of `sensitivity_dbfs`.
    pub fn new(person: Person, behaviour: Behaviour, sensitivity_dbfs: f64) -> Self {
        let take = behaviour.take();
        RealPerson { person, behaviour, take, sensitivity_dbfs, last_tip_to_mouth_m: None }
    }

    /// Leans toward a spoon due within [`LEAN_S`] at the speed it closes in, or held near.
    fn lean(&mut self, view: &PersonView) -> Lean {
        let d = view.tip_to_mouth_m;
        let closing_m_per_s = self.last_tip_to_mouth_m.map_or(0.0, |last| (last - d) / view.dt_s);
        self.last_tip_to_mouth_m = Some(d);
        match self.person.lips() {
            Lips::Arrived { .. } | Lips::Closed { .. } => Lean::Hold,
            Lips::Waiting if closing_m_per_s > RECEDING_M_PER_S => {
                let due = d - TAKE_RADIUS_M <= closing_m_per_s.max(0.0) * LEAN_S;
                if due || d <= HELD_NEAR_M { Lean::Toward } else { Lean::Back }
            }
            _ => Lean::Back,
        }
    }
}

impl PersonModel for RealPerson {
    fn act(&mut self, t_s: f64, view: &PersonView, rng: &mut ChaCha8Rng) -> PersonCommand {
        let mut head = self.person.head_targets(t_s, view.dt_s, rng);
        let lean = self.lean(view);
        for (h, o) in head.iter_mut().zip(self.behaviour.head_offset(t_s, view.dt_s, lean)) {
            *h += o;
        }
        let (lips, _) = self.person.lip_forces(t_s, view.tip_to_mouth_m);
        PersonCommand { head, lips }
    }

    fn lips(&self) -> Lips {
        self.person.lips()
    }

    fn take_duration_s(&self) -> f64 {
        self.person.take_duration_s()
    }

    fn sound(&self, t_s: f64) -> Option<Sound> {
        self.behaviour.sound(t_s, self.sensitivity_dbfs)
    }

    fn record(&self, behaviour: &mut BTreeMap<String, f64>) {
        behaviour.extend(self.take.traits.named().map(|(k, v)| (k.to_string(), v)));
    }
}
