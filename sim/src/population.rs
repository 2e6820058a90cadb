//! Simulated participants drawn reproducibly from the scenario's seed, and the list
//! of executions a scenario asks for.

use crate::anomaly::{AnomalyKind, AnomalyRanges};
use crate::realism::RealismSpec;
use crate::scenario::{FoodSpec, Range, Scenario, UtensilSpec};
use crate::session::Session;
use crate::traits::Traits;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random streams: participants and executions never share one, so adding an
/// execution does not change anyone's body.
const PARTICIPANT_STREAM_BASE: u64 = 1 << 40;
/// Streams that shuffle normal and anomalous executions within each set.
const SHUFFLE_STREAM_BASE: u64 = 1 << 41;
/// Streams of the people's own traits (see [`crate::traits`]).
const TRAIT_STREAM_BASE: u64 = 1 << 45;

/// One simulated person.
#[derive(Debug, Clone, PartialEq)]
pub struct Participant {
    /// Index in the population.
    pub id: u32,
    /// Mouth offset from the scene's nominal mouth, torso frame, m.
    pub mouth_offset_m: [f64; 3],
    /// Per-execution seating variation (std. dev. per axis), m.
    pub seating_jitter_m: f64,
    /// Resting head yaw, rad.
    pub head_yaw_rad: f64,
    /// Resting head pitch, rad.
    pub head_pitch_rad: f64,
    /// Head sway amplitude, m.
    pub head_sway_m: f64,
    /// Head sway frequency, Hz.
    pub head_sway_hz: f64,
    /// Head tremor amplitude, rad.
    pub tremor_rad: f64,
    /// Lip force when taking the food, N.
    pub lip_force_n: f64,
    /// Delay before the lips close, s.
    pub take_delay_s: f64,
    /// Time the lips stay closed, s.
    pub take_duration_s: f64,
    /// The person's own median of each trait, head motion among them (unused when ideal).
    pub traits: Traits,
}

fn draw(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    if r.hi > r.lo { rng.random_range(r.lo..=r.hi) } else { r.lo }
}

/// The seeded random generator of one stream of a scenario.
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Draws the scenario's participants from its seed.
pub fn participants(scenario: &Scenario) -> Vec<Participant> {
    let p = &scenario.file.population;
    (0..p.participants)
        .map(|id| {
            let mut rng = stream_rng(scenario.file.seed, PARTICIPANT_STREAM_BASE + u64::from(id));
            Participant {
                id,
                mouth_offset_m: [
                    draw(&mut rng, p.mouth_offset_x_m),
                    draw(&mut rng, p.mouth_offset_y_m),
                    draw(&mut rng, p.mouth_offset_z_m),
                ],
                seating_jitter_m: draw(&mut rng, p.seating_jitter_m),
                head_yaw_rad: draw(&mut rng, p.head_yaw_rad),
                head_pitch_rad: draw(&mut rng, p.head_pitch_rad),
                head_sway_m: draw(&mut rng, p.head_sway_m),
                head_sway_hz: draw(&mut rng, p.head_sway_hz),
                tremor_rad: draw(&mut rng, p.tremor_rad),
                lip_force_n: draw(&mut rng, p.lip_force_n),
                take_delay_s: draw(&mut rng, p.take_delay_s),
                take_duration_s: draw(&mut rng, p.take_duration_s),
                traits: Traits::ONE,
            }
            .with_traits(scenario)
        })
        .collect()
}

impl Participant {
    /// The participant with their own traits, when the scenario is not ideal: these
    /// replace the population's uniform lip force, take delay and take duration.
    fn with_traits(self, scenario: &Scenario) -> Participant {
        let realism = &scenario.file.realism;
        if !realism.is_real(crate::realism::Part::People) {
            return self;
        }
        let traits = Traits::person(&realism.people, &mut stream_rng(scenario.file.seed, TRAIT_STREAM_BASE + u64::from(self.id)));
        Participant {
            lip_force_n: traits.lip_force_n(),
            take_delay_s: traits.acceptance_s(),
            take_duration_s: traits.take_s(),
            traits,
            ..self
        }
    }
}

/// One execution to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutionSpec {
    /// Execution id: its position in the dataset.
    pub execution_id: u32,
    /// Set name.
    pub set: String,
    /// Who is fed.
    pub participant: Participant,
    /// With what.
    pub food: FoodSpec,
    /// Held how.
    pub utensil: UtensilSpec,
    /// Seed of the execution's own random stream.
    pub seed: u64,
    /// The anomaly to inject, with the ranges to draw it from.
    pub anomaly: Option<(AnomalyKind, AnomalyRanges)>,
    /// How the sensors, clock and person depart from ideal.
    pub realism: RealismSpec,
    /// The session the execution belongs to.
    pub session: Session,
    /// Which of the participant's sessions it is (0 for the first, in the set's order).
    pub session_index: u32,
    /// How many executions of the session came before this one (scoops from its bowl).
    pub index_in_session: u32,
}

/// Lists every execution of the scenario, in dataset order (see [`Population`]).
pub fn executions(scenario: &Scenario) -> Vec<ExecutionSpec> {
    let population = Population::new(scenario);
    (0..population.len()).map(|id| population.spec(id)).collect()
}

/// The executions of a scenario, each made when asked for, so a generation of any size
/// holds only a few bytes per execution. In dataset order: sets in file order; within a
/// set, normal and anomalous executions shuffled from the seed (anomalous ones cycle
/// through the set's types, so each occurs about equally often), participants
/// round-robin, then foods and utensils cycled.
pub struct Population<'a> {
    scenario: &'a Scenario,
    people: Vec<Participant>,
    /// Per set: the shuffled plan (`None` normal, else the anomaly type).
    plans: Vec<Vec<Option<AnomalyKind>>>,
    /// Per set: the id of its first execution.
    starts: Vec<usize>,
}

impl<'a> Population<'a> {
    /// The population of `scenario` (a checked scenario: every set names existing foods
    /// and utensils).
    pub fn new(scenario: &'a Scenario) -> Population<'a> {
        let f = &scenario.file;
        let mut plans = Vec::with_capacity(f.set.len());
        let mut starts = Vec::with_capacity(f.set.len());
        let mut next = 0;
        for (set_index, set) in f.set.iter().enumerate() {
            let kinds = set.kinds();
            let mut plan: Vec<Option<AnomalyKind>> = vec![None; set.normal as usize];
            plan.extend((0..set.anomalous as usize).map(|i| kinds.get(i % kinds.len().max(1)).copied()));
            plan.shuffle(&mut stream_rng(f.seed, SHUFFLE_STREAM_BASE + set_index as u64));
            starts.push(next);
            next += plan.len();
            plans.push(plan);
        }
        Population { scenario, people: participants(scenario), plans, starts }
    }

    /// How many executions there are.
    pub fn len(&self) -> usize {
        self.plans.iter().map(Vec::len).sum()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The execution of the same session just before `id`, if the robot carries on from
    /// it (a planning robot is not reset between the scoops of a session).
    pub fn previous_in_session(&self, id: usize) -> Option<usize> {
        let f = &self.scenario.file;
        if !f.realism.is_real(crate::realism::Part::Planning) || id >= self.len() {
            return None;
        }
        let set_index = self.starts.partition_point(|&start| start <= id).saturating_sub(1);
        let n_people = f.set[set_index].participants.len();
        let round = (id - self.starts[set_index]) / n_people;
        (!(round as u32).is_multiple_of(f.realism.session.executions)).then(|| id - n_people)
    }

    /// Execution `id` (`id < len()`).
    pub fn spec(&self, id: usize) -> ExecutionSpec {
        let f = &self.scenario.file;
        let set_index = self.starts.partition_point(|&start| start <= id).saturating_sub(1);
        let (set, k) = (&f.set[set_index], id - self.starts[set_index]);
        let anomaly = self.plans[set_index][k];
        let n_people = set.participants.len();
        let participant = self.people[set.participants[k % n_people] as usize].clone();
        let round = k / n_people;
        let session_index = round as u32 / f.realism.session.executions;
        let index_in_session = round as u32 % f.realism.session.executions;
        let session = Session::draw(&f.realism, f.seed, set_index, participant.id, session_index);
        let food = &set.foods[round % set.foods.len()];
        let utensil = &set.utensils[(round / set.foods.len()) % set.utensils.len()];
        ExecutionSpec {
            execution_id: id as u32,
            set: set.name.clone(),
            participant,
            // Checked names: the scenario validation guarantees both exist.
            food: f.food.iter().find(|x| &x.name == food).cloned().unwrap_or_else(|| f.food[0].clone()),
            utensil: f.utensil.iter().find(|x| &x.name == utensil).cloned().unwrap_or_else(|| f.utensil[0].clone()),
            seed: f.seed,
            anomaly: anomaly.map(|kind| (kind, self.scenario.anomaly_ranges(kind))),
            realism: f.realism,
            session,
            session_index,
            index_in_session,
        }
    }
}
