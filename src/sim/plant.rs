//! The plant behind a trait: what the loop integrates and the camera looks at.
//!
//! A [`Plant`] has the state x = [q; qd] of the two active joints, its derivatives under a held
//! [`Command`] (after the limits it applies), and the true end-effector point in the task plane
//! that the camera of the sensor ([`super::sensor`]) projects. [`UrdfPlant`] is the plant URDF's
//! reduced model (the scenario's plant); a user's own plant (another simulator, a robot's
//! driver) implements the trait and is given to [`super::ClosedLoop::from_parts`], and the
//! library's sensor stages, drivers and logging apply to it unchanged.
//!
//! ```
//! use iivs::control::Command;
//! use iivs::nalgebra::Vector2;
//! use iivs::sim::closed_loop::LoopError;
//! use iivs::sim::plant::Plant;
//!
//! /// Two unit point masses on prismatic joints moving the end effector in x and y (no gravity).
//! struct Cartesian;
//!
//! impl Plant for Cartesian {
//!     fn derivatives(&mut self, x: &[f64], c: &Command, dx: &mut [f64]) -> Result<bool, LoopError> {
//!         let (applied, saturated) = self.applied(c, &Vector2::new(x[2], x[3]));
//!         let a = match applied {
//!             Command::Torque(f) => f,
//!             Command::JointVelocity(_) => return Err(LoopError::NonFinite),
//!         };
//!         dx.copy_from_slice(&[x[2], x[3], a.x, a.y]);
//!         Ok(saturated)
//!     }
//!     fn applied(&self, c: &Command, _qd: &Vector2<f64>) -> (Command, bool) {
//!         (*c, false)
//!     }
//!     fn end_effector(
//!         &mut self,
//!         q: &Vector2<f64>,
//!         qd: &Vector2<f64>,
//!     ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
//!         Ok((*q, *qd))
//!     }
//!     fn as_any(&self) -> &dyn std::any::Any {
//!         self
//!     }
//! }
//!
//! let mut p = Cartesian;
//! let mut dx = [0.0; 4];
//! p.derivatives(&[0.1, 0.2, 1.0, 0.0], &Command::Torque(Vector2::new(0.0, 2.0)), &mut dx).unwrap();
//! assert_eq!(dx, [1.0, 0.0, 0.0, 2.0]);
//! ```

use std::any::Any;

use nalgebra::{Matrix2, Vector2};

use super::loop_error::LoopError;
use crate::control::{clip, Command};
use crate::task::{PlanarTask, TaskError, TaskWorkspace};

pub mod servo;

pub use servo::{ServoGains, VelocityServo};

/// The plant's state is x = [q (2); qd (2)]: the active joints' angles and velocities.
pub const PLANT_DIM: usize = 4;

/// What the loop needs of a plant (see the module docs for an example).
///
/// The state is x = [q; qd] ([`PLANT_DIM`] numbers) of the two active joints in the task's
/// order (root first). Only `derivatives`, `applied`, `end_effector` and `as_any` are required; the limits
/// and the URDF-specific checks have defaults that check nothing.
pub trait Plant: Send {
    /// dx/dt = [qd; qdd] under `command` held (torques, or joint-velocity set-points for a
    /// velocity-controlled robot, whose dx/dt is [v; 0]), after the plant's own limits; returns
    /// whether the applied command saturated. `x` and `dx` have [`PLANT_DIM`] numbers.
    fn derivatives(
        &mut self,
        x: &[f64],
        command: &Command,
        dx: &mut [f64],
    ) -> Result<bool, LoopError>;

    /// The plant's own discrete part, at a tick of its driver's servo clock: a sampled loop
    /// inside the plant (a velocity servo's zero-order hold, [`VelocityServo`]) samples the
    /// state `x` and `command` and holds its output until the next tick. Returns whether that
    /// output saturated. By default nothing (a plant without a discrete part).
    fn update(&mut self, _x: &[f64], _command: &Command) -> Result<bool, LoopError> {
        Ok(false)
    }

    /// The command as the plant applies it (clipped at its limits) and whether it was clipped.
    fn applied(&self, command: &Command, qd: &Vector2<f64>) -> (Command, bool);

    /// The true end-effector point y in the task plane and its velocity at (q, qd): what the
    /// camera (1) looks at.
    fn end_effector(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError>;

    /// y at q alone (by default [`Plant::end_effector`] at rest).
    fn end_effector_position(&mut self, q: &Vector2<f64>) -> Result<Vector2<f64>, LoopError> {
        Ok(self.end_effector(q, &Vector2::zeros())?.0)
    }

    /// The first joint outside its position range at `q` (`robot.position_limits = "stop"`
    /// ends the run there); by default none.
    fn position_violation(&self, _q: &Vector2<f64>) -> Option<LoopError> {
        None
    }

    /// The effort limits of the active joints (infinite by default).
    fn effort_limits(&self) -> Vector2<f64> {
        Vector2::repeat(f64::INFINITY)
    }

    /// The longest fixed RK4 step its contacts allow, if they bound it (end stops).
    fn max_rk4_step(&self) -> Option<f64> {
        None
    }

    /// The URDF plant this is, for the checks made on one (the start, the pre-flight, the
    /// explicit laws' step bound); `None` (the default) skips them.
    fn urdf(&self) -> Option<&UrdfPlant> {
        None
    }

    /// [`Plant::urdf`], mutable.
    fn urdf_mut(&mut self) -> Option<&mut UrdfPlant> {
        None
    }

    /// The plant as `Any` (a user's plant back from the loop by downcast).
    fn as_any(&self) -> &dyn Any;
}

/// A plant behind its trait, as the loop holds it.
pub type BoxedPlant = Box<dyn Plant>;

impl Plant for UrdfPlant {
    fn derivatives(
        &mut self,
        x: &[f64],
        command: &Command,
        dx: &mut [f64],
    ) -> Result<bool, LoopError> {
        UrdfPlant::derivatives(self, x, command, dx)
    }

    fn applied(&self, command: &Command, qd: &Vector2<f64>) -> (Command, bool) {
        UrdfPlant::applied(self, command, qd)
    }

    fn end_effector(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        UrdfPlant::end_effector(self, q, qd)
    }

    fn end_effector_position(&mut self, q: &Vector2<f64>) -> Result<Vector2<f64>, LoopError> {
        UrdfPlant::end_effector_position(self, q)
    }

    fn position_violation(&self, q: &Vector2<f64>) -> Option<LoopError> {
        UrdfPlant::position_violation(self, q)
    }

    fn effort_limits(&self) -> Vector2<f64> {
        self.effort
    }

    fn max_rk4_step(&self) -> Option<f64> {
        let stop = self.end_stop.map(|_| EndStop::MAX_RK4_STEP);
        match (stop, self.joints.max_rk4_step()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    fn urdf(&self) -> Option<&UrdfPlant> {
        Some(self)
    }

    fn urdf_mut(&mut self) -> Option<&mut UrdfPlant> {
        Some(self)
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// Rigid end stops at each active joint's URDF position limits
/// (`robot.position_limits = "end_stop"`), as unilateral constraints: a joint at or beyond a limit
/// that moves or accelerates into it is given the acceleration `-2 lambda qd - lambda^2 delta`
/// (`delta` its depth beyond the limit: the contact absorbs the velocity and returns the joint to
/// the limit, critically damped, in about 1/lambda), the other joint the acceleration the
/// dynamics then give it, and the stop the reaction torque this takes, which it exerts only while
/// that torque pushes out; otherwise the joint is released. No motor torque overcomes the stop.
/// A velocity-controlled robot's joint gets no velocity into a stop it is at.
#[derive(Clone, Copy, Debug)]
pub struct EndStop {
    lower: Vector2<f64>,
    upper: Vector2<f64>,
}

impl EndStop {
    /// lambda / (2 pi): the contact settles in about 1/lambda = 3 ms.
    pub const FREQUENCY_HZ: f64 = 50.0;

    /// The longest default RK4 step on a plant with stops (a quarter of RK4's stability limit
    /// 2.78 / (2 lambda) on the contact's fastest rate, rounded down).
    pub const MAX_RK4_STEP: f64 = 1e-3;

    /// The stops of the plant's active joints.
    pub fn new(plant: &UrdfPlant) -> Self {
        let limit = |i: usize| plant.task.model().joints[i].limits;
        Self {
            lower: Vector2::new(limit(0).lower, limit(1).lower),
            upper: Vector2::new(limit(0).upper, limit(1).upper),
        }
    }

    /// The side of the stop joint `i` is at or beyond (+1 upper, -1 lower) and its depth.
    fn contact(&self, i: usize, q: f64) -> Option<(f64, f64)> {
        if q >= self.upper[i] {
            Some((1.0, q - self.upper[i]))
        } else if q <= self.lower[i] {
            Some((-1.0, q - self.lower[i]))
        } else {
            None
        }
    }

    /// The joint accelerations with the stops, given M, r = tau - (C qd + G) and the
    /// accelerations without them (M qdd_free = r); `free` itself when no stop acts.
    pub fn acceleration(
        &self,
        m: &Matrix2<f64>,
        r: &Vector2<f64>,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        free: Vector2<f64>,
    ) -> Vector2<f64> {
        let lambda = std::f64::consts::TAU * Self::FREQUENCY_HZ;
        let mut fixed = [None; 2];
        for (i, f) in fixed.iter_mut().enumerate() {
            if let Some((side, depth)) = self.contact(i, q[i]) {
                if side * qd[i] > 0.0 || side * free[i] > 0.0 {
                    *f = Some((side, -2.0 * lambda * qd[i] - lambda * lambda * depth));
                }
            }
        }
        if fixed == [None, None] {
            return free;
        }
        let mut qdd = constrained(m, r, &fixed);
        // A stop only pushes: release one whose reaction would pull the joint into it.
        let reaction = m * qdd - r;
        for (i, f) in fixed.iter_mut().enumerate() {
            if f.is_some_and(|(side, _)| side * reaction[i] > 0.0) {
                *f = None;
            }
        }
        qdd = constrained(m, r, &fixed);
        qdd
    }

    /// Whether a joint is at or beyond one of its stops.
    pub fn at_a_stop(&self, q: &Vector2<f64>) -> bool {
        (0..2).any(|i| self.contact(i, q[i]).is_some())
    }

    /// A joint-velocity command with no component into a stop the joint is at or beyond.
    pub fn velocity(&self, q: &Vector2<f64>, v: &Vector2<f64>) -> Vector2<f64> {
        Vector2::from_fn(|i, _| match self.contact(i, q[i]) {
            Some((side, _)) if side * v[i] > 0.0 => 0.0,
            _ => v[i],
        })
    }
}

/// Solves M qdd = r + reaction for qdd, with `fixed[i] = Some((_, a))` prescribing qdd_i = a
/// (the reaction acts on those joints only).
fn constrained(
    m: &Matrix2<f64>,
    r: &Vector2<f64>,
    fixed: &[Option<(f64, f64)>; 2],
) -> Vector2<f64> {
    match (fixed[0].map(|f| f.1), fixed[1].map(|f| f.1)) {
        (Some(a), Some(b)) => Vector2::new(a, b),
        (Some(a), None) => Vector2::new(a, (r.y - m[(1, 0)] * a) / m[(1, 1)]),
        (None, Some(b)) => Vector2::new((r.x - m[(0, 1)] * b) / m[(0, 0)], b),
        (None, None) => {
            let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
            Vector2::new(
                m[(1, 1)] * r.x - m[(0, 1)] * r.y,
                m[(0, 0)] * r.y - m[(1, 0)] * r.x,
            ) / det
        }
    }
}

/// The plant: the plant URDF's reduced model on the two active joints, with its limits.
pub struct UrdfPlant {
    pub task: PlanarTask,
    /// For the dynamics (M, C qd + G) and the end effector's position and velocity.
    ws: TaskWorkspace,
    /// For the end effector's position alone (y at q, [`Plant::end_effector_position`]).
    view_ws: TaskWorkspace,
    /// Effort and velocity limits of the active joints (infinite when off).
    pub effort: Vector2<f64>,
    pub velocity_limit: Vector2<f64>,
    /// (q, qd) at which `m`, `nle` and (without the task's closed forms) `ws`'s placements and
    /// world twists are current: then the acceleration under any torque is one 2 x 2 solve,
    /// M qdd = tau - (C qd + G).
    at: Option<[f64; 4]>,
    m: Matrix2<f64>,
    nle: Vector2<f64>,
    /// The bits of the (q, qd) of the last [`UrdfPlant::end_effector`] and its result: one
    /// evaluation of the loop reads y and its rate at one state several times (the camera, the
    /// sliding coordinates' rate, the true image), and y is a pure function of the state.
    end_effector_at: Option<[u64; 4]>,
    end_effector_memo: (Vector2<f64>, Vector2<f64>),
    /// End stops at the position limits (`robot.position_limits = "end_stop"`).
    pub end_stop: Option<EndStop>,
    /// Joint friction and rotor armature (`[plant]`; none by default).
    pub joints: JointTerms,
}

/// The bits of (q, qd): a memo key that tells -0.0 from 0.0 (a NaN is never stored: the
/// finiteness checks fail first).
fn state_bits(q: &Vector2<f64>, qd: &Vector2<f64>) -> [u64; 4] {
    [q.x, q.y, qd.x, qd.y].map(f64::to_bits)
}

/// What the plant's active joints have beyond the URDF: viscous friction b and Coulomb
/// friction c, tau_f = b qd + c tanh(qd / v_c), against the motion, and rotor armature a added
/// to M.
///
/// The Coulomb term is smooth (a regularised sign), not a stick-slip model: the loop's
/// integrators (Rodas4 with its Jacobian, the error-controlled steps, RK4 between ticks) need a
/// right-hand side that is continuous in qd. A stick-slip model (Karnopp's: stuck while
/// |tau| < c at qd = 0) switches there, and each switch is an event the integrators would step
/// across; the smooth one is exact outside |qd| of a few v_c and lets a joint loaded below c
/// creep at about v_c atanh(|tau| / c) instead of sticking. Its rate c / v_c bounds the fixed
/// RK4 step (see [`Plant::max_rk4_step`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTerms {
    pub viscous: Vector2<f64>,
    pub coulomb: Vector2<f64>,
    /// v_c (rad/s) of the smooth Coulomb model.
    pub coulomb_velocity: f64,
    pub armature: Vector2<f64>,
    /// A lower bound on the eigenvalues of M + diag(armature) over the run (set from the
    /// start), for the RK4 step bound of the friction.
    pub inertia_floor: f64,
}

impl Default for JointTerms {
    fn default() -> Self {
        Self {
            viscous: Vector2::zeros(),
            coulomb: Vector2::zeros(),
            coulomb_velocity: 0.01,
            armature: Vector2::zeros(),
            inertia_floor: f64::INFINITY,
        }
    }
}

impl JointTerms {
    /// The friction torque b qd + c tanh(qd / v_c) (it opposes the motion: the plant's
    /// equation is (M + A) qdd = tau - (C qd + G) - tau_f).
    pub fn friction(&self, qd: &Vector2<f64>) -> Vector2<f64> {
        Vector2::from_fn(|i, _| {
            self.viscous[i] * qd[i] + self.coulomb[i] * (qd[i] / self.coulomb_velocity).tanh()
        })
    }

    /// Whether there is any friction.
    pub fn has_friction(&self) -> bool {
        self.viscous != Vector2::zeros() || self.coulomb != Vector2::zeros()
    }

    /// The longest RK4 step stable on the friction's fastest rate (b + c / v_c) / m (a quarter
    /// of RK4's real stability limit 2.78 over it, m the inertia floor).
    pub fn max_rk4_step(&self) -> Option<f64> {
        if !self.has_friction() {
            return None;
        }
        let rate = (0..2)
            .map(|i| self.viscous[i] + self.coulomb[i] / self.coulomb_velocity)
            .fold(0.0, f64::max);
        let h = 0.25 * 2.78 * self.inertia_floor / rate;
        h.is_finite().then_some(h)
    }
}

impl UrdfPlant {
    pub fn new(task: PlanarTask, torque_limits: bool) -> Self {
        let limits = |i: usize| task.model().joints[i].limits;
        let effort = if torque_limits {
            Vector2::new(limits(0).effort, limits(1).effort)
        } else {
            Vector2::repeat(f64::INFINITY)
        };
        let velocity_limit = Vector2::new(limits(0).velocity, limits(1).velocity);
        let mut ws = task.workspace();
        ws.per_body_terms = false;
        let mut view_ws = task.workspace();
        view_ws.per_body_terms = false;
        view_ws.dynamics_terms = false;
        Self {
            task,
            ws,
            view_ws,
            effort,
            velocity_limit,
            at: None,
            m: Matrix2::identity(),
            nle: Vector2::zeros(),
            end_effector_at: None,
            end_effector_memo: (Vector2::zeros(), Vector2::zeros()),
            end_stop: None,
            joints: JointTerms::default(),
        }
    }

    /// The end effector's position and velocity in the task plane at (q, qd): in closed form
    /// when the plant has one, else from the placements and world twists of the dynamics at
    /// (q, qd) (computed here if they are not current: the integrator's next evaluation is at
    /// the state a sensor reads, so they are computed once for both).
    pub fn end_effector(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        let key = state_bits(q, qd);
        if self.end_effector_at == Some(key) {
            return Ok(self.end_effector_memo);
        }
        let found = if let Some(closed) = self.task.closed_form() {
            crate::task::check_finite(&[(q, "q"), (qd, "qd")])?;
            closed.position_velocity(q, qd)
        } else {
            self.update_dynamics(q, qd)?;
            self.task.position_velocity_at_velocities(&self.ws)?
        };
        (self.end_effector_at, self.end_effector_memo) = (Some(key), found);
        Ok(found)
    }

    /// The end effector's position in the task plane at q alone (a forward kinematics, the
    /// dynamics left as they are). With the task's closed form, the y of the last
    /// [`UrdfPlant::end_effector`] when it was at this q (the same function of q, so the same
    /// bits; the general path's y comes from the dynamics' placements and is not reused).
    pub fn end_effector_position(&mut self, q: &Vector2<f64>) -> Result<Vector2<f64>, LoopError> {
        let closed = self.task.closed_form().is_some();
        match self.end_effector_at {
            Some(k) if closed && k[..2] == state_bits(q, q)[..2] => Ok(self.end_effector_memo.0),
            _ => Ok(self.task.position(&mut self.view_ws, q)?),
        }
    }

    /// M and C qd + G at (q, qd), and the placements and world twists in `ws`, unless they are
    /// current already.
    fn update_dynamics(&mut self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Result<(), LoopError> {
        let key = [q.x, q.y, qd.x, qd.y];
        if self.at == Some(key) {
            return Ok(());
        }
        crate::task::check_finite(&[(q, "q"), (qd, "qd")])?;
        if let Some(closed) = self.task.closed_form() {
            (self.m, self.nle) = closed.dynamics(q, qd);
        } else {
            self.at = None;
            let (model, data) = (self.task.model(), &mut self.ws.data);
            let (m, h) = crate::algorithms::crba_and_nonlinear_effects(
                model,
                data,
                q.as_slice(),
                qd.as_slice(),
            )
            .map_err(TaskError::from)?;
            self.m = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
            self.nle = Vector2::new(h[0], h[1]);
        }
        if self.joints.has_friction() || self.joints.armature != Vector2::zeros() {
            self.m += Matrix2::from_diagonal(&self.joints.armature);
            self.nle += self.joints.friction(qd);
        }
        self.at = Some(key);
        Ok(())
    }

    /// The joint accelerations under `tau`, M qdd = tau - (C qd + G), with M and C qd + G cached
    /// per (q, qd), the end stops when they are on, and the URDF velocity limit as a hard stop.
    pub fn acceleration(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, LoopError> {
        if !tau.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        self.update_dynamics(q, qd)?;
        // M is symmetric positive definite: the 2 x 2 inverse by its adjugate.
        let r = tau - self.nle;
        let mut qdd = constrained(&self.m, &r, &[None, None]);
        if let Some(stop) = &self.end_stop {
            qdd = stop.acceleration(&self.m, &r, q, qd, qdd);
        }
        for i in 0..2 {
            let l = self.velocity_limit[i];
            if (qd[i] >= l && qdd[i] > 0.0) || (qd[i] <= -l && qdd[i] < 0.0) {
                qdd[i] = 0.0;
            }
        }
        Ok(qdd)
    }

    /// The first active joint outside its URDF position limits at `q`, if any.
    pub fn position_violation(&self, q: &Vector2<f64>) -> Option<LoopError> {
        (0..2).find_map(|i| {
            let joint = &self.task.model().joints[i];
            let l = joint.limits;
            (q[i] < l.lower || q[i] > l.upper).then(|| LoopError::JointLimit {
                joint: joint.name.clone(),
                q: q[i],
                lower: l.lower,
                upper: l.upper,
            })
        })
    }

    /// The smallest and largest eigenvalues of the plant's joint-space inertia M of the active
    /// joints at q.
    pub fn joint_inertia_eigs(&mut self, q: &Vector2<f64>) -> Result<(f64, f64), LoopError> {
        let st = self.task.evaluate(&mut self.ws, q, &Vector2::zeros())?;
        self.at = None;
        let e = nalgebra::SymmetricEigen::new(st.m).eigenvalues;
        Ok((e.min(), e.max()))
    }

    /// The smallest eigenvalue of the plant's task inertia H at q (at rest).
    pub fn task_inertia_min_eig(&mut self, q: &Vector2<f64>) -> Result<f64, LoopError> {
        let st = self.task.evaluate(&mut self.ws, q, &Vector2::zeros())?;
        self.at = None;
        Ok(nalgebra::SymmetricEigen::new(st.h).eigenvalues.min())
    }

    /// The command as the plant applies it, clipped at the URDF's effort (torques) or velocity
    /// limits (set-points), and whether it saturated (for torques, also a joint at its velocity
    /// limit).
    pub fn applied(&self, command: &Command, qd: &Vector2<f64>) -> (Command, bool) {
        match command {
            Command::Torque(tau) => {
                let (t, clipped) = clip(tau, &self.effort);
                let at_speed = (0..2).any(|i| qd[i].abs() >= self.velocity_limit[i]);
                (Command::Torque(t), clipped || at_speed)
            }
            Command::JointVelocity(v) => {
                let (v, clipped) = clip(v, &self.velocity_limit);
                (Command::JointVelocity(v), clipped)
            }
        }
    }

    /// The plant's state derivative under a held command: [qd; qdd] for torques,
    /// [qd_cmd clipped; 0] for a velocity-controlled robot. Returns whether it saturated.
    pub fn derivatives(
        &mut self,
        x: &[f64],
        command: &Command,
        dx: &mut [f64],
    ) -> Result<bool, LoopError> {
        let (q, qd) = (get(x, Q), get(x, QD));
        let (applied, saturated) = self.applied(command, &qd);
        match applied {
            Command::Torque(tau) => {
                let qdd = self.acceleration(&q, &qd, &tau)?;
                put(dx, Q, &qd);
                put(dx, QD, &qdd);
            }
            Command::JointVelocity(v) => {
                let v = self.end_stop.map_or(v, |e| e.velocity(&q, &v));
                put(dx, Q, &v);
                put(dx, QD, &Vector2::zeros());
            }
        }
        Ok(saturated)
    }
}

#[inline]
fn get(x: &[f64], i: usize) -> Vector2<f64> {
    Vector2::new(x[i], x[i + 1])
}

#[inline]
fn put(x: &mut [f64], i: usize, v: &Vector2<f64>) {
    x[i] = v.x;
    x[i + 1] = v.y;
}

const Q: usize = 0;
const QD: usize = 2;

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(v: &Vector2<f64>) -> [u64; 2] {
        [v.x.to_bits(), v.y.to_bits()]
    }

    fn stop() -> EndStop {
        EndStop {
            lower: Vector2::new(-1.0, -2.0),
            upper: Vector2::new(1.0, 2.0),
        }
    }

    /// The plant's memo of its end effector never gives a stale answer: along a sequence of
    /// states that revisit a q with another qd, a state with -0.0 for 0.0 and one state twice,
    /// each answer has the bits of a fresh plant's, with the task's closed form (two-link arm)
    /// and on the spatial path (a prismatic second joint gets no closed form).
    #[test]
    fn the_end_effector_memo_answers_as_a_fresh_plant() {
        let two_link = include_str!("../../robots/two_link_planar.urdf");
        let prismatic = two_link.replacen(
            r#"<joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>"#,
            r#"<joint name="joint2" type="prismatic">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>"#,
            1,
        );
        assert_ne!(
            prismatic, two_link,
            "the URDF's second joint is named as expected"
        );
        let states = [
            ([0.3, -0.2], [0.5, 1.0]),
            ([0.3, -0.2], [-0.4, 2.0]),
            ([0.0, 0.1], [0.0, 0.0]),
            ([-0.0, 0.1], [0.0, -0.0]),
            ([0.7, 0.4], [1.5, -1.0]),
            ([0.7, 0.4], [1.5, -1.0]),
        ];
        for (urdf, closed) in [(two_link, true), (prismatic.as_str(), false)] {
            let model = crate::Model::from_urdf_str(urdf).unwrap();
            let spec = crate::task::PlanarTaskSpec::new("ee", ["joint1", "joint2"]);
            let task = PlanarTask::new(&model, &spec).unwrap();
            assert_eq!(task.closed_form().is_some(), closed);
            let mut plant = UrdfPlant::new(task.clone(), false);
            for (q, qd) in states {
                let (q, qd) = (Vector2::from(q), Vector2::from(qd));
                let mut fresh = UrdfPlant::new(task.clone(), false);
                let (y, yd) = plant.end_effector(&q, &qd).unwrap();
                let (y0, yd0) = fresh.end_effector(&q, &qd).unwrap();
                assert_eq!((bits(&y), bits(&yd)), (bits(&y0), bits(&yd0)));
                let alone = fresh.end_effector_position(&q).unwrap();
                assert_eq!(
                    bits(&plant.end_effector_position(&q).unwrap()),
                    bits(&alone)
                );
                // Another velocity at the same q: the same position, another rate.
                let (y2, yd2) = plant
                    .end_effector(&q, &(qd * 2.0 + Vector2::repeat(0.1)))
                    .unwrap();
                assert_eq!(bits(&y2), bits(&y0));
                assert_ne!(bits(&yd2), bits(&yd0));
            }
            let nan = Vector2::new(f64::NAN, 0.0);
            assert!(plant.end_effector(&nan, &nan).is_err());
            assert!(
                plant.end_effector(&nan, &nan).is_err(),
                "a refused state is not kept"
            );
        }
    }

    /// At a stop and pushed into it, the joint gets the contact's acceleration, the reaction acts
    /// on that joint alone and pushes out; pulled away from the stop, the joint is free.
    #[test]
    fn an_end_stop_pushes_only_and_only_on_its_joint() {
        let m = Matrix2::new(2.0, 0.7, 0.7, 1.0);
        let (q, qd) = (Vector2::new(1.001, 0.3), Vector2::new(0.5, -0.2));
        let lambda = std::f64::consts::TAU * EndStop::FREQUENCY_HZ;
        for r in [Vector2::new(5.0, 1.0), Vector2::new(-0.1, 3.0)] {
            let free = m.lu().solve(&r).unwrap();
            let qdd = stop().acceleration(&m, &r, &q, &qd, free);
            let reaction = m * qdd - r;
            assert!((qdd.x - (-2.0 * lambda * 0.5 - lambda * lambda * 0.001)).abs() < 1e-9);
            assert!(reaction.y.abs() < 1e-12 && reaction.x < 0.0, "{reaction}");
        }
        // Moving out, pulled out: free.
        let (qd, r) = (Vector2::new(-0.5, 0.0), Vector2::new(-5.0, 0.0));
        let free = m.lu().solve(&r).unwrap();
        assert_eq!(stop().acceleration(&m, &r, &q, &qd, free), free);
        // Inside the limits nothing acts; at the lower stop the sign is mirrored.
        let q_in = Vector2::new(0.0, 0.0);
        assert_eq!(stop().acceleration(&m, &r, &q_in, &qd, free), free);
        let q_low = Vector2::new(-1.0, 0.0);
        let qdd = stop().acceleration(&m, &r, &q_low, &qd, free);
        let reaction = m * qdd - r;
        assert!(reaction.x > 0.0 && reaction.y.abs() < 1e-12);
        // A velocity command into a stop loses that component only.
        let v = stop().velocity(&Vector2::new(1.0, -2.0), &Vector2::new(3.0, -1.0));
        assert_eq!(v, Vector2::zeros());
        let v = stop().velocity(&Vector2::new(1.0, 0.0), &Vector2::new(-3.0, 1.0));
        assert_eq!(v, Vector2::new(-3.0, 1.0));
    }
}
