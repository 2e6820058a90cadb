//! The arm as the robot drives it: inverse kinematics on its own kinematic model turns
//! the planned spoon pose into joint targets once per control tick, and the joint
//! trajectory controller ramps to them over the tick, leading the servos' lag.

use crate::ik::{IkSolver, Pose};

/// The arm's command state.
pub struct Arm<'m> {
    ik: IkSolver<'m>,
    q_cmd: [f64; 7],
    q_from: [f64; 7],
    last_tick_step: usize,
    control_every: usize,
    dt_s: f64,
    tick_s: f64,
    servo_lead_s: [f64; 7],
    velocity_limits: Option<[f64; 7]>,
}

impl<'m> Arm<'m> {
    /// An arm commanded at `q_start`, ticking every `control_every` physics steps of
    /// `dt_s`; with `velocity_limits` (rad/s) no tick commands faster than them.
    pub fn new(
        ik: IkSolver<'m>,
        q_start: [f64; 7],
        control_every: usize,
        dt_s: f64,
        servo_lead_s: [f64; 7],
        velocity_limits: Option<[f64; 7]>,
    ) -> Self {
        let tick_s = control_every as f64 * dt_s;
        Arm { ik, q_cmd: q_start, q_from: q_start, last_tick_step: 0, control_every, dt_s, tick_s, servo_lead_s, velocity_limits }
    }

    /// A control tick begins at physics step `step`: the ramp restarts from the last target.
    pub fn start_tick(&mut self, step: usize) {
        self.last_tick_step = step;
        self.q_from = self.q_cmd;
    }

    /// When the tick after one at `t_s` comes, s.
    pub fn next_tick_s(&self, t_s: f64) -> f64 {
        t_s + self.control_every as f64 * self.dt_s
    }

    /// Solves the joint targets that put the spoon at `pose`; returns the residual, m.
    pub fn solve(&mut self, pose: &Pose) -> f64 {
        let residual = self.ik.solve(&mut self.q_cmd, pose);
        if let Some(limits) = self.velocity_limits {
            // The joint trajectory controller never commands past a joint's velocity
            // limit (the robot description's, scaled as the robot runs them).
            for ((q, from), v) in self.q_cmd.iter_mut().zip(self.q_from).zip(limits) {
                *q = from + (*q - from).clamp(-v * self.tick_s, v * self.tick_s);
            }
        }
        residual
    }

    /// Joint position targets at physics step `step`: the ramp toward this tick's
    /// targets, plus each servo's lead, rad.
    pub fn servo(&self, step: usize) -> [f64; 7] {
        let ramp = (((step - self.last_tick_step) + 1) as f64 / self.control_every as f64).min(1.0);
        std::array::from_fn(|i| {
            let (from, to) = (self.q_from[i], self.q_cmd[i]);
            from + (to - from) * ramp + self.servo_lead_s[i] * (to - from) / self.tick_s
        })
    }
}
