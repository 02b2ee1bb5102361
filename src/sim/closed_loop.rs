//! The closed loop of Section IV as one continuous-time system: plant (the URDF model's forward
//! dynamics on the two active joints), camera (1), desired trajectory (66), I&I servo
//! (41)-(46) or (24), reference model (26) and the robust law (28), (31)/(69).
//!
//! State layout (`STATE_DIM` numbers): `q` (2), `qd` (2), `y*_c` (2), `y_cf` (2), `y*_cf` (2),
//! `theta-hat` (6; the last two are the bias parameters, zero without bias columns), `y_m` (2).

use nalgebra::{Matrix2, Vector2};

use super::scenario::{invalid, ReferenceSection, RhoSection, Scenario, ScenarioError, ServoForm};
use crate::control::{
    condition15_min_eig, DesiredTrajectory, Ellipse, Form, IiOptions, IiServo, IiState,
    Measurement, MeasurementRates, PaperReference, ReferenceModel, ReferenceSignal, RobustLaw,
    Smoothing,
};
use crate::task::{
    derive_bounds, BoundsSampling, DerivedBoundsOptions, NominalLaw, NormBounds, PlanarTask,
    PlanarTaskSpec, Rho, RhoInputs, SingularityMeasure, TaskError, TaskWorkspace,
};
use crate::vision::Camera;
use crate::Model;

pub const STATE_DIM: usize = 18;
const Q: usize = 0;
const QD: usize = 2;
const YSTAR: usize = 4;
const YCF: usize = 6;
const YSTARCF: usize = 8;
const THETA: usize = 10;
/// The two bias parameters of theta-hat (constant without bias columns).
pub const THETA_BIAS: usize = THETA + 4;
const YM: usize = 16;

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
/// about 17 times at one `t`, and r(t) of (67)-(68) is four sines and cosines each time.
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

/// What the controller holds between samples in the sampled-data mode (zero-order hold).
#[derive(Clone, Copy, Debug)]
pub struct Held {
    /// The last camera measurement the controller received.
    pub y_c: Vector2<f64>,
    /// The command applied to the plant: joint torques (cascade) or joint velocities (kinematic).
    pub command: Vector2<f64>,
    /// v_r (cascade) held for the reference model (26).
    pub v_r: Vector2<f64>,
}

/// Every signal at one instant (what the records and the summary are made of).
#[derive(Clone, Copy, Debug, Default)]
pub struct Signals {
    pub y: Vector2<f64>,
    pub y_c: Vector2<f64>,
    pub ystar_c: Vector2<f64>,
    pub e_c: Vector2<f64>,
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
    #[error(transparent)]
    StepUnderflow(#[from] super::rodas::StepUnderflow),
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

/// The assembled closed loop of a scenario.
pub struct ClosedLoop {
    pub nominal: PlanarTask,
    pub plant: PlanarTask,
    nominal_ws: TaskWorkspace,
    plant_ws: TaskWorkspace,
    pub camera: Camera,
    pub servo: IiServo,
    pub desired: DesiredTrajectory<CachedReference>,
    pub reference_model: ReferenceModel,
    pub law: RobustLaw,
    pub rho: Rho,
    pub nominal_law: NominalLaw,
    pub form: ServoForm,
    /// Effort and velocity limits of the plant's active joints (infinite when off).
    pub effort: Vector2<f64>,
    pub velocity_limit: Vector2<f64>,
    /// (q, qd) at which `nominal_ws.state` is current: the integrator's Jacobian perturbs the
    /// controller's states 14 times out of 18 at a fixed (q, qd), and the task terms are most of
    /// an evaluation.
    nominal_at: Option<[f64; 4]>,
    /// (q, qd) at which the plant's `plant_m`, `plant_nle` are current: then the plant's
    /// acceleration under any torque is one 2 x 2 solve, M qdd = tau - (C qd + G).
    plant_at: Option<[f64; 4]>,
    plant_m: Matrix2<f64>,
    plant_nle: Vector2<f64>,
    /// dv_r/dt of the last cascade command (for ds/dt in sliding coordinates).
    last_v_r_dot: Vector2<f64>,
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

impl ClosedLoop {
    /// Builds every piece from a validated scenario; fails before any simulation on a URDF or
    /// joint pair that is not planar-projectable, a singular camera, or a Gamma that fails (15).
    pub fn new(s: &Scenario) -> Result<ClosedLoop, ScenarioError> {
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
        let spec = task_spec(s);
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
        let camera = match (s.camera.kp, s.camera.phi, s.camera.h) {
            (None, None, None) if s.camera.pinhole.is_some() => {
                let (kp, yc0) = s.camera.pinhole.as_ref().expect("checked").kp_and_bias();
                Camera::from_matrix(kp, yc0)
            }
            (Some(kp), _, _) => Camera::from_matrix(
                Matrix2::new(kp[0][0], kp[0][1], kp[1][0], kp[1][1]),
                Vector2::from(s.camera.yc0),
            ),
            (None, Some(phi), Some(h)) => Camera::from_rotation_and_discrepancy(phi, h)
                .and_then(|c| c.with_bias(Vector2::from(s.camera.yc0))),
            _ => unreachable!("validated"),
        }
        .map_err(|e| model_error("camera", e))?;
        let gamma = s.gamma();
        let c15 = condition15_min_eig(&camera.kp(), &gamma);
        if (c15 <= 0.0 || c15.is_nan()) && !s.servo.allow_condition15_failure {
            return Err(invalid(
                "servo.gamma",
                format!("fails condition (15) K_p Gamma^T + Gamma K_p^T > 0 for this camera (smallest eigenvalue {c15:.3e}); set servo.allow_condition15_failure = true to run anyway"),
            ));
        }
        let form = match s.servo.form {
            ServoForm::Cascade => Form::Cascade {
                lambda: s.robust.lambda,
            },
            ServoForm::Kinematic => Form::Kinematic,
        };
        let t0 = &s.servo.theta0;
        let servo = IiServo::new(IiOptions {
            gamma,
            lambda_f: s.servo.lambda_f,
            form,
            theta_hat0: nalgebra::Vector4::new(t0[0], t0[1], t0[2], t0[3]),
            bias_columns: s.servo.bias_columns,
            bias_hat0: Vector2::from(s.servo.bias0),
            bias_scale: s.servo.bias_scale,
        })
        .map_err(|e| model_error("servo", e))?;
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
        let desired = DesiredTrajectory::with_rate(CachedReference::new(reference), rate)
            .map_err(|e| model_error("reference.rate", e))?;
        let reference_model =
            ReferenceModel::new(s.robust.lambda).map_err(|e| model_error("robust.lambda", e))?;
        let smoothing = match s.robust.smoothing.as_str() {
            "tanh" => Smoothing::Tanh,
            "sign" => Smoothing::Sign,
            _ => Smoothing::BoundaryLayer,
        };
        let law = RobustLaw::new(Vector2::from(s.robust.k_d), s.robust.epsilon, smoothing)
            .map_err(|e| model_error("robust", e))?;
        let nominal_law = if s.robust.nominal == "model" {
            NominalLaw::Model
        } else {
            NominalLaw::Zero
        };
        let rho = match &s.robust.rho {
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
                law: nominal_law,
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
                    derive_bounds(&nominal, &options).map_err(|e| model_error("robust.rho", e))?;
                Rho::derived(&bounds, nominal_law, *fraction, *k_r)
            }
            RhoSection::PerBody { fraction, k_r } => Rho::PerBody {
                law: nominal_law,
                fraction: *fraction,
                k_r: *k_r,
            },
        };
        let limits = |i: usize| plant.model().joints[i].limits;
        let effort = if s.robot.torque_limits {
            Vector2::new(limits(0).effort, limits(1).effort)
        } else {
            Vector2::repeat(f64::INFINITY)
        };
        let velocity_limit = Vector2::new(limits(0).velocity, limits(1).velocity);
        let mut nominal_ws = nominal.workspace();
        nominal_ws.per_body_terms = matches!(rho, Rho::PerBody { .. });
        // rho of (70) and of the norm bounds read only kinematic terms; F^ = 0 reads none.
        nominal_ws.dynamics_terms =
            nominal_ws.per_body_terms || matches!(nominal_law, NominalLaw::Model);
        let mut plant_ws = plant.workspace();
        plant_ws.per_body_terms = false;
        Ok(ClosedLoop {
            nominal_ws,
            plant_ws,
            nominal,
            plant,
            camera,
            servo,
            desired,
            reference_model,
            law,
            rho,
            nominal_law,
            form: s.servo.form,
            effort,
            velocity_limit,
            nominal_at: None,
            plant_at: None,
            plant_m: Matrix2::identity(),
            plant_nle: Vector2::zeros(),
            last_v_r_dot: Vector2::zeros(),
            last_saturated: false,
        })
    }

    /// The initial state of design.md: joint velocities from the scenario (default zero);
    /// y*_c(0) = r(0); filters at the steady state of their inputs; y_m(0) = y(0); theta-hat(0).
    pub fn initial_state(&mut self, s: &Scenario) -> Result<[f64; STATE_DIM], ScenarioError> {
        let q0 = match (s.robot.q0, s.robot.start_point) {
            (Some(q), _) => Vector2::from(q),
            (None, Some(p)) => {
                let seed = Vector2::from(s.robot.ik_seed.unwrap_or([0.3, 1.2]));
                self.nominal
                    .inverse_kinematics(&Vector2::from(p), &seed)
                    .map_err(|e| model_error("robot.start_point", e))?
            }
            _ => unreachable!("validated"),
        };
        for i in 0..2 {
            let lim = self.plant.model().joints[i].limits;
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
        let qd0 = Vector2::from(s.robot.qd0);
        let st = self
            .nominal
            .evaluate(&mut self.nominal_ws, &q0, &qd0)
            .map_err(|e| model_error("robot.q0", e))?;
        let y0 = st.y;
        let y_c0 = self.camera.project(&y0);
        let ystar0 = s
            .initial
            .ystar_c
            .map(Vector2::from)
            .unwrap_or_else(|| self.desired.initial_state(0.0));
        let mut ii = self.servo.initial_state(&y_c0, &ystar0);
        if let Some(v) = s.initial.y_cf {
            ii.y_cf = Vector2::from(v);
        }
        if let Some(v) = s.initial.ystar_cf {
            ii.ystar_cf = Vector2::from(v);
        }
        let y_m0 = s.initial.y_m.map(Vector2::from).unwrap_or(y0);
        let mut x = [0.0; STATE_DIM];
        put(&mut x, Q, &q0);
        put(&mut x, QD, &qd0);
        put(&mut x, YSTAR, &ystar0);
        put(&mut x, YCF, &ii.y_cf);
        put(&mut x, YSTARCF, &ii.ystar_cf);
        x[THETA..THETA + 6].copy_from_slice(ii.theta_hat.as_slice());
        put(&mut x, YM, &y_m0);
        Ok(x)
    }

    /// The controller's output at state `x`: the command to the plant (torques for the cascade,
    /// joint velocities for the kinematic law) and v_r (or v), from the measurement `y_c`.
    pub fn command(
        &mut self,
        t: f64,
        x: &[f64],
        y_c: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>, Signals), LoopError> {
        let mut sig = Signals::default();
        let (q, qd) = (get(x, Q), get(x, QD));
        self.evaluate_nominal(&q, &qd)?;
        let st = &self.nominal_ws.state;
        let ystar = get(x, YSTAR);
        let desired = self.desired.eval(t, &ystar);
        let ii = ii_state(x);
        let m = Measurement {
            y_c: *y_c,
            ystar_c: desired.y,
            ystar_c_dot: desired.y_dot,
        };
        let v = self.servo.output(&ii, &m);
        sig.y = st.y;
        sig.y_c = *y_c;
        sig.ystar_c = desired.y;
        sig.e_c = y_c - desired.y;
        sig.v = v;
        sig.theta = ii.theta_hat;
        sig.q = q;
        sig.qd = qd;
        sig.det_j = st.det_j;
        match self.form {
            ServoForm::Kinematic => {
                // A velocity-controlled robot: the Cartesian command through the inverse Jacobian.
                let mut qd_cmd = st.j_inv * v;
                for i in 0..2 {
                    let l = self.velocity_limit[i];
                    if qd_cmd[i].abs() > l {
                        qd_cmd[i] = qd_cmd[i].clamp(-l, l);
                        sig.saturated = true;
                    }
                }
                sig.qd = qd_cmd;
                Ok((qd_cmd, v, sig))
            }
            ServoForm::Cascade => {
                // dv_r/dt from the closed loop: dy_c/dt = K_p dy/dt (the image velocity).
                let rates = MeasurementRates {
                    y_c_dot: self.camera.project_velocity(&st.yd),
                    ystar_c_ddot: desired.y_ddot,
                };
                let v_r_dot = self.servo.output_rate(&ii, &m, &rates);
                self.last_v_r_dot = v_r_dot;
                let y_m = get(x, YM);
                let sl = self
                    .reference_model
                    .sliding(&st.y, &st.yd, &y_m, &v, &v_r_dot);
                let rho = self.rho.evaluate(&RhoInputs {
                    state: st,
                    yd_r: sl.yr_dot,
                    ydd_r: sl.yr_ddot,
                });
                let f_hat = match self.nominal_law {
                    NominalLaw::Zero => Vector2::zeros(),
                    NominalLaw::Model => st.h * sl.yr_ddot + st.d * sl.yr_dot + st.w,
                };
                let force = self.law.force(&f_hat, &sl.s, rho);
                let mut tau = st.force_to_torque(&force);
                for i in 0..2 {
                    let l = self.effort[i];
                    if tau[i].abs() > l {
                        tau[i] = tau[i].clamp(-l, l);
                        sig.saturated = true;
                    }
                    if qd[i].abs() >= self.velocity_limit[i] {
                        sig.saturated = true;
                    }
                }
                self.last_saturated = sig.saturated;
                sig.s = sl.s;
                sig.rho = rho;
                sig.force = force;
                sig.tau = tau;
                Ok((tau, v, sig))
            }
        }
    }

    /// The image measurement at state `x` (the true projection; faults are the runner's).
    pub fn measure(&mut self, x: &[f64]) -> Result<Vector2<f64>, LoopError> {
        let q = get(x, Q);
        let y = if at_q(self.nominal_at, &q) {
            self.nominal_ws.state.y
        } else {
            self.nominal.position(&mut self.nominal_ws, &q)?
        };
        Ok(self.camera.project(&y))
    }

    /// Brings `nominal_ws.state` to `(q, qd)` unless it is there already.
    fn evaluate_nominal(&mut self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Result<(), LoopError> {
        let key = [q.x, q.y, qd.x, qd.y];
        if self.nominal_at != Some(key) {
            self.nominal_at = None;
            self.nominal.evaluate(&mut self.nominal_ws, q, qd)?;
            self.nominal_at = Some(key);
        }
        Ok(())
    }

    /// The plant's joint accelerations under `tau`: M qdd = tau - (C qd + G) of the plant's
    /// reduced model, with M and C qd + G cached per (q, qd).
    fn plant_acceleration(
        &mut self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, LoopError> {
        if !tau.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        let key = [q.x, q.y, qd.x, qd.y];
        if self.plant_at != Some(key) {
            let (model, data) = (self.plant.model(), &mut self.plant_ws.data);
            // M depends on q alone: the integrator's Jacobian moves qd at a fixed q.
            let same_q = at_q(self.plant_at, q);
            self.plant_at = None;
            if !same_q {
                let m =
                    crate::algorithms::crba(model, data, q.as_slice()).map_err(TaskError::from)?;
                self.plant_m = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
            }
            let h = crate::algorithms::nonlinear_effects(model, data, q.as_slice(), qd.as_slice())
                .map_err(TaskError::from)?;
            self.plant_nle = Vector2::new(h[0], h[1]);
            self.plant_at = Some(key);
        }
        // M is symmetric positive definite: the 2 x 2 inverse by its adjugate.
        let m = &self.plant_m;
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        let r = tau - self.plant_nle;
        Ok(Vector2::new(
            m[(1, 1)] * r.x - m[(0, 1)] * r.y,
            m[(0, 0)] * r.y - m[(1, 0)] * r.x,
        ) / det)
    }

    /// dx/dt at `(t, x)`. Continuous mode (`held = None`): the controller sees the live
    /// measurement. Sampled mode: the command, v_r and the measurement are those held.
    pub fn derivatives(
        &mut self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        held: Option<&Held>,
    ) -> Result<(), LoopError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(LoopError::NonFinite);
        }
        let (q, qd) = (get(x, Q), get(x, QD));
        let (command, v, y_c) = match held {
            Some(h) => (h.command, h.v_r, h.y_c),
            None => {
                let y_c = self.live_measurement(x)?;
                let (c, v, _) = self.command(t, x, &y_c)?;
                (c, v, y_c)
            }
        };
        // The plant: the URDF dynamics under torques, or Section II-A's velocity-controlled robot
        // (joint velocities equal to the command, so dy/dt = v up to saturation).
        match self.form {
            ServoForm::Cascade => {
                let mut qdd = self.plant_acceleration(&q, &qd, &command)?;
                // The URDF velocity limit as a hard stop in the plant: at the limit, no further
                // acceleration outwards.
                for i in 0..2 {
                    let l = self.velocity_limit[i];
                    if (qd[i] >= l && qdd[i] > 0.0) || (qd[i] <= -l && qdd[i] < 0.0) {
                        qdd[i] = 0.0;
                    }
                }
                put(dx, Q, &qd);
                put(dx, QD, &qdd);
            }
            ServoForm::Kinematic => {
                put(dx, Q, &command);
                put(dx, QD, &Vector2::zeros());
            }
        }
        // The desired trajectory (66) and the I&I filters and adaptation.
        let ystar = get(x, YSTAR);
        let desired = self.desired.eval(t, &ystar);
        // (66): dy*_c/dt is the sample's y_dot.
        put(dx, YSTAR, &desired.y_dot);
        let m = Measurement {
            y_c,
            ystar_c: desired.y,
            ystar_c_dot: desired.y_dot,
        };
        let d = self.servo.derivatives(&ii_state(x), &m);
        put(dx, YCF, &d.y_cf);
        put(dx, YSTARCF, &d.ystar_cf);
        dx[THETA..THETA + 6].copy_from_slice(d.theta_hat.as_slice());
        // The reference model (26).
        let ym_dot = match self.form {
            ServoForm::Cascade => self.reference_model.derivative(&get(x, YM), &v),
            ServoForm::Kinematic => Vector2::zeros(),
        };
        put(dx, YM, &ym_dot);
        Ok(())
    }

    /// Whether continuous runs integrate in sliding coordinates (the cascade form; see
    /// [`ClosedLoop::to_sliding`]).
    pub fn uses_sliding_coordinates(&self) -> bool {
        self.form == ServoForm::Cascade
    }

    /// The cascade's integration coordinates: the state with the joint velocities replaced by
    /// the sliding variable s = dy/dt + lambda y - v_r of (28) (the reference model's y_m
    /// cancels from s).
    ///
    /// Why: inside the boundary layer the law (69) makes s an almost algebraic variable, about
    /// epsilon F / rho (1e-7 here against joint velocities of order 1), and the torque is rho /
    /// epsilon times it. A tolerance on qd cannot see an error in s that is the whole torque; a
    /// tolerance on s can, and the error of the slow motion stays measured by q and the filters.
    pub fn to_sliding(&mut self, t: f64, x: &[f64]) -> Result<[f64; STATE_DIM], LoopError> {
        let (q, qd) = (get(x, Q), get(x, QD));
        let v_r = self.kinematics_and_servo(t, x, &q)?;
        let st = &self.nominal_ws.state;
        let s = st.j * qd + st.y * self.reference_model.lambda() - v_r;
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
        let v_r = self.kinematics_and_servo(t, z, &q)?;
        let st = &self.nominal_ws.state;
        let qd = st.j_inv * (get(z, QD) - st.y * self.reference_model.lambda() + v_r);
        let mut x = [0.0; STATE_DIM];
        x.copy_from_slice(z);
        put(&mut x, QD, &qd);
        Ok(x)
    }

    /// dz/dt in sliding coordinates: that of the state, with ds/dt = J qdd + dJ/dt qd +
    /// lambda dy/dt - dv_r/dt in place of qdd. With `leave_on_saturation`, a command clipped at
    /// a limit fails with [`LoopError::SaturatedInSlidingCoordinates`].
    pub fn sliding_derivatives(
        &mut self,
        t: f64,
        z: &[f64],
        dz: &mut [f64],
        leave_on_saturation: bool,
    ) -> Result<(), LoopError> {
        let x = self.from_sliding(t, z)?;
        self.derivatives(t, &x, dz, None)?;
        if leave_on_saturation && self.last_saturated {
            return Err(LoopError::SaturatedInSlidingCoordinates);
        }
        let st = &self.nominal_ws.state;
        let qdd = get(dz, QD);
        let s_dot = st.j * qdd + st.jdot * st.qd + st.yd * self.reference_model.lambda()
            - self.last_v_r_dot;
        put(dz, QD, &s_dot);
        Ok(())
    }

    /// v_r of the servo at `(t, x)`, leaving the task terms at `q` in `nominal_ws` (v_r reads
    /// the measurement, never qd).
    fn kinematics_and_servo(
        &mut self,
        t: f64,
        x: &[f64],
        q: &Vector2<f64>,
    ) -> Result<Vector2<f64>, LoopError> {
        if !at_q(self.nominal_at, q) {
            // y, J and J^-1 depend on q alone: no dynamics here, the derivative that follows
            // evaluates them at (q, qd).
            self.nominal_at = None;
            self.nominal
                .evaluate_kinematics(&mut self.nominal_ws, q, &Vector2::zeros())?;
        }
        let y = self.nominal_ws.state.y;
        let desired = self.desired.eval(t, &get(x, YSTAR));
        let m = Measurement {
            y_c: self.camera.project(&y),
            ystar_c: desired.y,
            ystar_c_dot: desired.y_dot,
        };
        Ok(self.servo.output(&ii_state(x), &m))
    }

    /// Signals at `(t, x)` as the controller sees them (live measurement).
    pub fn signals(&mut self, t: f64, x: &[f64]) -> Result<Signals, LoopError> {
        let y_c = self.live_measurement(x)?;
        Ok(self.command(t, x, &y_c)?.2)
    }

    /// The continuous mode's measurement: the task terms at (q, qd), which the command needs
    /// next anyway, and the projection of their y.
    fn live_measurement(&mut self, x: &[f64]) -> Result<Vector2<f64>, LoopError> {
        self.evaluate_nominal(&get(x, Q), &get(x, QD))?;
        Ok(self.camera.project(&self.nominal_ws.state.y))
    }

    /// The number of adapted parameters (4, or 6 with bias columns).
    pub fn n_params(&self) -> usize {
        self.servo.n_params()
    }

    /// theta^* for this camera (vec(-K_p^-1), extended by the bias ideal with bias columns).
    pub fn theta_star(&self) -> Vec<f64> {
        let p = self
            .servo
            .ideal_parameters(&self.camera.kp(), &self.camera.yc0());
        match p {
            Ok(p) => p.as_slice()[..self.n_params()].to_vec(),
            Err(_) => self.camera.theta_star().as_slice().to_vec(),
        }
    }
}

/// Whether a (q, qd) cache key is at `q` (whatever its qd).
#[inline]
fn at_q(key: Option<[f64; 4]>, q: &Vector2<f64>) -> bool {
    matches!(key, Some(k) if k[0] == q.x && k[1] == q.y)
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

fn ii_state(x: &[f64]) -> IiState {
    IiState {
        y_cf: get(x, YCF),
        ystar_cf: get(x, YSTARCF),
        theta_hat: nalgebra::SVector::<f64, 6>::from_column_slice(&x[THETA..THETA + 6]),
    }
}
