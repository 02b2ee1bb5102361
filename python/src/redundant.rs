//! `RedundantCascade`: the cascade on a redundant arm (issue 37), and `RedundantKinematic`, the
//! kinematic law on a redundant velocity-controlled arm, in their continuous forms. Not
//! sampled controller objects (`reset`/`update` on a two-joint `Measurement`): the caller
//! integrates the controller's 16 states with its plant, as the Rust
//! `iivs::control::RedundantCascade` and `RedundantKinematic` are used.

use std::sync::{Mutex, MutexGuard, PoisonError};

use iivs::control::{
    Form, Frame, IiOptions, PostureLaw, RedundantCascade, RedundantKinematic, RedundantOptions,
    RhoTerms, RobustLaw, Smoothing, VisualState,
};
use iivs::nalgebra::{Vector2, Vector4};
use iivs::sim::redundant::{RedundantController, RedundantPlan};
use iivs::sim::scenario::AnyScenario;
use iivs::task::NominalLaw;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{dvec, vec2, vector_out, Arg};
use crate::control::{desired, frame_options, frame_options_dict, gamma};
use crate::errors;
use crate::task::PyPlanarTask;

/// The cascade of Section IV on a redundant arm: the I&I servo (41)-(46), the reference model
/// (26), the sliding-mode law (31)/(69) on Khatib's task dynamics, and the torques
/// tau = J^T F + N^T tau_0 with tau_0 a null-space posture law (joint damping, attraction to the
/// rest posture, springs near the joint limits). Continuous form: the caller integrates the
/// controller's state x (16 numbers, from initial_state, rates from derivatives) with its plant
/// and applies torque(t, x, q, qd, y_c).
#[pyclass(name = "RedundantCascade", module = "iivs")]
pub struct PyRedundantCascade {
    inner: Mutex<RedundantCascade>,
}

impl PyRedundantCascade {
    fn get(&self) -> MutexGuard<'_, RedundantCascade> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The posture law's keyword arguments.
struct Posture<'a, 'py> {
    rest: Option<&'a Bound<'py, PyAny>>,
    stiffness: f64,
    damping: f64,
    limit_margin: f64,
    limit_gain: f64,
}

impl Posture<'_, '_> {
    /// The law on `task` (rest: given, else the middle of the joints' ranges), with springs
    /// near the URDF limits.
    fn build(&self, task: &iivs::task::RedundantTask) -> PyResult<PostureLaw> {
        let k = task.k();
        let rest = match self.rest {
            Some(r) => dvec(r, "rest", k)?,
            None => {
                let mut r = iivs::nalgebra::DVector::zeros(k);
                for i in 0..k {
                    let (lo, hi) = task.joint_range(i).map_err(errors::task)?;
                    r[i] = 0.5 * (lo + hi);
                }
                r
            }
        };
        let limits = (0..k).map(|i| task.limits(i)).collect();
        PostureLaw::new(rest, self.stiffness, self.damping)
            .and_then(|p| p.with_limits(limits, self.limit_margin, self.limit_gain))
            .map_err(|e| errors::controller(e.into()))
    }
}

/// The I&I servo's options of both redundant laws: Section V's, with the given Gamma (default
/// Section V's), lambda_f, form and theta-hat(0) (default Section V's).
fn servo_options(
    gamma: Option<&Bound<'_, PyAny>>,
    lambda_f: f64,
    form: Form,
    theta_hat0: Option<&Bound<'_, PyAny>>,
) -> PyResult<IiOptions> {
    let base = IiOptions::paper_section_v();
    Ok(IiOptions {
        gamma: match gamma {
            Some(g) => self::gamma(g)?,
            None => base.gamma,
        },
        lambda_f,
        form,
        theta_hat0: match theta_hat0 {
            Some(t) => {
                let a = Arg::new(t, "theta_hat0")?;
                let v = a.vector_of(4)?;
                Vector4::new(v[0], v[1], v[2], v[3])
            }
            None => base.theta_hat0,
        },
        ..base
    })
}

fn state_of(x: &Bound<'_, PyAny>) -> PyResult<VisualState> {
    let a = Arg::new(x, "x")?;
    let v = a.vector_of(VisualState::DIM)?;
    Ok(VisualState::from_slice(&v))
}

#[pymethods]
impl PyRedundantCascade {
    /// RedundantCascade(task, reference=None, *, gamma=(8e-3, 1e-2), lambda_f=10.0,
    ///     lambda_=1.0, theta_hat0=(-1.5, 0.001, -0.008, -2.5), k_d=(5.0, 5.0), epsilon=1e-2,
    ///     smoothing="boundary_layer", nominal="model", fraction=0.25, k_r=0.1, rest=None,
    ///     posture_stiffness=10.0, posture_damping=2.0, limit_margin=0.2, limit_gain=50.0,
    ///     period=None, implicit_alpha=1.0)
    ///
    /// `task`: a redundant PlanarTask (three or more joints, or PlanarTask.redundant), the
    /// controller's nominal model. `reference` as for CascadeController. `smoothing`:
    /// "boundary_layer", "tanh" or "implicit" (the sampled form's only, with `period` in s and
    /// `implicit_alpha` in (0, 1]: the implicit law on Lambda-hat). `nominal`: F-hat,
    /// "model" (Lambda-hat ydd_r + mu-hat + p-hat, and G-hat's null-space part in tau_0) or
    /// "zero". rho of (32) bounds plants whose links are the URDF's scaled within `fraction`
    /// (in [0, 1)), plus `k_r`. `rest`: the rest posture (k angles; default the middle of the
    /// joints' ranges); stiffness N m/rad, damping N m s/rad, springs of `limit_gain` N m/rad
    /// within `limit_margin` rad of each limit.
    #[new]
    #[pyo3(signature = (task, reference=None, *, gamma=None, lambda_f=10.0, lambda_=1.0,
                        theta_hat0=None, k_d=None, epsilon=1e-2, smoothing="boundary_layer",
                        nominal="model", fraction=0.25, k_r=0.1, rest=None,
                        posture_stiffness=10.0, posture_damping=2.0, limit_margin=0.2,
                        limit_gain=50.0, period=None, implicit_alpha=1.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        task: &PyPlanarTask,
        reference: Option<&Bound<'_, PyAny>>,
        gamma: Option<&Bound<'_, PyAny>>,
        lambda_f: f64,
        lambda_: f64,
        theta_hat0: Option<&Bound<'_, PyAny>>,
        k_d: Option<&Bound<'_, PyAny>>,
        epsilon: f64,
        smoothing: &str,
        nominal: &str,
        fraction: f64,
        k_r: f64,
        rest: Option<&Bound<'_, PyAny>>,
        posture_stiffness: f64,
        posture_damping: f64,
        limit_margin: f64,
        limit_gain: f64,
        period: Option<f64>,
        implicit_alpha: f64,
    ) -> PyResult<Self> {
        let task = task.redundant_task("RedundantCascade")?.clone();
        let servo = servo_options(
            gamma,
            lambda_f,
            Form::Cascade { lambda: lambda_ },
            theta_hat0,
        )?;
        let smoothing = match smoothing {
            "boundary_layer" => Smoothing::BoundaryLayer,
            "tanh" => Smoothing::Tanh,
            "implicit" => Smoothing::Implicit,
            other => {
                return Err(errors::value(format!(
                    "unknown smoothing '{other}' (boundary_layer, tanh, implicit)"
                )))
            }
        };
        let nominal = match nominal {
            "zero" => NominalLaw::Zero,
            "model" => NominalLaw::Model,
            other => {
                return Err(errors::value(format!(
                    "unknown nominal '{other}' (zero, model)"
                )))
            }
        };
        let k_d = match k_d {
            Some(x) => vec2(x, "k_d")?,
            None => Vector2::new(5.0, 5.0),
        };
        let law = RobustLaw::new(k_d, epsilon, smoothing)
            .and_then(|l| l.with_implicit_alpha(implicit_alpha))
            .map_err(|e| errors::controller(e.into()))?;
        let options = RedundantOptions {
            servo,
            law,
            nominal,
            fraction,
            k_r,
            terms: RhoTerms::Runtime,
            period,
        };
        let posture = Posture {
            rest,
            stiffness: posture_stiffness,
            damping: posture_damping,
            limit_margin,
            limit_gain,
        }
        .build(&task)?;
        let c = RedundantCascade::new(task, desired(reference)?, options, posture)
            .map_err(errors::controller)?;
        Ok(Self {
            inner: Mutex::new(c),
        })
    }

    /// The controller exactly as `simulate(scenario, overrides)` builds it for a scenario of
    /// three to six joints with servo.form = "cascade" (its nominal task, gains, rho, posture
    /// law, desired trajectory, and with sim.mode = "sampled" its period); a two-joint or
    /// kinematic scenario raises ValueError naming the class that runs it. Not yet reset.
    #[staticmethod]
    #[pyo3(signature = (scenario=None, overrides=None))]
    fn from_scenario(
        scenario: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        match scenario_controller(scenario, overrides)? {
            RedundantController::Cascade(c) => Ok(Self {
                inner: Mutex::new(*c),
            }),
            RedundantController::Kinematic(_) => Err(errors::value(
                "the scenario's servo.form is \"kinematic\": use RedundantKinematic.from_scenario",
            )),
        }
    }

    /// The number of the controller's states (16: y*_c, the I&I states, y_m, the image filter).
    #[getter]
    fn n_states(&self) -> usize {
        VisualState::DIM
    }

    /// The nominal task (a copy).
    #[getter]
    fn task(&self) -> PyPlanarTask {
        PyPlanarTask::wrap_redundant(self.get().task().clone())
    }

    /// The rest posture of the null-space law.
    #[getter]
    fn rest<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.get().posture().rest().as_slice())
    }

    /// The default state at time t for the first image point y_c, the end link at y
    /// (y*_c = r(t), the filters at their inputs, y_m = y, theta-hat(0)).
    fn initial_state<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        y_c: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = self
            .get()
            .initial_state(t, &vec2(y_c, "y_c")?, &vec2(y, "y")?);
        Ok(vector_out(py, &x.to_array()))
    }

    /// dx/dt at time t, state x and image point y_c: (66), (4), (11), (43) and (26).
    fn derivatives<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        y_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dx = self.get().derivatives(t, &state_of(x)?, &vec2(y_c, "y_c")?);
        Ok(vector_out(py, &dx.to_array()))
    }

    /// The joint torques tau = J^T F + N^T tau_0 at time t, state x, joint reading (q, qd) and
    /// image point y_c (raises iivs.ControllerError near a singularity of the nominal task).
    fn torque<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        y_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = self.inner.get_mut().unwrap_or_else(PoisonError::into_inner);
        let k = c.task().k();
        let (q, qd) = (dvec(q, "q", k)?, dvec(qd, "qd", k)?);
        let (x, y_c) = (state_of(x)?, vec2(y_c, "y_c")?);
        let tau = c.torque(t, &x, &q, &qd, &y_c).map_err(errors::controller)?;
        Ok(vector_out(py, tau.as_slice()))
    }

    /// The sampled form's first reading (a robot's loop, one update() per tick): the state
    /// set to its defaults for the first frame's image point y_c at time t, the end link at the
    /// nominal y(q).
    fn reset(&mut self, t: f64, q: &Bound<'_, PyAny>, y_c: &Bound<'_, PyAny>) -> PyResult<()> {
        let c = self.inner.get_mut().unwrap_or_else(PoisonError::into_inner);
        let q = dvec(q, "q", c.task().k())?;
        c.reset(t, &q, &vec2(y_c, "y_c")?)
            .map_err(errors::controller)
    }

    /// One tick of the sampled form: the state integrated from the previous reading to t with
    /// that period's image point held, the frame y_c taken if one came (None otherwise), and
    /// the k torques to hold until the next tick (the implicit law over `period`). `stamp`:
    /// the frame's capture time (default t; earlier for a camera's latency), which latency
    /// compensation and the watchdog read (set_frame_options).
    #[pyo3(signature = (t, q, qd, y_c=None, stamp=None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        y_c: Option<&Bound<'py, PyAny>>,
        stamp: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = self.inner.get_mut().unwrap_or_else(PoisonError::into_inner);
        let k = c.task().k();
        let (q, qd) = (dvec(q, "q", k)?, dvec(qd, "qd", k)?);
        let frame = match (y_c, stamp) {
            (Some(v), _) => Some(Frame {
                y_c: vec2(v, "y_c")?,
                stamp: stamp.unwrap_or(t),
            }),
            (None, Some(_)) => {
                return Err(pyo3::exceptions::PyValueError::new_err(
                    "stamp is the frame's: give y_c with it",
                ))
            }
            (None, None) => None,
        };
        let tau = c
            .update_stamped(t, &q, &qd, frame)
            .map_err(errors::controller)?;
        Ok(vector_out(py, tau.as_slice()))
    }

    /// How the sampled form treats its frames (from the next reset()): latency_compensation
    /// (the image point predicted from the frame's stamp to the tick with K-hat_p (y(q(t)) -
    /// y(q(stamp))), which also carries the held frame between frames), gate (a frame
    /// farther than this from the prediction is dropped and counted), max_frame_age (s: with
    /// no valid frame captured within it the arm is held, tau = G-hat(q) + diag(M-hat(q))
    /// (w^2 (q_h - q) - 2 w qdot), w = hold_bandwidth, until a frame returns). The defaults
    /// are the paper's: every frame at face value.
    #[pyo3(signature = (*, latency_compensation=false, gate=f64::INFINITY,
        max_frame_age=f64::INFINITY, hold_bandwidth=10.0))]
    fn set_frame_options(
        &mut self,
        latency_compensation: bool,
        gate: f64,
        max_frame_age: f64,
        hold_bandwidth: f64,
    ) -> PyResult<()> {
        let c = self.inner.get_mut().unwrap_or_else(PoisonError::into_inner);
        let o = frame_options(latency_compensation, gate, max_frame_age, hold_bandwidth);
        c.set_frame_options(o).map_err(errors::controller)
    }

    /// The sampled form's torque limits (N m, k of them, each > 0; inf for none, the default):
    /// update() clips its torques at them and holds theta-hat and y_m over a period whose
    /// command was clipped (anti-windup). torque() is not clipped.
    fn set_torque_limits(&mut self, limits: &Bound<'_, PyAny>) -> PyResult<()> {
        let c = self.inner.get_mut().unwrap_or_else(PoisonError::into_inner);
        let limits = dvec(limits, "limits", c.task().k())?;
        c.set_torque_limits(&limits).map_err(errors::controller)
    }

    /// The frame options (set_frame_options) as a dict.
    fn frame_options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        frame_options_dict(py, self.get().frame_options())
    }

    /// The sampled form's 16 states (after update()).
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, &self.get().sampled_state().to_array())
    }

    /// What the last torque() or update() computed: y, e_c, v_r, s, rho, force (F), tau0,
    /// null_torque (N^T tau_0), torque, sigma_min (of J), lambda_min (of Lambda-hat), and the
    /// sampled form's frames: watchdog (holding), outliers (dropped at the gate), frame_age (s),
    /// and saturated (its torques clipped at set_torque_limits).
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.get();
        let d = c.diagnostics();
        let out = PyDict::new(py);
        for (key, v) in [
            ("y", d.y),
            ("e_c", d.e_c),
            ("v_r", d.v_r),
            ("s", d.s),
            ("force", d.force),
        ] {
            out.set_item(key, vector_out(py, v.as_slice()))?;
        }
        out.set_item("tau0", vector_out(py, d.tau0.as_slice()))?;
        out.set_item("null_torque", vector_out(py, d.null_torque.as_slice()))?;
        out.set_item("torque", vector_out(py, d.torque.as_slice()))?;
        out.set_item("rho", d.rho)?;
        out.set_item("sigma_min", d.sigma_min)?;
        out.set_item("lambda_min", d.lambda_min)?;
        out.set_item("watchdog", d.watchdog)?;
        out.set_item("outliers", d.outliers)?;
        out.set_item("frame_age", d.frame_age)?;
        out.set_item("saturated", d.saturated)?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "iivs.RedundantCascade(active_joints={:?})",
            self.get().task().active_joints()
        )
    }
}

/// The kinematic law on a redundant velocity-controlled arm: the I&I servo's task velocity v
/// of (24) mapped to joint velocities by the damped pseudo-inverse, plus null-space motion,
/// qd = J^T (J J^T + d^2 I)^-1 v + (I - J^+ J) qd_0, with qd_0 the posture law at zero velocity
/// (its gains read as 1/s). Continuous form: the caller integrates the state x (16 numbers,
/// from initial_state, rates from derivatives) and commands joint_velocity(t, x, q, y_c).
#[pyclass(name = "RedundantKinematic", module = "iivs")]
pub struct PyRedundantKinematic {
    inner: Mutex<RedundantKinematic>,
}

impl PyRedundantKinematic {
    fn get(&self) -> MutexGuard<'_, RedundantKinematic> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

#[pymethods]
impl PyRedundantKinematic {
    /// RedundantKinematic(task, reference=None, *, gamma=(8e-3, 1e-2), lambda_f=10.0,
    ///     theta_hat0=(-1.5, 0.001, -0.008, -2.5), damping=0.01, rest=None,
    ///     posture_stiffness=1.0, limit_margin=0.2, limit_gain=5.0)
    ///
    /// `task`: a redundant PlanarTask (three or more joints, or PlanarTask.redundant), the
    /// controller's nominal model. `reference` as for CascadeController. `damping`: d of the
    /// damped pseudo-inverse (m/rad, >= 0; 0 is the pseudo-inverse). `rest`: the posture the
    /// null-space motion draws towards (k angles; default the middle of the joints' ranges),
    /// at `posture_stiffness` 1/s, with springs of `limit_gain` 1/s within `limit_margin` rad
    /// of each limit.
    #[new]
    #[pyo3(signature = (task, reference=None, *, gamma=None, lambda_f=10.0, theta_hat0=None,
                        damping=0.01, rest=None, posture_stiffness=1.0, limit_margin=0.2,
                        limit_gain=5.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        task: &PyPlanarTask,
        reference: Option<&Bound<'_, PyAny>>,
        gamma: Option<&Bound<'_, PyAny>>,
        lambda_f: f64,
        theta_hat0: Option<&Bound<'_, PyAny>>,
        damping: f64,
        rest: Option<&Bound<'_, PyAny>>,
        posture_stiffness: f64,
        limit_margin: f64,
        limit_gain: f64,
    ) -> PyResult<Self> {
        let task = task.redundant_task("RedundantKinematic")?.clone();
        let servo = servo_options(gamma, lambda_f, Form::Kinematic, theta_hat0)?;
        // The posture law at zero velocity is the null-space motion: no damping term acts.
        let posture = Posture {
            rest,
            stiffness: posture_stiffness,
            damping: 1.0,
            limit_margin,
            limit_gain,
        }
        .build(&task)?;
        let law = RedundantKinematic::new(task, desired(reference)?, servo, damping, posture)
            .map_err(errors::controller)?;
        Ok(Self {
            inner: Mutex::new(law),
        })
    }

    /// The law exactly as `simulate(scenario, overrides)` builds it for a scenario of three to
    /// six joints with servo.form = "kinematic"; a two-joint or cascade scenario raises
    /// ValueError naming the class that runs it.
    #[staticmethod]
    #[pyo3(signature = (scenario=None, overrides=None))]
    fn from_scenario(
        scenario: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        match scenario_controller(scenario, overrides)? {
            RedundantController::Kinematic(l) => Ok(Self {
                inner: Mutex::new(*l),
            }),
            RedundantController::Cascade(_) => Err(errors::value(
                "the scenario's servo.form is \"cascade\": use RedundantCascade.from_scenario",
            )),
        }
    }

    /// The number of the controller's states (16).
    #[getter]
    fn n_states(&self) -> usize {
        VisualState::DIM
    }

    /// The nominal task (a copy).
    #[getter]
    fn task(&self) -> PyPlanarTask {
        PyPlanarTask::wrap_redundant(self.get().task().clone())
    }

    /// The default state at time t for the first image point y_c.
    fn initial_state<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        y_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = self.get().initial_state(t, &vec2(y_c, "y_c")?);
        Ok(vector_out(py, &x.to_array()))
    }

    /// dx/dt at time t, state x and image point y_c: (66), (4), (11), (13).
    fn derivatives<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        y_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dx = self.get().derivatives(t, &state_of(x)?, &vec2(y_c, "y_c")?);
        Ok(vector_out(py, &dx.to_array()))
    }

    /// The task velocity v of (24) at time t, state x and image point y_c.
    fn task_velocity<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        y_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = self
            .get()
            .task_velocity(t, &state_of(x)?, &vec2(y_c, "y_c")?);
        Ok(vector_out(py, v.as_slice()))
    }

    /// The joint-velocity command at time t, state x, joint angles q and image point y_c
    /// (raises iivs.ControllerError where J J^T is singular).
    fn joint_velocity<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        y_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = self.inner.get_mut().unwrap_or_else(PoisonError::into_inner);
        let q = dvec(q, "q", c.task().k())?;
        let (x, y_c) = (state_of(x)?, vec2(y_c, "y_c")?);
        let qd = c
            .joint_velocity(t, &x, &q, &y_c)
            .map_err(errors::controller)?;
        Ok(vector_out(py, qd.as_slice()))
    }

    fn __repr__(&self) -> String {
        format!(
            "iivs.RedundantKinematic(active_joints={:?})",
            self.get().task().active_joints()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRedundantCascade>()?;
    m.add_class::<PyRedundantKinematic>()?;
    Ok(())
}

/// The controller of a k-joint scenario (a two-joint one is refused naming
/// CascadeController.from_scenario).
fn scenario_controller(
    scenario: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<RedundantController> {
    match crate::simulate::load_any_scenario(scenario, overrides)? {
        AnyScenario::Planar(_) => Err(errors::value(
            "the scenario has two robot.active_joints: use CascadeController.from_scenario \
             (or KinematicController / VelocityLoop for its servo.form)",
        )),
        AnyScenario::Redundant(r) => {
            let plan = RedundantPlan::new(&r).map_err(errors::scenario)?;
            plan.controller().map_err(errors::scenario)
        }
    }
}
