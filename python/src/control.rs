//! The controller objects, stepped from Python: `Measurement` in, a command (torques or joint
//! velocities) out.

use std::sync::{Mutex, MutexGuard, PoisonError};

use iivs::control::adaptive_law::AdaptiveLaw;
use iivs::control::{
    BoxedController, CascadeController, CascadeOptions, Controller, Desired, DesiredTrajectory,
    Form, FrameOptions, IiOptions, ImageVelocity, KinematicController, KinematicOptions,
    Measurement, PaperReference, RobustLaw, Smoothing, VelocityLoop,
};
use iivs::nalgebra::{Matrix2, Vector2, Vector4};
use iivs::sim::scenario::{AdaptiveSection, ReferenceSection};
use iivs::task::{derive_bounds, DerivedBoundsOptions, NominalLaw, PlanarTask, Rho};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{vec2, vector_out, Arg};
use crate::errors;
use crate::simulate::{load_scenario, toml_value};
use crate::task::{PyPlanarTask, K_JOINT_CASCADE, K_JOINT_KINEMATIC};

/// One reading of the sensors: time t (s), the two active joints' angles q and velocities qd
/// (the task's order, root first), and, when a camera frame arrived, its image point y_c and
/// capture time stamp (default t). image_velocity is a simulator's perfect dy_c/dt sensor, read
/// only by image_velocity="sensor".
#[pyclass(frozen, name = "Measurement", module = "iivs")]
#[derive(Clone)]
pub struct PyMeasurement {
    pub inner: Measurement,
}

#[pymethods]
impl PyMeasurement {
    #[new]
    #[pyo3(signature = (t, q, qd, y_c=None, stamp=None, image_velocity=None))]
    fn new(
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        y_c: Option<&Bound<'_, PyAny>>,
        stamp: Option<f64>,
        image_velocity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let mut m = Measurement::joints(t, vec2(q, "q")?, vec2(qd, "qd")?);
        if let Some(y) = y_c {
            m = m.with_frame(vec2(y, "y_c")?, stamp.unwrap_or(t));
        } else if stamp.is_some() {
            return Err(errors::value("stamp given without a frame (y_c)"));
        }
        if let Some(v) = image_velocity {
            m = m.with_image_velocity(vec2(v, "image_velocity")?);
        }
        Ok(Self { inner: m })
    }

    /// Time (s).
    #[getter]
    fn t(&self) -> f64 {
        self.inner.t
    }
    /// Angles of the two active joints.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.q.as_slice())
    }
    /// Velocities of the two active joints.
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.qd.as_slice())
    }
    /// The frame's image point, or None.
    #[getter]
    fn y_c<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.frame.map(|f| vector_out(py, f.y_c.as_slice()))
    }
    /// The frame's capture time, or None.
    #[getter]
    fn stamp(&self) -> Option<f64> {
        self.inner.frame.map(|f| f.stamp)
    }

    fn __repr__(&self) -> String {
        let m = &self.inner;
        let frame = m.frame.map_or(String::new(), |f| {
            format!(", y_c=[{}, {}], stamp={}", f.y_c[0], f.y_c[1], f.stamp)
        });
        format!(
            "iivs.Measurement(t={}, q=[{}, {}], qd=[{}, {}]{frame})",
            m.t, m.q[0], m.q[1], m.qd[0], m.qd[1]
        )
    }
}

/// The desired trajectory: None for the paper's reference (67)-(68), else a dict with the keys
/// of a scenario's [reference] table ({"kind": "ellipse", "centre": ..., "radii": ...,
/// "omega": ..., "phase": ..., "rate": ...} or {"kind": "paper", "a": ..., ...}).
/// The frame options of `set_frame_options`'s keywords (every controller's discrete update:
/// `iivs::control::watchdog`): latency compensation, the gate, the watchdog and its hold.
pub(crate) fn frame_options(
    latency_compensation: bool,
    gate: f64,
    max_frame_age: f64,
    hold_bandwidth: f64,
) -> FrameOptions {
    FrameOptions {
        latency_compensation,
        gate,
        max_frame_age,
        hold_bandwidth,
    }
}

/// `frame_options()`: the options as a dict of `set_frame_options`'s keywords.
pub(crate) fn frame_options_dict(py: Python<'_>, o: FrameOptions) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("latency_compensation", o.latency_compensation)?;
    out.set_item("gate", o.gate)?;
    out.set_item("max_frame_age", o.max_frame_age)?;
    out.set_item("hold_bandwidth", o.hold_bandwidth)?;
    Ok(out)
}

pub(crate) fn desired(reference: Option<&Bound<'_, PyAny>>) -> PyResult<Desired> {
    let Some(r) = reference else {
        return Ok(DesiredTrajectory::new(PaperReference::paper_section_v()).boxed());
    };
    let section: ReferenceSection = toml_value(r)?
        .try_into()
        .map_err(|e: toml::de::Error| errors::value(format!("reference: {e}")))?;
    iivs::sim::build::desired_trajectory(&section).map_err(errors::scenario)
}

/// The adaptive inner law on `task` from a dict of [robust.adaptive] keys (None: defaults).
fn adaptive_law(
    task: &PlanarTask,
    adaptive: Option<&Bound<'_, PyAny>>,
    k_d: Vector2<f64>,
) -> PyResult<AdaptiveLaw> {
    let section: AdaptiveSection = match adaptive {
        Some(a) => toml_value(a)?
            .try_into()
            .map_err(|e: toml::de::Error| errors::value(format!("adaptive: {e}")))?,
        None => AdaptiveSection::default(),
    };
    section.validate().map_err(errors::scenario)?;
    section.law(task, [k_d.x, k_d.y]).map_err(errors::scenario)
}

/// Gamma: two numbers (a diagonal) or a 2 x 2 array.
pub(crate) fn gamma(g: &Bound<'_, PyAny>) -> PyResult<Matrix2<f64>> {
    let a = Arg::new(g, "gamma")?;
    match a.shape().as_slice() {
        [2] => {
            let d = a.data()?;
            Ok(Matrix2::new(d[0], 0.0, 0.0, d[1]))
        }
        _ => {
            let m = a.matrix_of(2, 2)?;
            Ok(Matrix2::new(m[0], m[1], m[2], m[3]))
        }
    }
}

fn vec4(x: &Bound<'_, PyAny>, what: &'static str) -> PyResult<Vector4<f64>> {
    let a = Arg::new(x, what)?;
    let v = a.vector_of(4)?;
    Ok(Vector4::new(v[0], v[1], v[2], v[3]))
}

fn limit(x: Option<&Bound<'_, PyAny>>, what: &'static str) -> PyResult<Vector2<f64>> {
    match x {
        Some(l) => vec2(l, what),
        None => Ok(Vector2::repeat(f64::INFINITY)),
    }
}

fn diagnostics<'py>(py: Python<'py>, c: &dyn Controller) -> PyResult<Bound<'py, PyDict>> {
    let d = c.diagnostics();
    let out = PyDict::new(py);
    out.set_item("t", d.t)?;
    for (k, v) in [
        ("y", d.y),
        ("y_c", d.y_c),
        ("ystar_c", d.ystar_c),
        ("e_c", d.e_c),
        ("v", d.v),
        ("y_c_dot", d.y_c_dot),
        ("s", d.s),
        ("force", d.force),
        ("command", d.command),
    ] {
        out.set_item(k, vector_out(py, v.as_slice()))?;
    }
    out.set_item("rho", d.rho)?;
    out.set_item(
        "theta_hat",
        vector_out(py, &d.theta_hat.as_slice()[..c.n_params()]),
    )?;
    out.set_item("det_J", d.det_j)?;
    out.set_item("saturated", d.saturated)?;
    out.set_item("watchdog", d.watchdog)?;
    out.set_item("outliers", d.outliers)?;
    out.set_item("frame_age", d.frame_age)?;
    Ok(out)
}

/// The methods both controllers share, over the `Controller` interface.
macro_rules! controller_class {
    ($ty:ident, $inner:ty, $variant:ident, $kind:literal, { $($extra:tt)* }) => {
        impl $ty {
            fn wrap(c: Box<$inner>) -> Self {
                Self { inner: Mutex::new(c) }
            }

            /// The controller (the lock is never contended: a `&mut self` borrow holds it).
            fn get(&self) -> MutexGuard<'_, Box<$inner>> {
                self.inner.lock().unwrap_or_else(PoisonError::into_inner)
            }

            fn get_mut(&mut self) -> &mut $inner {
                self.inner.get_mut().unwrap_or_else(PoisonError::into_inner)
            }
        }

        #[pymethods]
        impl $ty {
            $($extra)*

            /// How update() treats its frames (iivs::control::watchdog): latency_compensation (the
            /// frame predicted from its stamp to the reading with K-hat_p (y(q(t)) - y(q(stamp)))),
            /// gate (a frame farther than this from the prediction is dropped and counted),
            /// max_frame_age (s: with no valid frame captured within it the arm is held until a frame
            /// returns), hold_bandwidth (the hold's w, rad/s). The defaults are the paper's: every frame
            /// at face value. From the next reset().
            #[pyo3(signature = (*, latency_compensation=false, gate=f64::INFINITY,
                max_frame_age=f64::INFINITY, hold_bandwidth=10.0))]
            fn set_frame_options(
                &mut self,
                latency_compensation: bool,
                gate: f64,
                max_frame_age: f64,
                hold_bandwidth: f64,
            ) -> PyResult<()> {
                let o = frame_options(latency_compensation, gate, max_frame_age, hold_bandwidth);
                self.get_mut()
                    .set_frame_options(o)
                    .map_err(errors::controller)
            }

            /// The frame options (set_frame_options) as a dict.
            fn frame_options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                frame_options_dict(py, self.get().frame_options())
            }

            /// The controller exactly as `simulate(scenario, overrides)` builds it, for a
            /// scenario whose servo.form this class runs (otherwise a ValueError names the class
            /// that does). Not yet reset.
            #[staticmethod]
            #[pyo3(signature = (scenario=None, overrides=None))]
            fn from_scenario(
                scenario: Option<&Bound<'_, PyAny>>,
                overrides: Option<&Bound<'_, PyDict>>,
            ) -> PyResult<Self> {
                let c = scenario_controller(scenario, overrides)?;
                let kind = use_instead(c.as_any());
                match c.into_any().downcast::<$inner>() {
                    Ok(c) => Ok(Self::wrap(c)),
                    Err(_) => Err(kind),
                }
            }

            /// Sets the state to its defaults for this first reading, which must carry a frame
            /// (y*_c = r(t), filters at the steady state of their inputs, theta-hat(0)).
            fn reset(&mut self, measurement: &PyMeasurement) -> PyResult<()> {
                self.get_mut()
                    .reset(&measurement.inner)
                    .map_err(errors::controller)
            }

            /// One tick: advances the controller's own states from the previous reading to
            /// measurement.t (the previous reading held), folds in a new frame, and returns the
            #[doc = concat!("command to hold until the next tick: ", $kind, ".")]
            fn update<'py>(
                &mut self,
                py: Python<'py>,
                measurement: &PyMeasurement,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let c = self
                    .get_mut()
                    .update(&measurement.inner)
                    .map_err(errors::controller)?;
                Ok(vector_out(py, c.value().as_slice()))
            }

            /// What the last update computed: t, y, y_c, ystar_c, e_c (measured image error),
            /// v, y_c_dot, s, rho, force, command, theta_hat, det_J, saturated.
            fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                diagnostics(py, &**self.get())
            }

            /// The controller's states, n_states numbers named by state_names (the I&I
            /// core's 16 first: y*_c (2), y_cf (2), y*_cf (2), theta-hat (6), y_m (2),
            /// image-velocity filter (2); then an inner law's own).
            #[getter]
            fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                vector_out(py, self.get().state())
            }

            #[setter]
            fn set_state(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
                let n = self.get().n_states();
                let a = Arg::new(x, "state")?;
                let v = a.vector_of(n)?;
                self.get_mut().set_state(&v).map_err(errors::controller)
            }

            /// The controller's named signals after the last update: a dict name -> value, in the
            /// order of signal_info (the I&I core's e_c_x, s_x, rho, force_x, theta_hat_1, ...,
            /// then an inner law's own).
            fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                let c = self.get();
                let list = c.signals();
                let mut values = vec![0.0; list.len()];
                c.signal_values(&mut values).map_err(errors::controller)?;
                let out = PyDict::new(py);
                for (info, v) in list.iter().zip(values) {
                    out.set_item(&info.name, v)?;
                }
                Ok(out)
            }

            /// The signals the controller lists: (name, unit, description) each.
            #[getter]
            fn signal_info(&self) -> Vec<(String, String, String)> {
                self.get()
                    .signals()
                    .into_iter()
                    .map(|s| (s.name, s.unit, s.description))
                    .collect()
            }

            /// The number of states the controller declares (the length of state).
            #[getter]
            fn n_states(&self) -> usize {
                self.get().n_states()
            }

            /// The names of the states, in the order of state.
            #[getter]
            fn state_names(&self) -> Vec<String> {
                self.get().state_names()
            }

            /// The number of adapted parameters (4, or 6 with bias columns).
            #[getter]
            fn n_params(&self) -> usize {
                self.get().n_params()
            }

            /// What update() returns: "torque" or "joint_velocity".
            #[getter]
            fn command_kind(&self) -> &'static str {
                $kind
            }

            /// The nominal planar task the controller computes with (a copy).
            #[getter]
            fn task(&self) -> PyPlanarTask {
                PyPlanarTask::wrap(self.get().task().clone())
            }

            /// Takes at least n RK4 steps over each update for the controller's own states.
            fn set_update_substeps(&mut self, n: usize) {
                self.get_mut().set_update_substeps(n);
            }
        }
    };
}

/// The cascade of Section IV: the I&I visual servo (41)-(46), the reference model (26), the
/// sliding variable (28) and the robust law (31)/(69); update() returns the two joint torques.
#[pyclass(name = "CascadeController", module = "iivs")]
pub struct PyCascade {
    inner: Mutex<Box<CascadeController>>,
}

controller_class!(PyCascade, CascadeController, Cascade, "torque", {
    /// CascadeController(task, reference=None, *, period=None, gamma=(8e-3, 1e-2),
    ///     lambda_f=10.0, lambda_=1.0, theta_hat0=(-1.5, 0.001, -0.008, -2.5), k_d=(2.0, 2.0),
    ///     epsilon=1e-2, smoothing="boundary_layer", implicit_alpha=1.0, rho="paper70",
    ///     m_bar=20.0, k=0.0, fraction=0.3, k_r=0.1, nominal="zero", image_velocity="model",
    ///     cutoff=50.0, torque_limit=None, inner="sliding_mode", adaptive=None)
    ///
    /// Defaults are Section V's. `reference`: None (the paper's (67)-(68)) or a dict of a
    /// scenario's [reference] keys. `period`: the sampling period of update() (required by
    /// smoothing="implicit"). `smoothing`: "boundary_layer" (69), "tanh", "sign" or "implicit".
    /// `implicit_alpha`: the implicit law's fraction alpha in (0, 1] of the dead-beat step (the
    /// scenario key robust.implicit_alpha; stable for alpha lambda_max(H^-1 H-hat) < 2).
    /// `rho`: "paper70" (70) with m_bar and k, or "derived" (bounds sampled from the task's
    /// URDF model) with fraction and k_r. `nominal`: F-hat of (31), "zero" or "model".
    /// `image_velocity`: "model" (K-hat_p J qdot), "frames" (filtered frame differences at
    /// `cutoff` rad/s) or "sensor". `torque_limit`: two numbers (the command is clipped).
    /// `inner`: the inner law, "sliding_mode" (31) or "adaptive" (Slotine-Li on the task's
    /// base parameters, with `k_d` and `adaptive`, a dict of a scenario's [robust.adaptive]
    /// keys: gamma, projection, box_scale, box_floor, k_r, epsilon); the adaptive law's
    /// estimates are states of the controller, after the cascade's.
    #[new]
    #[pyo3(signature = (task, reference=None, *, period=None, gamma=None, lambda_f=10.0,
                        lambda_=1.0, theta_hat0=None, k_d=None, epsilon=1e-2,
                        smoothing="boundary_layer", implicit_alpha=1.0, rho="paper70",
                        m_bar=20.0, k=0.0, fraction=0.3, k_r=0.1, nominal="zero",
                        image_velocity="model", cutoff=50.0, torque_limit=None,
                        inner="sliding_mode", adaptive=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        task: &PyPlanarTask,
        reference: Option<&Bound<'_, PyAny>>,
        period: Option<f64>,
        gamma: Option<&Bound<'_, PyAny>>,
        lambda_f: f64,
        lambda_: f64,
        theta_hat0: Option<&Bound<'_, PyAny>>,
        k_d: Option<&Bound<'_, PyAny>>,
        epsilon: f64,
        smoothing: &str,
        implicit_alpha: f64,
        rho: &str,
        m_bar: f64,
        k: f64,
        fraction: f64,
        k_r: f64,
        nominal: &str,
        image_velocity: &str,
        cutoff: f64,
        torque_limit: Option<&Bound<'_, PyAny>>,
        inner: &str,
        adaptive: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let base = IiOptions::paper_section_v();
        let servo = IiOptions {
            gamma: match gamma {
                Some(g) => self::gamma(g)?,
                None => base.gamma,
            },
            lambda_f,
            form: Form::Cascade { lambda: lambda_ },
            theta_hat0: match theta_hat0 {
                Some(t) => vec4(t, "theta_hat0")?,
                None => base.theta_hat0,
            },
            ..base
        };
        let smoothing = match smoothing {
            "boundary_layer" => Smoothing::BoundaryLayer,
            "tanh" => Smoothing::Tanh,
            "sign" => Smoothing::Sign,
            "implicit" => Smoothing::Implicit,
            other => {
                return Err(errors::value(format!(
                    "unknown smoothing '{other}' (boundary_layer, tanh, sign, implicit)"
                )))
            }
        };
        let k_d = match k_d {
            Some(x) => vec2(x, "k_d")?,
            None => Vector2::new(2.0, 2.0),
        };
        let law = RobustLaw::new(k_d, epsilon, smoothing)
            .and_then(|l| l.with_implicit_alpha(implicit_alpha))
            .map_err(|e| errors::controller(e.into()))?;
        let nominal = match nominal {
            "zero" => NominalLaw::Zero,
            "model" => NominalLaw::Model,
            other => {
                return Err(errors::value(format!(
                    "unknown nominal '{other}' (zero, model)"
                )))
            }
        };
        let task: PlanarTask = task.square("CascadeController", K_JOINT_CASCADE)?.clone();
        let rho = match rho {
            "paper70" => Rho::Paper70 { m_bar, k },
            "derived" => {
                let bounds =
                    derive_bounds(&task, &DerivedBoundsOptions::default()).map_err(errors::task)?;
                Rho::derived(&bounds, nominal, fraction, k_r)
            }
            other => {
                return Err(errors::value(format!(
                    "unknown rho '{other}' (paper70, derived)"
                )))
            }
        };
        let image_velocity = match image_velocity {
            "model" => ImageVelocity::Model,
            "frames" => ImageVelocity::Frames { cutoff },
            "sensor" => ImageVelocity::Sensor,
            other => {
                return Err(errors::value(format!(
                    "unknown image_velocity '{other}' (model, frames, sensor)"
                )))
            }
        };
        let options = CascadeOptions {
            servo,
            law,
            rho,
            nominal,
            image_velocity,
            torque_limit: limit(torque_limit, "torque_limit")?,
            period,
        };
        let desired = desired(reference)?;
        let c = match inner {
            "sliding_mode" => CascadeController::from_task(task, desired, options),
            "adaptive" => {
                let law = adaptive_law(&task, adaptive, k_d)?;
                CascadeController::with_inner_law(task, desired, options, Box::new(law))
            }
            other => {
                return Err(errors::value(format!(
                    "unknown inner '{other}' (sliding_mode, adaptive)"
                )))
            }
        }
        .map_err(errors::controller)?;
        Ok(Self::wrap(Box::new(c)))
    }

    /// The sampling period of update(), if set.
    #[getter]
    fn period(&self) -> Option<f64> {
        self.get().period()
    }
});

/// The kinematic I&I controller of Section II-A and VI; update() returns joint velocity
/// set-points for a velocity-controlled robot.
#[pyclass(name = "KinematicController", module = "iivs")]
pub struct PyKinematic {
    inner: Mutex<Box<KinematicController>>,
}

controller_class!(
    PyKinematic,
    KinematicController,
    Kinematic,
    "joint_velocity",
    {
        /// KinematicController(task, reference=None, *, gamma=(2e3, 2e3), lambda_f=20.0,
        ///     theta_hat0=(-1.5, 0.001, -0.008, -2.5), velocity_limit=None, cartesian_unit=1e-3,
        ///     constant_jacobian=False)
        ///
        /// Defaults are Section VI's law (v in mm/s). `reference` as for CascadeController.
        /// `constant_jacobian`: map v to joint velocities through J^-1 at the configuration of
        /// reset (classical IBVS's constant image Jacobian) instead of the current one.
        #[new]
        #[pyo3(signature = (task, reference=None, *, gamma=None, lambda_f=20.0, theta_hat0=None,
                        velocity_limit=None, cartesian_unit=1e-3, constant_jacobian=false))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            task: &PyPlanarTask,
            reference: Option<&Bound<'_, PyAny>>,
            gamma: Option<&Bound<'_, PyAny>>,
            lambda_f: f64,
            theta_hat0: Option<&Bound<'_, PyAny>>,
            velocity_limit: Option<&Bound<'_, PyAny>>,
            cartesian_unit: f64,
            constant_jacobian: bool,
        ) -> PyResult<Self> {
            let c = KinematicArgs {
                reference,
                gamma,
                lambda_f,
                theta_hat0,
                velocity_limit,
                cartesian_unit,
                constant_jacobian,
            }
            .build(task)?;
            Ok(Self::wrap(Box::new(c)))
        }
    }
);

/// VelocityLoopController's and KinematicController's shared keyword arguments.
struct KinematicArgs<'a, 'py> {
    reference: Option<&'a Bound<'py, PyAny>>,
    gamma: Option<&'a Bound<'py, PyAny>>,
    lambda_f: f64,
    theta_hat0: Option<&'a Bound<'py, PyAny>>,
    velocity_limit: Option<&'a Bound<'py, PyAny>>,
    cartesian_unit: f64,
    constant_jacobian: bool,
}

impl KinematicArgs<'_, '_> {
    fn build(self, task: &PyPlanarTask) -> PyResult<KinematicController> {
        let theta = match self.theta_hat0 {
            Some(t) => vec4(t, "theta_hat0")?,
            None => IiOptions::paper_section_v().theta_hat0,
        };
        let mut o = KinematicOptions::paper_section_vi(theta);
        if let Some(g) = self.gamma {
            o.servo.gamma = gamma(g)?;
        }
        o.servo.lambda_f = self.lambda_f;
        o.velocity_limit = limit(self.velocity_limit, "velocity_limit")?;
        o.cartesian_unit = self.cartesian_unit;
        o.constant_jacobian = self.constant_jacobian;
        KinematicController::from_task(
            task.square("KinematicController", K_JOINT_KINEMATIC)?
                .clone(),
            desired(self.reference)?,
            o,
        )
        .map_err(errors::controller)
    }
}

/// A kinematic law on a torque-driven robot: KinematicController's joint-velocity set-points
/// tracked by a PD loop with the nominal gravity, tau = K_v (qdot_cmd - qdot) + G-hat(q),
/// K_v = bandwidth * diag(M-hat(q(0))) (set by reset); update() returns the joint torques.
/// The baseline of the scenarios' "kinematic_pd" and "ibvs" forms.
#[pyclass(name = "VelocityLoopController", module = "iivs")]
pub struct PyVelocityLoop {
    inner: Mutex<Box<VelocityLoop>>,
}

controller_class!(PyVelocityLoop, VelocityLoop, VelocityLoop, "torque", {
    /// VelocityLoopController(task, reference=None, *, velocity_bandwidth=50.0, gamma=(2e3, 2e3),
    ///     lambda_f=20.0, theta_hat0=(-1.5, 0.001, -0.008, -2.5), velocity_limit=None,
    ///     cartesian_unit=1e-3, constant_jacobian=False)
    ///
    /// The inner law takes KinematicController's arguments; `velocity_bandwidth` (rad/s, > 0,
    /// the scenario's servo.velocity_bandwidth) is the loop's.
    #[new]
    #[pyo3(signature = (task, reference=None, *, velocity_bandwidth=50.0, gamma=None, lambda_f=20.0,
                        theta_hat0=None, velocity_limit=None, cartesian_unit=1e-3,
                        constant_jacobian=false))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        task: &PyPlanarTask,
        reference: Option<&Bound<'_, PyAny>>,
        velocity_bandwidth: f64,
        gamma: Option<&Bound<'_, PyAny>>,
        lambda_f: f64,
        theta_hat0: Option<&Bound<'_, PyAny>>,
        velocity_limit: Option<&Bound<'_, PyAny>>,
        cartesian_unit: f64,
        constant_jacobian: bool,
    ) -> PyResult<Self> {
        let inner = KinematicArgs {
            reference,
            gamma,
            lambda_f,
            theta_hat0,
            velocity_limit,
            cartesian_unit,
            constant_jacobian,
        }
        .build(task)?;
        let c = VelocityLoop::new(inner, velocity_bandwidth)
            .map_err(|e| errors::value(e.to_string()))?;
        Ok(Self::wrap(Box::new(c)))
    }

    /// The loop's bandwidth (rad/s).
    #[getter]
    fn velocity_bandwidth(&self) -> f64 {
        self.get().bandwidth()
    }
});

/// Why a scenario's controller is not the class asked for, naming the class that builds it.
fn use_instead(c: &dyn std::any::Any) -> PyErr {
    let (gives, class) = if c.is::<CascadeController>() {
        (
            "a cascade form (cascade, calibrated, fixed)",
            "CascadeController",
        )
    } else if c.is::<KinematicController>() {
        (
            "joint-velocity commands (kinematic, or ibvs in an [experiment])",
            "KinematicController",
        )
    } else {
        (
            "a velocity loop on a torque plant (kinematic_pd, or ibvs outside an [experiment])",
            "VelocityLoopController",
        )
    };
    errors::value(format!(
        "the scenario's servo.form is {gives}: use {class}.from_scenario"
    ))
}

fn scenario_controller(
    scenario: Option<&Bound<'_, PyAny>>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<BoxedController> {
    let s = load_scenario(scenario, overrides)?;
    let plan = iivs::sim::Plan::new(&s).map_err(errors::scenario)?;
    let lp = plan.closed_loop().map_err(errors::scenario)?;
    Ok(lp.controller)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMeasurement>()?;
    m.add_class::<PyCascade>()?;
    m.add_class::<PyKinematic>()?;
    m.add_class::<PyVelocityLoop>()?;
    Ok(())
}
