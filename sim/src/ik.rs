//! Damped-least-squares inverse kinematics on MuJoCo's Jacobian, within joint limits.
//!
//! It runs on a kinematic copy of the state (never the simulated one), as the study's
//! controller did: Cartesian targets become joint targets for the low-gain servos.

use crate::scene::arm_model::IkIds;
use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3};

/// A spoon pose: tip position and orientation, both in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Tip position, m.
    pub position_m: Vector3<f64>,
    /// Spoon frame orientation (x along the spoon, z out of the bowl).
    pub rotation: UnitQuaternion<f64>,
}

/// Parameters of the solver.
#[derive(Debug, Clone, Copy)]
pub struct IkParams {
    /// Levenberg damping, m.
    pub damping: f64,
    /// Metres an orientation error of one radian counts as.
    pub rotation_weight_m: f64,
    /// Gain pulling the redundant joint toward the rest posture.
    pub posture_gain: f64,
    /// Iterations per call.
    pub iterations: usize,
    /// Margin kept from the joint limits, rad.
    pub limit_margin_rad: f64,
    /// Largest joint step per iteration, rad.
    pub max_step_rad: f64,
    /// Error below which the solver stops early, m.
    pub tolerance_m: f64,
}

impl Default for IkParams {
    fn default() -> Self {
        IkParams {
            damping: 0.02,
            rotation_weight_m: 0.15,
            posture_gain: 0.05,
            iterations: 4,
            limit_margin_rad: 0.02,
            max_step_rad: 0.2,
            tolerance_m: 2e-5,
        }
    }
}

/// Rotation matrix of a site from MuJoCo's row-major `site_xmat`.
pub fn site_rotation(xmat: &[f64; 9]) -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(xmat))
}

/// The solver, with its own kinematic `MjData`.
pub struct IkSolver<'m> {
    data: MjData<&'m MjModel>,
    ids: IkIds,
    params: IkParams,
    rest: [f64; 7],
    /// The joint angles `data`'s kinematics (and, if flagged, centres of mass) are of: a
    /// tick starts where the last one ended, so its first evaluation is often done already.
    evaluated: Option<([f64; 7], bool)>,
}

impl<'m> IkSolver<'m> {
    /// A solver for `model`, biased toward the `rest` posture in its null space.
    pub fn new(model: &'m MjModel, ids: IkIds, params: IkParams, rest: [f64; 7]) -> Self {
        IkSolver { data: MjData::new(model), ids, params, rest, evaluated: None }
    }

    /// The spoon pose that joint angles `q` give.
    pub fn forward(&mut self, q: &[f64; 7]) -> Pose {
        self.set(q);
        self.pose()
    }

    /// Evaluates the kinematics at `q` (a pure function of it: skipped if done already).
    fn set(&mut self, q: &[f64; 7]) {
        if matches!(self.evaluated, Some((at, _)) if at == *q) {
            return;
        }
        let qpos = self.data.qpos_mut();
        for (adr, v) in self.ids.arm_qpos.iter().zip(q) {
            qpos[*adr] = *v;
        }
        self.data.kinematics();
        self.evaluated = Some((*q, false));
    }

    /// The subtree centres of mass at the angles last set, which the Jacobian needs and
    /// the pose does not (most ticks converge without one).
    fn centres_of_mass(&mut self) {
        if let Some((_, done @ false)) = &mut self.evaluated {
            self.data.com_pos();
            *done = true;
        }
    }

    fn pose(&self) -> Pose {
        let tip = self.ids.spoon_tip;
        let rotation = UnitQuaternion::from_rotation_matrix(&site_rotation(&self.data.site_xmat()[tip]));
        Pose { position_m: Vector3::from(self.data.site_xpos()[tip]), rotation }
    }

    /// Moves `q` toward joint angles that put the spoon at `target`; returns the
    /// remaining position error in metres.
    pub fn solve(&mut self, q: &mut [f64; 7], target: &Pose) -> f64 {
        self.solve_for(q, target, self.params.iterations)
    }

    /// [`IkSolver::solve`] with `iterations` instead of the configured number.
    pub fn solve_for(&mut self, q: &mut [f64; 7], target: &Pose, iterations: usize) -> f64 {
        let p = self.params;
        let nv = self.data.model().ffi().nv as usize;
        let mut residual = f64::INFINITY;
        for _ in 0..iterations {
            self.set(q);
            let pose = self.pose();
            let position_error = target.position_m - pose.position_m;
            let rotation_error = (target.rotation * pose.rotation.inverse()).scaled_axis();
            residual = position_error.norm();
            // Slow targets are met in one or two iterations: stop once converged.
            if residual < p.tolerance_m && rotation_error.norm() * p.rotation_weight_m < p.tolerance_m {
                return residual;
            }
            let mut e = SVector::<f64, 6>::zeros();
            e.fixed_rows_mut::<3>(0).copy_from(&position_error);
            e.fixed_rows_mut::<3>(3).copy_from(&(rotation_error * p.rotation_weight_m));

            self.centres_of_mass();
            let (jacp, jacr) = self.data.jac_site(true, true, self.ids.spoon_tip);
            let mut j = SMatrix::<f64, 6, 7>::zeros();
            for (c, &dof) in self.ids.arm_dof.iter().enumerate() {
                for r in 0..3 {
                    j[(r, c)] = jacp[r * nv + dof];
                    j[(r + 3, c)] = jacr[r * nv + dof] * p.rotation_weight_m;
                }
            }
            let a = j * j.transpose() + SMatrix::<f64, 6, 6>::identity() * (p.damping * p.damping);
            let Some(chol) = a.cholesky() else { break };
            let j_pinv = j.transpose() * chol.inverse();
            let mut dq = j_pinv * e;
            let posture = SVector::<f64, 7>::from_fn(|i, _| self.rest[i] - q[i]);
            dq += (SMatrix::<f64, 7, 7>::identity() - j_pinv * j) * posture * p.posture_gain;
            let largest = dq.amax();
            if largest > p.max_step_rad {
                dq *= p.max_step_rad / largest;
            }
            for i in 0..7 {
                q[i] += dq[i];
                if let Some([lo, hi]) = self.ids.arm_limits[i] {
                    q[i] = q[i].clamp(lo + p.limit_margin_rad, hi - p.limit_margin_rad);
                }
            }
        }
        self.set(q);
        residual.min((target.position_m - self.pose().position_m).norm())
    }
}
