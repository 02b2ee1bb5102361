//! The closed loop of a scenario as a composition of three parts, each behind its interface:
//! the plant (the plant URDF's forward dynamics on the two active joints, or a
//! velocity-controlled robot), the camera sensor (the true camera (1) looking at the plant's end
//! effector, and optionally a perfect image-velocity sensor) and a controller object of
//! [`crate::control`] that sees only [`Measurement`]s.
//!
//! State layout (`STATE_DIM` numbers): `q` (2), `qd` (2), then the controller's
//! [`ControllerState`] (16: y*_c, y_cf, y*_cf, theta-hat (6), y_m, the image-velocity filter).

use nalgebra::{Matrix2, Vector2};

use super::seconds::Seconds;
use crate::control::{
    clip, BoxedController, CascadeController, Command, ControllerError, ControllerState, Ellipse,
    Measurement, PaperReference, ReferenceSignal, SlidingCoordinates,
};
use crate::task::{PlanarTask, TaskError, TaskWorkspace};
use crate::vision::Camera;

pub const STATE_DIM: usize = 4 + ControllerState::DIM;
const Q: usize = 0;
const QD: usize = 2;
/// Where the controller's state starts in the loop's state.
pub const CONTROLLER: usize = 4;
/// The two bias parameters of theta-hat (constant without bias columns).
pub const THETA_BIAS: usize = CONTROLLER + ControllerState::THETA_BIAS;

/// The loop's state with names: the plant's joint angles and velocities (the sliding variable s
/// in place of qd in sliding coordinates) and the controller's state. The integrators see it as
/// one array ([`LoopState::to_array`]); only this module knows the layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopState {
    pub q: Vector2<f64>,
    pub qd: Vector2<f64>,
    pub controller: ControllerState,
}

impl LoopState {
    /// [q; qd; controller].
    pub fn to_array(&self) -> [f64; STATE_DIM] {
        let mut x = [0.0; STATE_DIM];
        put(&mut x, Q, &self.q);
        put(&mut x, QD, &self.qd);
        x[CONTROLLER..].copy_from_slice(&self.controller.to_array());
        x
    }

    /// Inverse of [`LoopState::to_array`].
    pub fn from_slice(x: &[f64]) -> Self {
        Self {
            q: get(x, Q),
            qd: get(x, QD),
            controller: ControllerState::from_slice(&x[CONTROLLER..]),
        }
    }
}

/// The reference signal r(t) of a scenario.
#[derive(Clone, Debug)]
pub enum Reference {
    Paper(PaperReference),
    Ellipse(Ellipse),
}

impl ReferenceSignal for Reference {
    fn eval(&self, t: f64) -> (Vector2<f64>, Vector2<f64>, Vector2<f64>) {
        match self {
            Reference::Paper(r) => r.eval(t),
            Reference::Ellipse(r) => r.eval(t),
        }
    }
}

type ReferenceSample = (Vector2<f64>, Vector2<f64>, Vector2<f64>);

/// A [`Reference`] that keeps its last evaluation: the integrator's Jacobian evaluates the loop
/// about 20 times at one `t`, and r(t) of (67)-(68) is four sines and cosines each time.
#[derive(Clone, Debug)]
pub struct CachedReference {
    pub reference: Reference,
    last: std::cell::Cell<Option<(f64, ReferenceSample)>>,
}

impl CachedReference {
    pub fn new(reference: Reference) -> Self {
        Self {
            reference,
            last: std::cell::Cell::new(None),
        }
    }
}

impl ReferenceSignal for CachedReference {
    fn eval(&self, t: f64) -> ReferenceSample {
        if let Some((tc, v)) = self.last.get() {
            if tc == t {
                return v;
            }
        }
        let v = self.reference.eval(t);
        self.last.set(Some((t, v)));
        v
    }
}

/// Every signal at one instant (what the records and the summary are made of): the truth of
/// the simulated world beside what the controller measured and computed.
#[derive(Clone, Copy, Debug, Default)]
pub struct Signals {
    /// The plant's end effector in the task plane.
    pub y: Vector2<f64>,
    /// Its true image.
    pub y_c: Vector2<f64>,
    pub ystar_c: Vector2<f64>,
    /// The true image error y_c - y*_c.
    pub e_c: Vector2<f64>,
    /// The image error the controller measured (its last frame against y*_c).
    pub e_c_measured: Vector2<f64>,
    pub s: Vector2<f64>,
    pub rho: f64,
    /// Cartesian force F (cascade) applied through tau = J^T F.
    pub force: Vector2<f64>,
    /// Joint torques actually applied (after saturation).
    pub tau: Vector2<f64>,
    /// v_r (cascade) or v (kinematic).
    pub v: Vector2<f64>,
    pub theta: nalgebra::SVector<f64, 6>,
    pub q: Vector2<f64>,
    pub qd: Vector2<f64>,
    pub det_j: f64,
    /// Whether the command was clipped at a limit.
    pub saturated: bool,
}

/// Why a derivative could not be evaluated.
#[derive(Debug, Clone, thiserror::Error)]
pub enum LoopError {
    #[error("singular Jacobian at q = {q:?}: {} (robot.singularity_threshold)", crate::task::below(*value, *threshold))]
    Singular {
        q: [f64; 2],
        value: f64,
        threshold: f64,
        /// The time of the evaluation that met it, when the driver knows it (see
        /// [`LoopError::at`]): the time of `q`, which may lie after the last output row.
        t: Option<f64>,
    },
    #[error("non-finite state")]
    NonFinite,
    #[error(transparent)]
    Task(TaskError),
    #[error("controller: {0}")]
    Controller(ControllerError),
    #[error(transparent)]
    StepUnderflow(#[from] crate::ode::StepUnderflow),
    /// An active joint left the URDF's position range (`robot.position_limits = "stop"`).
    #[error("joint '{joint}' at {q:.4} is outside its limits [{lower}, {upper}]")]
    JointLimit {
        joint: String,
        q: f64,
        lower: f64,
        upper: f64,
    },
    /// Ctrl-C (the run's cancellation flag) during an integration.
    #[error("interrupted at t = {} s", Seconds(*t))]
    Interrupted { t: f64 },
    /// The evaluation budget ran out before the run's end: the integrator's steps became too
    /// small to progress (a tiny sim.max_step, a stiff layer far beyond what the tolerances
    /// resolve).
    #[error("stalled at t = {} s: {evaluations} closed-loop evaluations (sim.max_evaluations) were spent before the end", Seconds(*t))]
    Stalled { t: f64, evaluations: u64 },
    /// The command saturated while the loop was integrated in sliding coordinates with
    /// `leave_on_saturation` (a signal to continue in joint coordinates, not a fault).
    #[error("the command saturated at a torque or velocity limit")]
    SaturatedInSlidingCoordinates,
    /// Sliding coordinates were asked of a controller that offers none
    /// ([`crate::control::Controller::sliding_coordinates`]).
    #[error("the controller offers no sliding coordinates (only the cascade does): integrate in joint coordinates (sim.coordinates = \"joint\")")]
    NoSlidingCoordinates,
    /// A fixed step past the explicit law's stability bound: the numbers no longer follow the
    /// loop's solution, even where they stay bounded (see `drive::stiffness`).
    #[error("{0}")]
    UnstableStep(String),
}

impl From<TaskError> for LoopError {
    fn from(e: TaskError) -> Self {
        match e {
            TaskError::Singular {
                q,
                value,
                threshold,
                ..
            } => LoopError::Singular {
                q,
                value,
                threshold,
                t: None,
            },
            TaskError::NonFinite(_) => LoopError::NonFinite,
            other => LoopError::Task(other),
        }
    }
}

impl LoopError {
    /// The error as met by an evaluation at time `t`: a singular configuration keeps the time
    /// of its `q` (an integrator's evaluation between two output rows), other errors are
    /// unchanged.
    pub fn at(self, t: f64) -> Self {
        match self {
            LoopError::Singular {
                q,
                value,
                threshold,
                t: None,
            } => LoopError::Singular {
                q,
                value,
                threshold,
                t: Some(t),
            },
            other => other,
        }
    }
}

impl From<ControllerError> for LoopError {
    fn from(e: ControllerError) -> Self {
        match e {
            ControllerError::Task(t) => t.into(),
            ControllerError::NonFinite(_) => LoopError::NonFinite,
            other => LoopError::Controller(other),
        }
    }
}

/// The plant: the plant URDF's reduced model on the two active joints, with its limits.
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
    pub fn new(plant: &Plant) -> Self {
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

pub struct Plant {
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
    /// End stops at the position limits (`robot.position_limits = "end_stop"`).
    pub end_stop: Option<EndStop>,
}

impl Plant {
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
            end_stop: None,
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
        if let Some(closed) = self.task.closed_form() {
            crate::task::check_finite(&[(q, "q"), (qd, "qd")])?;
            return Ok(closed.position_velocity(q, qd));
        }
        self.update_dynamics(q, qd)?;
        Ok(self.task.position_velocity_at_velocities(&self.ws)?)
    }

    /// The end effector's position in the task plane at q alone (a forward kinematics, the
    /// dynamics left as they are).
    pub fn end_effector_position(&mut self, q: &Vector2<f64>) -> Result<Vector2<f64>, LoopError> {
        Ok(self.task.position(&mut self.view_ws, q)?)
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
            self.at = Some(key);
            return Ok(());
        }
        self.at = None;
        let (model, data) = (self.task.model(), &mut self.ws.data);
        let (m, h) =
            crate::algorithms::crba_and_nonlinear_effects(model, data, q.as_slice(), qd.as_slice())
                .map_err(TaskError::from)?;
        self.m = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        self.nle = Vector2::new(h[0], h[1]);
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

/// The camera sensor: the true camera (1) on the plant's end effector; with `velocity`, also a
/// perfect image-velocity sensor K_p dy/dt (the continuous-time idealisation).
#[derive(Clone, Copy, Debug)]
pub struct CameraSensor {
    pub camera: Camera,
    pub velocity: bool,
}

/// Which URDF files the models came from (absolute paths, or `built-in:NAME`) and their
/// FNV-1a 64 fingerprints: the run's record of what it simulated.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ModelFiles {
    pub urdf: String,
    pub urdf_fnv1a64: String,
    pub plant_urdf: Option<String>,
    pub plant_urdf_fnv1a64: Option<String>,
}

/// The assembled closed loop of a scenario.
pub struct ClosedLoop {
    pub plant: Plant,
    pub sensor: CameraSensor,
    /// The controller, any kind behind its contract (made by `build`'s one factory).
    pub controller: BoxedController,
    /// Where the models came from.
    pub files: ModelFiles,
    /// What the build noticed and a user should know (the URDFs' warnings, a start near a
    /// singularity).
    pub warnings: Vec<String>,
    /// The last measurement handed to the controller.
    last_measurement: Option<Measurement>,
    /// Whether the last command was clipped at a limit.
    last_saturated: bool,
    /// Whether any command since [`ClosedLoop::take_saturated_since`] was last called was:
    /// the test that leaves sliding coordinates sees every evaluation, so the count must too.
    saturated_since: bool,
}

impl ClosedLoop {
    /// The loop of a plant, a camera sensor and a controller.
    pub fn from_parts(plant: Plant, sensor: CameraSensor, controller: BoxedController) -> Self {
        ClosedLoop {
            plant,
            sensor,
            controller,
            files: ModelFiles::default(),
            warnings: Vec::new(),
            last_measurement: None,
            last_saturated: false,
            saturated_since: false,
        }
    }

    /// Whether a command evaluated since the last call saturated (and clears it).
    pub fn take_saturated_since(&mut self) -> bool {
        std::mem::take(&mut self.saturated_since)
    }

    /// Whether the controller is the cascade (torques) rather than the kinematic law (for the
    /// summary's cascade-only figures).
    pub fn is_cascade(&self) -> bool {
        self.controller.as_any().is::<CascadeController>()
    }

    /// The sensors' reading at (t, x): encoders, a frame of the true camera on the plant's end
    /// effector (captured now), and the perfect image-velocity sensor if the scenario uses it.
    pub fn measure(&mut self, t: f64, x: &[f64]) -> Result<Measurement, LoopError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        let (q, qd) = (get(x, Q), get(x, QD));
        let (y, yd) = self.plant.end_effector(&q, &qd)?;
        let cam = &self.sensor.camera;
        let mut m = Measurement::joints(t, q, qd).with_frame(cam.project(&y), t);
        if self.sensor.velocity {
            m = m.with_image_velocity(cam.project_velocity(&yd));
        }
        Ok(m)
    }

    /// The true image point at `x`.
    pub fn true_image(&mut self, x: &[f64]) -> Result<Vector2<f64>, LoopError> {
        let y = self.plant.end_effector_position(&get(x, Q))?;
        Ok(self.sensor.camera.project(&y))
    }

    /// dx/dt at `(t, x)` in continuous time: the controller sees the live measurement.
    pub fn derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), LoopError> {
        let m = self.measure(t, x)?;
        let c = ControllerState::from_slice(&x[CONTROLLER..]);
        let ctrl = &mut self.controller;
        let command = ctrl.output(&c, &m)?;
        let dc = ctrl.derivatives(&c, &m)?;
        let saturated = ctrl.diagnostics().saturated;
        self.last_saturated = self.plant.derivatives(x, &command, dx)? || saturated;
        self.saturated_since |= self.last_saturated;
        dx[CONTROLLER..].copy_from_slice(&dc.to_array());
        self.last_measurement = Some(m);
        Ok(())
    }

    /// Whether continuous runs can integrate in sliding coordinates (the controller offers
    /// them, as the cascade does; see [`ClosedLoop::to_sliding`]).
    pub fn uses_sliding_coordinates(&mut self) -> bool {
        self.controller.sliding_coordinates().is_some()
    }

    /// The controller's sliding coordinates; an error (not a panic) for a controller without.
    fn sliding(&mut self) -> Result<&mut dyn SlidingCoordinates, LoopError> {
        self.controller
            .sliding_coordinates()
            .ok_or(LoopError::NoSlidingCoordinates)
    }

    /// The cascade's integration coordinates: the state with the joint velocities replaced by
    /// the controller's sliding variable s = J qd + lambda y - v_r of (28).
    ///
    /// Why: inside the boundary layer the law (69) makes s an almost algebraic variable, about
    /// epsilon F / rho (1e-7 here against joint velocities of order 1), and the torque is rho /
    /// epsilon times it. A tolerance on qd cannot see an error in s that is the whole torque; a
    /// tolerance on s can, and the error of the slow motion stays measured by q and the filters.
    pub fn to_sliding(&mut self, t: f64, x: &[f64]) -> Result<[f64; STATE_DIM], LoopError> {
        let m = self.measure(t, x)?;
        let c = ControllerState::from_slice(&x[CONTROLLER..]);
        let s = self.sliding()?.sliding_variable(&c, &m)?;
        let mut z = [0.0; STATE_DIM];
        z.copy_from_slice(x);
        put(&mut z, QD, &s);
        Ok(z)
    }

    /// The state from sliding coordinates: qd = J^-1 (s - lambda y + v_r).
    pub fn from_sliding(&mut self, t: f64, z: &[f64]) -> Result<[f64; STATE_DIM], LoopError> {
        if !z.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        let q = get(z, Q);
        let y_c = self.true_image(z)?;
        let c = ControllerState::from_slice(&z[CONTROLLER..]);
        let qd = self
            .sliding()?
            .joint_velocity_for(&c, t, &q, &y_c, &get(z, QD))?;
        let mut x = [0.0; STATE_DIM];
        x.copy_from_slice(z);
        put(&mut x, QD, &qd);
        Ok(x)
    }

    /// dz/dt in sliding coordinates: that of the state, with ds/dt = J qdd + dJ/dt qd +
    /// lambda dy/dt - dv_r/dt (dv_r/dt along the true image motion) in place of qdd. With
    /// `leave_on_saturation`, a command clipped at a limit fails with
    /// [`LoopError::SaturatedInSlidingCoordinates`].
    pub fn sliding_derivatives(
        &mut self,
        t: f64,
        z: &[f64],
        dz: &mut [f64],
        leave_on_saturation: bool,
    ) -> Result<(), LoopError> {
        let x = self.from_sliding(t, z)?;
        self.derivatives(t, &x, dz)?;
        if leave_on_saturation && self.last_saturated {
            return Err(LoopError::SaturatedInSlidingCoordinates);
        }
        let m = self.last_measurement.expect("set by derivatives");
        let (_, yd) = self.plant.end_effector(&m.q, &m.qd)?;
        let y_c_dot = self.sensor.camera.project_velocity(&yd);
        let c = ControllerState::from_slice(&x[CONTROLLER..]);
        let qdd = get(dz, QD);
        let s_dot = self.sliding()?.sliding_rate(&c, &m, &qdd, &y_c_dot)?;
        put(dz, QD, &s_dot);
        Ok(())
    }

    /// Signals at `(t, x)` in continuous time (live measurement; evaluates the controller's
    /// output there).
    pub fn signals(&mut self, t: f64, x: &[f64]) -> Result<Signals, LoopError> {
        let m = self.measure(t, x)?;
        let c = ControllerState::from_slice(&x[CONTROLLER..]);
        let command = self.controller.output(&c, &m)?;
        let (_, saturated) = self.plant.applied(&command, &m.qd);
        self.record_signals(x, &command, saturated)
    }

    /// Signals at `x` after the controller's last output or update produced `command`: the
    /// truth of the plant beside the controller's diagnostics.
    pub fn record_signals(
        &mut self,
        x: &[f64],
        command: &Command,
        plant_saturated: bool,
    ) -> Result<Signals, LoopError> {
        let (q, qd) = (get(x, Q), get(x, QD));
        let (y, _) = self.plant.end_effector(&q, &qd)?;
        let y_c = self.sensor.camera.project(&y);
        let d = *self.controller.diagnostics();
        let (tau, qd_shown) = match self.plant.applied(command, &qd).0 {
            Command::Torque(t) => (t, qd),
            Command::JointVelocity(v) => (Vector2::zeros(), v),
        };
        Ok(Signals {
            y,
            y_c,
            ystar_c: d.ystar_c,
            e_c: y_c - d.ystar_c,
            e_c_measured: d.e_c,
            s: d.s,
            rho: d.rho,
            force: d.force,
            tau,
            v: d.v,
            theta: d.theta_hat,
            q,
            qd: qd_shown,
            det_j: d.det_j,
            saturated: d.saturated || plant_saturated,
        })
    }

    /// The number of adapted parameters (4, or 6 with bias columns).
    pub fn n_params(&self) -> usize {
        self.controller.n_params()
    }

    /// The controller's nominal planar task.
    pub fn nominal_task(&self) -> &PlanarTask {
        self.controller.task()
    }

    /// theta^* for this camera (vec(-K_p^-1), extended by the bias ideal with bias columns):
    /// the truth, for the summary (the controller never sees it).
    pub fn theta_star(&self) -> Vec<f64> {
        let cam = &self.sensor.camera;
        let p = self
            .controller
            .visual_servo()
            .map(|servo| servo.ideal_parameters(&cam.kp(), &cam.yc0()));
        match p {
            Some(Ok(p)) => p.as_slice()[..self.n_params()].to_vec(),
            _ => cam.theta_star().as_slice().to_vec(),
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn stop() -> EndStop {
        EndStop {
            lower: Vector2::new(-1.0, -2.0),
            upper: Vector2::new(1.0, 2.0),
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
