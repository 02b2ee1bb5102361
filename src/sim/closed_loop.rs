//! The closed loop of a scenario as a composition of three parts, each behind its interface:
//! the plant (the plant URDF's forward dynamics on the two active joints, or a
//! velocity-controlled robot), the camera sensor (the true camera (1) looking at the plant's end
//! effector, and optionally a perfect image-velocity sensor) and a controller object of
//! [`crate::control`] that sees only [`Measurement`]s.
//!
//! State layout (`STATE_DIM` numbers): `q` (2), `qd` (2), then the controller's
//! [`ControllerState`] (16: y*_c, y_cf, y*_cf, theta-hat (6), y_m, the image-velocity filter).

use nalgebra::{Matrix2, Vector2};

use super::scenario::{
    invalid, ImageVelocityChoice, NominalChoice, ReferenceSection, RhoSection, Scenario,
    ScenarioError, ServoForm, SmoothingChoice,
};
use crate::control::{
    condition15_min_eig, CascadeController, CascadeOptions, Command, Controller, ControllerError,
    ControllerState, Desired, DesiredTrajectory, Diagnostics, Ellipse, Form, IiOptions,
    ImageVelocity, KinematicController, KinematicOptions, Measurement, PaperReference,
    ReferenceSignal, RobustLaw, Smoothing,
};
use crate::task::{
    derive_bounds, BoundsSampling, DerivedBoundsOptions, NominalLaw, NormBounds, PlanarTask,
    PlanarTaskSpec, Rho, SingularityMeasure, TaskError, TaskWorkspace,
};
use crate::vision::Camera;
use crate::Model;

pub const STATE_DIM: usize = 4 + ControllerState::DIM;
const Q: usize = 0;
const QD: usize = 2;
/// Where the controller's state starts in the loop's state.
pub const CONTROLLER: usize = 4;
/// The two bias parameters of theta-hat (constant without bias columns).
pub const THETA_BIAS: usize = CONTROLLER + ControllerState::THETA_BIAS;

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

/// Either controller object, as the scenario's `servo.form` chooses.
#[derive(Debug)]
pub enum AnyController {
    Cascade(Box<CascadeController>),
    Kinematic(Box<KinematicController>),
}

impl AnyController {
    /// The controller behind its interface.
    pub fn as_dyn(&mut self) -> &mut dyn Controller {
        match self {
            AnyController::Cascade(c) => c.as_mut(),
            AnyController::Kinematic(c) => c.as_mut(),
        }
    }

    /// What the last output or update computed.
    pub fn diagnostics(&self) -> &Diagnostics {
        match self {
            AnyController::Cascade(c) => c.diagnostics(),
            AnyController::Kinematic(c) => c.diagnostics(),
        }
    }

    /// The number of adapted parameters.
    pub fn n_params(&self) -> usize {
        match self {
            AnyController::Cascade(c) => c.n_params(),
            AnyController::Kinematic(c) => c.n_params(),
        }
    }

    fn servo(&self) -> &crate::control::IiServo {
        match self {
            AnyController::Cascade(c) => c.servo(),
            AnyController::Kinematic(c) => c.servo(),
        }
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
    #[error("singular Jacobian at q = {q:?}: {value:.3e} below the threshold")]
    Singular { q: [f64; 2], value: f64 },
    #[error("non-finite state")]
    NonFinite,
    #[error(transparent)]
    Task(TaskError),
    #[error("controller: {0}")]
    Controller(ControllerError),
    #[error(transparent)]
    StepUnderflow(#[from] super::integrate::StepUnderflow),
    /// The command saturated while the loop was integrated in sliding coordinates with
    /// `leave_on_saturation` (a signal to continue in joint coordinates, not a fault).
    #[error("the command saturated at a torque or velocity limit")]
    SaturatedInSlidingCoordinates,
}

impl From<TaskError> for LoopError {
    fn from(e: TaskError) -> Self {
        match e {
            TaskError::Singular { q, value, .. } => LoopError::Singular { q, value },
            TaskError::NonFinite(_) => LoopError::NonFinite,
            other => LoopError::Task(other),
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
pub struct Plant {
    pub task: PlanarTask,
    /// For the dynamics (M, C qd + G).
    ws: TaskWorkspace,
    /// For the camera's view (y, J at q).
    view_ws: TaskWorkspace,
    /// Effort and velocity limits of the active joints (infinite when off).
    pub effort: Vector2<f64>,
    pub velocity_limit: Vector2<f64>,
    /// (q, qd) at which `m`, `nle` are current: then the acceleration under any torque is one
    /// 2 x 2 solve, M qdd = tau - (C qd + G).
    at: Option<[f64; 4]>,
    m: Matrix2<f64>,
    nle: Vector2<f64>,
    /// (q, qd) at which `view_ws.state` is current.
    view_at: Option<[f64; 4]>,
}

impl Plant {
    fn new(task: PlanarTask, torque_limits: bool) -> Self {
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
            view_at: None,
        }
    }

    /// The end effector's position and velocity in the task plane at (q, qd).
    pub fn end_effector(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), LoopError> {
        let key = [q.x, q.y, qd.x, qd.y];
        if self.view_at != Some(key) {
            self.view_at = None;
            self.task.evaluate_kinematics(&mut self.view_ws, q, qd)?;
            self.view_at = Some(key);
        }
        Ok((self.view_ws.state.y, self.view_ws.state.yd))
    }

    /// The joint accelerations under `tau`, M qdd = tau - (C qd + G), with M and C qd + G cached
    /// per (q, qd), and the URDF velocity limit as a hard stop.
    pub fn acceleration(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, LoopError> {
        if !tau.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        let key = [q.x, q.y, qd.x, qd.y];
        if self.at != Some(key) {
            let (model, data) = (self.task.model(), &mut self.ws.data);
            // M depends on q alone: the integrator's Jacobian moves qd at a fixed q.
            let same_q = matches!(self.at, Some(k) if k[0] == q.x && k[1] == q.y);
            self.at = None;
            if !same_q {
                let m =
                    crate::algorithms::crba(model, data, q.as_slice()).map_err(TaskError::from)?;
                self.m = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
            }
            let h = crate::algorithms::nonlinear_effects(model, data, q.as_slice(), qd.as_slice())
                .map_err(TaskError::from)?;
            self.nle = Vector2::new(h[0], h[1]);
            self.at = Some(key);
        }
        // M is symmetric positive definite: the 2 x 2 inverse by its adjugate.
        let m = &self.m;
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        let r = tau - self.nle;
        let mut qdd = Vector2::new(
            m[(1, 1)] * r.x - m[(0, 1)] * r.y,
            m[(0, 0)] * r.y - m[(1, 0)] * r.x,
        ) / det;
        for i in 0..2 {
            let l = self.velocity_limit[i];
            if (qd[i] >= l && qdd[i] > 0.0) || (qd[i] <= -l && qdd[i] < 0.0) {
                qdd[i] = 0.0;
            }
        }
        Ok(qdd)
    }

    /// The smallest eigenvalue of the plant's task inertia H at q (at rest).
    pub fn task_inertia_min_eig(&mut self, q: &Vector2<f64>) -> Result<f64, LoopError> {
        let st = self.task.evaluate(&mut self.ws, q, &Vector2::zeros())?;
        self.at = None;
        Ok(nalgebra::SymmetricEigen::new(st.h).eigenvalues.min())
    }

    /// The plant's state derivative under a held command: [qd; qdd] for torques,
    /// [qd_cmd clipped; 0] for a velocity-controlled robot.
    pub fn derivatives(
        &mut self,
        x: &[f64],
        command: &Command,
        dx: &mut [f64],
    ) -> Result<bool, LoopError> {
        let (q, qd) = (get(x, Q), get(x, QD));
        match command {
            Command::Torque(tau) => {
                let mut t = *tau;
                let mut saturated = false;
                for i in 0..2 {
                    let l = self.effort[i];
                    if t[i].abs() > l {
                        t[i] = t[i].clamp(-l, l);
                        saturated = true;
                    }
                    saturated |= qd[i].abs() >= self.velocity_limit[i];
                }
                let qdd = self.acceleration(&q, &qd, &t)?;
                put(dx, Q, &qd);
                put(dx, QD, &qdd);
                Ok(saturated)
            }
            Command::JointVelocity(v) => {
                let mut v = *v;
                let mut saturated = false;
                for i in 0..2 {
                    let l = self.velocity_limit[i];
                    if v[i].abs() > l {
                        v[i] = v[i].clamp(-l, l);
                        saturated = true;
                    }
                }
                put(dx, Q, &v);
                put(dx, QD, &Vector2::zeros());
                Ok(saturated)
            }
        }
    }
}

/// The camera sensor: the true camera (1) on the plant's end effector; with `velocity`, also a
/// perfect image-velocity sensor K_p dy/dt (the continuous-time idealisation).
#[derive(Clone, Copy, Debug)]
pub struct CameraSensor {
    pub camera: Camera,
    pub velocity: bool,
}

/// The assembled closed loop of a scenario.
pub struct ClosedLoop {
    pub plant: Plant,
    pub sensor: CameraSensor,
    pub controller: AnyController,
    pub form: ServoForm,
    /// The last measurement handed to the controller.
    last_measurement: Option<Measurement>,
    /// Whether the last command was clipped at a limit.
    last_saturated: bool,
}

fn task_spec(s: &Scenario) -> PlanarTaskSpec {
    let mut spec = PlanarTaskSpec::new(
        &s.robot.link,
        [&s.robot.active_joints[0], &s.robot.active_joints[1]],
    )
    .with_singularity(
        SingularityMeasure::SmallestSingularValue,
        s.robot.singularity_threshold,
    );
    for (j, q) in &s.robot.locked {
        spec = spec.lock(j, *q);
    }
    spec
}

fn model_error(key: &str, e: impl std::fmt::Display) -> ScenarioError {
    invalid(key, e.to_string())
}

/// The scenario's true camera (K_p given, by (71), or a pinhole).
pub fn scenario_camera(s: &Scenario) -> Result<Camera, ScenarioError> {
    match (s.camera.kp, s.camera.phi, s.camera.h, &s.camera.pinhole) {
        (Some(kp), _, _, _) => Camera::from_matrix(
            Matrix2::new(kp[0][0], kp[0][1], kp[1][0], kp[1][1]),
            Vector2::from(s.camera.yc0),
        ),
        (None, Some(phi), Some(h), _) => Camera::from_rotation_and_discrepancy(phi, h)
            .and_then(|c| c.with_bias(Vector2::from(s.camera.yc0))),
        (None, _, _, Some(p)) => {
            let (kp, yc0) = p.kp_and_bias();
            Camera::from_matrix(kp, yc0)
        }
        _ => return Err(invalid("camera", "give kp, phi and h, or [camera.pinhole]")),
    }
    .map_err(|e| model_error("camera", e))
}

/// The nominal and plant models of a scenario (the plant's URDF, mass scales applied).
fn models(s: &Scenario) -> Result<(Model, Model), ScenarioError> {
    let urdf = s.read_urdf(&s.robot.urdf)?;
    let model = Model::from_urdf_str(&urdf)
        .map_err(|e| model_error("robot.urdf", format!("{}: {e}", s.robot.urdf)))?;
    let plant_model = match &s.robot.plant_urdf {
        Some(p) => {
            let text = s.read_urdf(p)?;
            Model::from_urdf_str(&text)
                .map_err(|e| model_error("robot.plant_urdf", format!("{p}: {e}")))?
        }
        None => model.clone(),
    };
    for link in s.robot.plant_link_scale.keys() {
        if plant_model.frame_id(link).is_none() {
            return Err(invalid(
                &format!("robot.plant_link_scale.{link}"),
                "no such link in the plant URDF",
            ));
        }
    }
    let scale = s.robot.plant_mass_scale;
    let per_link = s.robot.plant_link_scale.clone();
    let plant_model = plant_model
        .with_scaled_links(move |link| scale * per_link.get(link).copied().unwrap_or(1.0));
    check_joints(s, &model)?;
    Ok((model, plant_model))
}

fn check_joints(s: &Scenario, model: &Model) -> Result<(), ScenarioError> {
    for name in s.robot.locked.keys() {
        let Some(j) = model.joint_id(name) else {
            return Err(invalid(
                &format!("robot.locked.{name}"),
                "no such joint in the URDF",
            ));
        };
        let lim = model.joints[j].limits;
        let q = s.robot.locked[name];
        if q < lim.lower || q > lim.upper {
            return Err(invalid(
                &format!("robot.locked.{name}"),
                format!(
                    "{q} is outside the joint's limits [{}, {}]",
                    lim.lower, lim.upper
                ),
            ));
        }
    }
    for name in &s.robot.active_joints {
        if model.joint_id(name).is_none() {
            return Err(invalid(
                "robot.active_joints",
                format!(
                    "no joint named '{name}' in the URDF (joints: {})",
                    model.joint_names().join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// The desired trajectory (66) of the scenario's `[reference]`.
pub fn scenario_desired(s: &Scenario) -> Result<Desired, ScenarioError> {
    let (reference, rate) = match &s.reference {
        ReferenceSection::Paper {
            a,
            b,
            c,
            d,
            w_r,
            sigma,
            rate,
        } => (
            Reference::Paper(
                PaperReference::new(*a, *b, *c, *d, *w_r, *sigma)
                    .map_err(|e| model_error("reference", e))?,
            ),
            *rate,
        ),
        ReferenceSection::Ellipse {
            centre,
            radii,
            omega,
            phase,
            rate,
        } => (
            Reference::Ellipse(
                Ellipse::new(
                    Vector2::from(*centre),
                    Vector2::from(*radii),
                    *omega,
                    *phase,
                )
                .map_err(|e| model_error("reference", e))?,
            ),
            *rate,
        ),
    };
    Ok(
        DesiredTrajectory::with_rate(CachedReference::new(reference), rate)
            .map_err(|e| model_error("reference.rate", e))?
            .boxed(),
    )
}

/// The I&I options of the scenario's `[servo]` for the given form.
pub fn servo_options(s: &Scenario, form: Form) -> IiOptions {
    let t0 = &s.servo.theta0;
    IiOptions {
        gamma: s.gamma(),
        lambda_f: s.servo.lambda_f,
        form,
        theta_hat0: nalgebra::Vector4::new(t0[0], t0[1], t0[2], t0[3]),
        bias_columns: s.servo.bias_columns,
        bias_hat0: Vector2::from(s.servo.bias0),
        bias_scale: s.servo.bias_scale,
    }
}

/// rho of the scenario's `[robust.rho]` on the nominal task.
fn scenario_rho(s: &Scenario, nominal: &PlanarTask, law: NominalLaw) -> Result<Rho, ScenarioError> {
    Ok(match &s.robust.rho {
        RhoSection::Paper70 { m_bar, k } => Rho::Paper70 {
            m_bar: *m_bar,
            k: *k,
        },
        RhoSection::NormBounds {
            m_max,
            c_max,
            g_max,
            fraction,
            k_r,
        } => Rho::NormBounds {
            bounds: NormBounds {
                m_max: *m_max,
                c_max: *c_max,
                g_max: *g_max,
            },
            law,
            fraction: *fraction,
            k_r: *k_r,
        },
        RhoSection::Derived {
            fraction,
            k_r,
            margin,
            grid,
        } => {
            let options = DerivedBoundsOptions {
                sampling: BoundsSampling::Grid { per_joint: *grid },
                margin: *margin,
                range: None,
            };
            let bounds =
                derive_bounds(nominal, &options).map_err(|e| model_error("robust.rho", e))?;
            Rho::derived(&bounds, law, *fraction, *k_r)
        }
        RhoSection::PerBody { fraction, k_r } => Rho::PerBody {
            law,
            fraction: *fraction,
            k_r: *k_r,
        },
    })
}

/// The cascade controller's options from the scenario's `[servo]` and `[robust]` sections.
pub fn cascade_options(
    s: &Scenario,
    nominal: &PlanarTask,
) -> Result<CascadeOptions, ScenarioError> {
    let smoothing = match s.robust.smoothing {
        SmoothingChoice::Tanh => Smoothing::Tanh,
        SmoothingChoice::Sign => Smoothing::Sign,
        SmoothingChoice::Implicit => Smoothing::Implicit,
        SmoothingChoice::BoundaryLayer => Smoothing::BoundaryLayer,
    };
    let law = RobustLaw::new(Vector2::from(s.robust.k_d), s.robust.epsilon, smoothing)
        .map_err(|e| model_error("robust", e))?;
    let nominal_law = match s.robust.nominal {
        NominalChoice::Model => NominalLaw::Model,
        NominalChoice::Zero => NominalLaw::Zero,
    };
    let image_velocity = match s.servo.resolved_image_velocity(s.sim.mode) {
        ImageVelocityChoice::Sensor => ImageVelocity::Sensor,
        ImageVelocityChoice::Frames => ImageVelocity::Frames {
            cutoff: s.servo.image_velocity_cutoff,
        },
        ImageVelocityChoice::Model | ImageVelocityChoice::Auto => ImageVelocity::Model,
    };
    let torque_limit = if s.robot.torque_limits {
        let l = |i: usize| nominal.model().joints[i].limits.effort;
        Vector2::new(l(0), l(1))
    } else {
        Vector2::repeat(f64::INFINITY)
    };
    Ok(CascadeOptions {
        servo: servo_options(
            s,
            Form::Cascade {
                lambda: s.robust.lambda,
            },
        ),
        law,
        rho: scenario_rho(s, nominal, nominal_law)?,
        nominal: nominal_law,
        image_velocity,
        torque_limit,
        period: s.sim.mode.is_sampled().then_some(s.sim.control_period),
    })
}

impl ClosedLoop {
    /// Builds every part from a validated scenario; fails before any simulation on a URDF or
    /// joint pair that is not planar-projectable, a singular camera, or a Gamma that fails (15).
    pub fn new(s: &Scenario) -> Result<ClosedLoop, ScenarioError> {
        let (model, plant_model) = models(s)?;
        let spec = task_spec(s);
        let nominal = PlanarTask::new(&model, &spec).map_err(|e| model_error("robot", e))?;
        let plant =
            PlanarTask::new(&plant_model, &spec).map_err(|e| model_error("robot.plant_urdf", e))?;
        if nominal.active_joints() != &s.robot.active_joints {
            // The task orders its joints root first; the scenario's q0 is in the task's order.
            return Err(invalid(
                "robot.active_joints",
                format!("list them root first: {:?}", nominal.active_joints()),
            ));
        }
        let camera = scenario_camera(s)?;
        let c15 = condition15_min_eig(&camera.kp(), &s.gamma());
        if (c15 <= 0.0 || c15.is_nan()) && !s.servo.allow_condition15_failure {
            return Err(invalid(
                "servo.gamma",
                format!("fails condition (15) K_p Gamma^T + Gamma K_p^T > 0 for this camera (smallest eigenvalue {c15:.3e}); set servo.allow_condition15_failure = true to run anyway"),
            ));
        }
        let desired = scenario_desired(s)?;
        let controller = match s.servo.form {
            ServoForm::Cascade => {
                let options = cascade_options(s, &nominal)?;
                AnyController::Cascade(Box::new(
                    CascadeController::from_task(nominal, desired, options)
                        .map_err(|e| model_error("servo", e))?,
                ))
            }
            ServoForm::Kinematic => {
                let limits = |i: usize| plant.model().joints[i].limits.velocity;
                let unit = s.experiment.as_ref().map_or(1.0, |e| e.cartesian_unit);
                let options = KinematicOptions {
                    servo: servo_options(s, Form::Kinematic),
                    velocity_limit: Vector2::new(limits(0), limits(1)),
                    cartesian_unit: unit,
                };
                AnyController::Kinematic(Box::new(
                    KinematicController::from_task(nominal, desired, options)
                        .map_err(|e| model_error("servo", e))?,
                ))
            }
        };
        let velocity = s.servo.form == ServoForm::Cascade
            && s.servo.resolved_image_velocity(s.sim.mode) == ImageVelocityChoice::Sensor;
        Ok(ClosedLoop {
            plant: Plant::new(plant, s.robot.torque_limits),
            sensor: CameraSensor { camera, velocity },
            controller,
            form: s.servo.form,
            last_measurement: None,
            last_saturated: false,
        })
    }

    /// The start configuration: `robot.q0`, or the nominal model's inverse kinematics of
    /// `robot.start_point`, checked against the plant's joint limits.
    pub fn start_configuration(&self, s: &Scenario) -> Result<Vector2<f64>, ScenarioError> {
        let q0 = match (s.robot.q0, s.robot.start_point) {
            (Some(q), _) => Vector2::from(q),
            (None, Some(p)) => {
                let seed = Vector2::from(s.robot.ik_seed.unwrap_or([0.3, 1.2]));
                let nominal = match &self.controller {
                    AnyController::Cascade(c) => c.task(),
                    AnyController::Kinematic(c) => c.task(),
                };
                nominal
                    .inverse_kinematics(&Vector2::from(p), &seed)
                    .map_err(|e| model_error("robot.start_point", e))?
            }
            _ => return Err(invalid("robot", "give q0 or start_point")),
        };
        for i in 0..2 {
            let lim = self.plant.task.model().joints[i].limits;
            if q0[i] < lim.lower || q0[i] > lim.upper {
                return Err(invalid(
                    "robot.q0",
                    format!(
                        "{} = {} is outside the joint's limits [{}, {}]",
                        s.robot.active_joints[i], q0[i], lim.lower, lim.upper
                    ),
                ));
            }
        }
        Ok(q0)
    }

    /// The initial state of design.md: the controller reset on the first reading (y*_c(0) =
    /// r(0); filters at the steady state of their inputs; y_m(0) = y(0); theta-hat(0)), with
    /// the scenario's `[initial]` overrides.
    pub fn initial_state(&mut self, s: &Scenario) -> Result<[f64; STATE_DIM], ScenarioError> {
        let q0 = self.start_configuration(s)?;
        let qd0 = Vector2::from(s.robot.qd0);
        let mut x = [0.0; STATE_DIM];
        put(&mut x, Q, &q0);
        put(&mut x, QD, &qd0);
        let m = self
            .measure(0.0, &x)
            .map_err(|e| model_error("robot.q0", e))?;
        let ctrl = self.controller.as_dyn();
        ctrl.reset(&m).map_err(|e| model_error("robot.q0", e))?;
        let mut c = *ctrl.state();
        if let Some(v) = s.initial.ystar_c {
            c.ystar_c = Vector2::from(v);
        }
        if let Some(v) = s.initial.y_cf {
            c.ii.y_cf = Vector2::from(v);
        }
        if let Some(v) = s.initial.ystar_cf {
            c.ii.ystar_cf = Vector2::from(v);
        }
        if let Some(v) = s.initial.y_m {
            c.y_m = Vector2::from(v);
        }
        ctrl.set_state(c);
        x[CONTROLLER..].copy_from_slice(&c.to_array());
        Ok(x)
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
        let (y, _) = self.plant.end_effector(&get(x, Q), &Vector2::zeros())?;
        Ok(self.sensor.camera.project(&y))
    }

    /// dx/dt at `(t, x)` in continuous time: the controller sees the live measurement.
    pub fn derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), LoopError> {
        let m = self.measure(t, x)?;
        let c = ControllerState::from_slice(&x[CONTROLLER..]);
        let ctrl = self.controller.as_dyn();
        let command = ctrl.output(&c, &m)?;
        let dc = ctrl.derivatives(&c, &m)?;
        let saturated = ctrl.diagnostics().saturated;
        self.last_saturated = self.plant.derivatives(x, &command, dx)? || saturated;
        dx[CONTROLLER..].copy_from_slice(&dc.to_array());
        self.last_measurement = Some(m);
        Ok(())
    }

    /// Whether continuous runs integrate in sliding coordinates (the cascade form; see
    /// [`ClosedLoop::to_sliding`]).
    pub fn uses_sliding_coordinates(&self) -> bool {
        self.form == ServoForm::Cascade
    }

    fn cascade(&mut self) -> &mut CascadeController {
        match &mut self.controller {
            AnyController::Cascade(c) => c,
            AnyController::Kinematic(_) => unreachable!("sliding coordinates are the cascade's"),
        }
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
        let s = self.cascade().sliding_variable(&c, &m)?;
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
            .cascade()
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
        let s_dot = self.cascade().sliding_rate(&c, &m, &qdd, &y_c_dot)?;
        put(dz, QD, &s_dot);
        Ok(())
    }

    /// Signals at `(t, x)` in continuous time (live measurement; evaluates the controller's
    /// output there).
    pub fn signals(&mut self, t: f64, x: &[f64]) -> Result<Signals, LoopError> {
        let m = self.measure(t, x)?;
        let c = ControllerState::from_slice(&x[CONTROLLER..]);
        let ctrl = self.controller.as_dyn();
        let command = ctrl.output(&c, &m)?;
        let mut dx = [0.0; STATE_DIM];
        let saturated = self.plant.derivatives(x, &command, &mut dx)?;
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
        let tau = match command {
            Command::Torque(t) => {
                let e = self.plant.effort;
                Vector2::new(t.x.clamp(-e.x, e.x), t.y.clamp(-e.y, e.y))
            }
            Command::JointVelocity(_) => Vector2::zeros(),
        };
        let qd_shown = match command {
            Command::Torque(_) => qd,
            Command::JointVelocity(v) => {
                let l = self.plant.velocity_limit;
                Vector2::new(v.x.clamp(-l.x, l.x), v.y.clamp(-l.y, l.y))
            }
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
        match &self.controller {
            AnyController::Cascade(c) => c.task(),
            AnyController::Kinematic(c) => c.task(),
        }
    }

    /// theta^* for this camera (vec(-K_p^-1), extended by the bias ideal with bias columns):
    /// the truth, for the summary (the controller never sees it).
    pub fn theta_star(&self) -> Vec<f64> {
        let cam = &self.sensor.camera;
        let p = self
            .controller
            .servo()
            .ideal_parameters(&cam.kp(), &cam.yc0());
        match p {
            Ok(p) => p.as_slice()[..self.n_params()].to_vec(),
            Err(_) => cam.theta_star().as_slice().to_vec(),
        }
    }

    /// States that never change in this loop (for the integrator's Jacobian): the bias
    /// parameters without bias columns, y_m of the kinematic law, the image-velocity filter
    /// unless the controller uses it.
    pub fn frozen_states(&self, s: &Scenario) -> [bool; STATE_DIM] {
        let mut frozen = [false; STATE_DIM];
        if self.n_params() == 4 {
            frozen[THETA_BIAS] = true;
            frozen[THETA_BIAS + 1] = true;
        }
        if self.form == ServoForm::Kinematic {
            frozen[CONTROLLER + ControllerState::Y_M] = true;
            frozen[CONTROLLER + ControllerState::Y_M + 1] = true;
        }
        let frames = self.form == ServoForm::Cascade
            && s.servo.resolved_image_velocity(s.sim.mode) == ImageVelocityChoice::Frames;
        if !frames {
            frozen[CONTROLLER + ControllerState::FILTER] = true;
            frozen[CONTROLLER + ControllerState::FILTER + 1] = true;
        }
        frozen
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
