//! `PlanarTask` (the task space of the paper's (25), or with three or more active joints the
//! redundant task of issue 37) and `Camera` (the uncalibrated camera of (1)).

use iivs::nalgebra::{DVector, Matrix2, Vector2, Vector3};
use iivs::task::{
    PlanarTask, PlanarTaskSpec, RedundantState, RedundantTask, RedundantTaskSpec,
    RedundantWorkspace, SingularityMeasure, TaskPlane, TaskState, TaskWorkspace,
};
use iivs::vision::Camera;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{dvec, matrix_out, vec2, vector_out, Arg};
use crate::dynamics::PyModel;
use crate::errors;

/// Where the cascade of two joints sends a user whose task has more.
pub const K_JOINT_CASCADE: &str = "the cascade on k joints is iivs.RedundantCascade (the \
     Rust library's iivs::control::RedundantCascade, in continuous form; `cargo run --example \
     robot_loop -- URDF --link LINK --active J1 J2 J3` runs it)";

/// Where the kinematic law of two joints sends a user whose task has more.
pub const K_JOINT_KINEMATIC: &str = "the kinematic law on k joints is the Rust library's \
     iivs::control::RedundantKinematic (damped pseudo-inverse and null-space motion)";

/// The two forms of a planar task (one per Python object: the variants' sizes do not matter).
#[allow(clippy::large_enum_variant)]
enum Form {
    /// Two joints, the square Jacobian of (25).
    Square(PlanarTask, TaskWorkspace),
    /// k >= 2 joints through Khatib's dynamically consistent inverse.
    Redundant(RedundantTask, RedundantWorkspace),
}

/// The planar task of (25): the origin of link `link` (or the point `marker` in its frame),
/// driven in a plane by two active joints, every other joint locked (at its angle in `locked`,
/// else 0). With three or more active joints about parallel axes the arm is redundant for the
/// two-dimensional task, and the task is the redundant one (issue 37): the task model through
/// Khatib's dynamically consistent inverse (Lambda, Jbar, N). Construction checks that the arm
/// is planar-projectable (raises iivs.TaskError with the numbers if not).
#[pyclass(name = "PlanarTask", module = "iivs")]
pub struct PyPlanarTask {
    form: Form,
}

impl PyPlanarTask {
    pub fn wrap(task: PlanarTask) -> Self {
        let ws = task.workspace();
        Self {
            form: Form::Square(task, ws),
        }
    }

    pub fn wrap_redundant(task: RedundantTask) -> Self {
        let ws = task.workspace();
        Self {
            form: Form::Redundant(task, ws),
        }
    }

    /// The two-joint task `user` drives; a redundant task is refused, naming what runs it
    /// (`instead`).
    pub fn square(&self, user: &str, instead: &str) -> PyResult<&PlanarTask> {
        match &self.form {
            Form::Square(t, _) => Ok(t),
            Form::Redundant(t, _) => Err(errors::value(format!(
                "{user} drives a two-joint task of (25); this task is redundant, with {} active \
                 joints ({}): {instead}",
                t.k(),
                t.active_joints().join(", ")
            ))),
        }
    }

    /// The redundant task `user` drives; a two-joint task of (25) is refused.
    pub fn redundant_task(&self, user: &str) -> PyResult<&RedundantTask> {
        match &self.form {
            Form::Redundant(t, _) => Ok(t),
            Form::Square(..) => Err(errors::value(format!(
                "{user} drives a redundant task: build it with three or more joints, or with \
                 PlanarTask.redundant(model, link, [j1, j2]) for two"
            ))),
        }
    }

    /// The number of active joints.
    fn joints(&self) -> usize {
        match &self.form {
            Form::Square(..) => 2,
            Form::Redundant(t, _) => t.k(),
        }
    }
}

fn vec3(x: &Bound<'_, PyAny>, what: &'static str) -> PyResult<Vector3<f64>> {
    let a = Arg::new(x, what)?;
    let v = a.vector_of(3)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// The locks and the plane of both forms' constructors.
type Shared = (Vec<(String, f64)>, Option<TaskPlane>);

/// The locks and the plane shared by both forms' constructors.
fn locks_and_plane(
    locked: Option<&Bound<'_, PyDict>>,
    plane: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>)>,
) -> PyResult<Shared> {
    let mut locks = Vec::new();
    if let Some(locked) = locked {
        for (k, v) in locked.iter() {
            locks.push((k.extract::<String>()?, v.extract()?));
        }
    }
    let plane = match plane {
        Some((o, e1, e2)) => Some(TaskPlane {
            origin: vec3(&o, "plane origin")?,
            e1: vec3(&e1, "plane e1")?,
            e2: vec3(&e2, "plane e2")?,
        }),
        None => None,
    };
    Ok((locks, plane))
}

/// The redundant form of any k >= 2 joints (Khatib's task model).
fn build_redundant(
    model: &PyModel,
    link: &str,
    active_joints: &[String],
    (locks, plane): Shared,
    singularity_threshold: f64,
) -> PyResult<PyPlanarTask> {
    let names: Vec<&str> = active_joints.iter().map(String::as_str).collect();
    let mut spec = RedundantTaskSpec::new(link, &names);
    spec.singularity_threshold = singularity_threshold;
    for (name, angle) in locks {
        spec = spec.lock(&name, angle);
    }
    if let Some(p) = plane {
        spec = spec.with_plane(p);
    }
    let task = RedundantTask::new(&model.inner, &spec).map_err(errors::task)?;
    Ok(PyPlanarTask::wrap_redundant(task))
}

/// The two-joint form of (25).
fn square_task(
    model: &PyModel,
    link: &str,
    active_joints: [&str; 2],
    (locks, plane): Shared,
    singularity: (SingularityMeasure, f64),
    marker: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyPlanarTask> {
    let mut spec =
        PlanarTaskSpec::new(link, active_joints).with_singularity(singularity.0, singularity.1);
    for (name, angle) in locks {
        spec = spec.lock(&name, angle);
    }
    if let Some(p) = plane {
        spec = spec.with_plane(p);
    }
    if let Some(m) = marker {
        spec = spec.with_marker(vec3(m, "marker")?.into());
    }
    let task = PlanarTask::new(&model.inner, &spec).map_err(errors::task)?;
    Ok(PyPlanarTask::wrap(task))
}

fn measure(name: &str) -> PyResult<SingularityMeasure> {
    match name {
        "smallest_singular_value" => Ok(SingularityMeasure::SmallestSingularValue),
        "determinant" => Ok(SingularityMeasure::Determinant),
        other => Err(errors::value(format!(
            "unknown singularity_measure '{other}' (smallest_singular_value, determinant)"
        ))),
    }
}

/// evaluate()'s dict of the two-joint form.
fn square_dict<'py>(py: Python<'py>, st: &TaskState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("y", vector_out(py, st.y.as_slice()))?;
    d.set_item("yd", vector_out(py, st.yd.as_slice()))?;
    d.set_item("position", vector_out(py, st.position.as_slice()))?;
    d.set_item("J", matrix_out(py, &st.j))?;
    d.set_item("Jdot", matrix_out(py, &st.jdot))?;
    d.set_item("J_inv", matrix_out(py, &st.j_inv))?;
    d.set_item("det_J", st.det_j)?;
    d.set_item("sigma_min", st.sigma_min)?;
    d.set_item("sigma_max", st.sigma_max)?;
    d.set_item("M", matrix_out(py, &st.m))?;
    d.set_item("C", matrix_out(py, &st.c))?;
    d.set_item("G", vector_out(py, st.g.as_slice()))?;
    d.set_item("H", matrix_out(py, &st.h))?;
    d.set_item("D", matrix_out(py, &st.d))?;
    d.set_item("W", vector_out(py, st.w.as_slice()))?;
    Ok(d)
}

/// evaluate()'s dict of the redundant form.
fn redundant_dict<'py>(py: Python<'py>, st: &RedundantState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("y", vector_out(py, st.y.as_slice()))?;
    d.set_item("yd", vector_out(py, st.yd.as_slice()))?;
    d.set_item("position", vector_out(py, st.position.as_slice()))?;
    d.set_item("J", matrix_out(py, &st.j))?;
    d.set_item("Jdot", matrix_out(py, &st.jdot))?;
    d.set_item("sigma_min", st.sigma_min)?;
    d.set_item("sigma_max", st.sigma_max)?;
    d.set_item("M", matrix_out(py, &st.m))?;
    d.set_item("M_inv", matrix_out(py, &st.m_inv))?;
    d.set_item("C", matrix_out(py, &st.c))?;
    d.set_item("G", vector_out(py, st.g.as_slice()))?;
    d.set_item("Lambda", matrix_out(py, &st.lambda))?;
    d.set_item("Jbar", matrix_out(py, &st.j_bar))?;
    d.set_item("N", matrix_out(py, &st.null))?;
    d.set_item("mu", vector_out(py, st.mu.as_slice()))?;
    d.set_item("p", vector_out(py, st.p.as_slice()))?;
    d.set_item("D", matrix_out(py, &st.d))?;
    Ok(d)
}

#[pymethods]
impl PyPlanarTask {
    /// PlanarTask(model, link, active_joints, locked=None, plane=None,
    ///            singularity_threshold=1e-4, singularity_measure="smallest_singular_value",
    ///            marker=None)
    ///
    /// `active_joints`: the joint names, root first (the order of q; leaf first raises
    /// iivs.TaskError, as the CLI refuses it). Two joints: the task of (25). Three or more
    /// (every pair's axes parallel): the redundant task, whose evaluate() gives Khatib's model
    /// (Lambda, Jbar, N, ...); it takes neither a marker nor the "determinant" measure, and its
    /// inverse_kinematics returns the solution nearest the seed.
    /// `marker`: the controlled point [x, y, z] in `link`'s frame (m; None: its origin), e.g.
    /// a point off the last joint's axis when the link's origin lies on it.
    /// `locked`: {joint name: angle} for joints locked away from 0.
    /// `plane`: (origin, e1, e2), world coordinates, e1 and e2 orthonormal; None for the
    /// default plane (y are then the end link's in-plane world coordinates).
    /// `singularity_measure`: "smallest_singular_value" or "determinant" of J, and the value
    /// under which evaluate() raises.
    #[new]
    #[pyo3(signature = (model, link, active_joints, locked=None, plane=None,
                        singularity_threshold=1e-4, singularity_measure="smallest_singular_value",
                        marker=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &PyModel,
        link: &str,
        active_joints: Vec<String>,
        locked: Option<&Bound<'_, PyDict>>,
        plane: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>)>,
        singularity_threshold: f64,
        singularity_measure: &str,
        marker: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let measure = measure(singularity_measure)?;
        let shared = locks_and_plane(locked, plane)?;
        if let [a, b] = active_joints.as_slice() {
            let singularity = (measure, singularity_threshold);
            return square_task(model, link, [a, b], shared, singularity, marker);
        }
        if marker.is_some() {
            return Err(errors::value(format!(
                "marker: a task of {} active joints controls the link's origin (the redundant \
                 task has no marker point)",
                active_joints.len()
            )));
        }
        if measure == SingularityMeasure::Determinant {
            return Err(errors::value(format!(
                "singularity_measure 'determinant': J of {} active joints is not square (the \
                 redundant task uses its smallest singular value)",
                active_joints.len()
            )));
        }
        build_redundant(model, link, &active_joints, shared, singularity_threshold)
    }

    /// PlanarTask.redundant(model, link, active_joints, locked=None, plane=None,
    ///                      singularity_threshold=1e-4)
    ///
    /// The redundant form for any k >= 2 active joints, two included: evaluate() gives
    /// Khatib's task model (Lambda, Jbar, N, mu, p, D), which for two joints is (25)'s H, J^-1,
    /// 0, D yd, W, D.
    #[staticmethod]
    #[pyo3(signature = (model, link, active_joints, locked=None, plane=None,
                        singularity_threshold=1e-4))]
    fn redundant(
        model: &PyModel,
        link: &str,
        active_joints: Vec<String>,
        locked: Option<&Bound<'_, PyDict>>,
        plane: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>)>,
        singularity_threshold: f64,
    ) -> PyResult<Self> {
        let shared = locks_and_plane(locked, plane)?;
        build_redundant(model, link, &active_joints, shared, singularity_threshold)
    }

    /// The number of active joints (the length of q).
    #[getter]
    fn k(&self) -> usize {
        self.joints()
    }

    /// Whether the task is the redundant form (Khatib's model): three or more joints, or
    /// built by PlanarTask.redundant.
    #[getter]
    fn is_redundant(&self) -> bool {
        matches!(self.form, Form::Redundant(..))
    }

    /// The active joints, in the order of q (root first).
    #[getter]
    fn active_joints(&self) -> Vec<String> {
        match &self.form {
            Form::Square(t, _) => t.active_joints().to_vec(),
            Form::Redundant(t, _) => t.active_joints().to_vec(),
        }
    }

    /// The locked joints and their angles.
    #[getter]
    fn locked_joints(&self) -> Vec<(String, f64)> {
        match &self.form {
            Form::Square(t, _) => t.locked_joints().to_vec(),
            Form::Redundant(t, _) => t.locked_joints().to_vec(),
        }
    }

    /// The controlled link.
    #[getter]
    fn end_link(&self) -> &str {
        match &self.form {
            Form::Square(t, _) => t.end_link(),
            Form::Redundant(t, _) => t.end_link(),
        }
    }

    /// The controlled point [x, y, z] in the end link's frame ([0, 0, 0]: its origin; always
    /// so for the redundant form).
    #[getter]
    fn marker(&self) -> [f64; 3] {
        match &self.form {
            Form::Square(t, _) => t.marker(),
            Form::Redundant(..) => [0.0; 3],
        }
    }

    /// The reduced model of the active joints (locked joints fixed): the plant's joint space.
    #[getter]
    fn model(&self) -> PyModel {
        match &self.form {
            Form::Square(t, _) => PyModel::wrap(t.model().clone()),
            Form::Redundant(t, _) => PyModel::wrap(t.model().clone()),
        }
    }

    /// The task plane as (origin, e1, e2), world coordinates.
    #[getter]
    fn plane<'py>(&self, py: Python<'py>) -> [Bound<'py, PyArray1<f64>>; 3] {
        let p = match &self.form {
            Form::Square(t, _) => t.plane(),
            Form::Redundant(t, _) => t.plane(),
        };
        [
            vector_out(py, p.origin.as_slice()),
            vector_out(py, p.e1.as_slice()),
            vector_out(py, p.e2.as_slice()),
        ]
    }

    /// The sampling range (lower, upper) of active joint i: its limits, cut to one turn.
    fn joint_range(&self, i: usize) -> PyResult<(f64, f64)> {
        let k = self.joints();
        if i >= k {
            return Err(errors::value(format!(
                "active joint index {i} is not below the {k} active joints"
            )));
        }
        match &self.form {
            Form::Square(t, _) => t.joint_range(i),
            Form::Redundant(t, _) => t.joint_range(i),
        }
        .map_err(errors::task)
    }

    /// The full model's configuration: locked joints at their angles, the active ones at q.
    fn full_configuration<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let full = match &self.form {
            Form::Square(t, _) => t.full_configuration(&vec2(q, "q")?),
            Form::Redundant(t, _) => t.full_configuration(&dvec(q, "q", t.k())?),
        };
        Ok(vector_out(py, &full))
    }

    /// y(q): the in-plane coordinates of the end link (forward kinematics only).
    fn position<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let y = match &mut self.form {
            Form::Square(t, ws) => t.position(ws, &vec2(q, "q")?),
            Form::Redundant(t, ws) => t.position(ws, &dvec(q, "q", t.k())?),
        }
        .map_err(errors::task)?;
        Ok(vector_out(py, y.as_slice()))
    }

    /// Everything at (q, qd), as a dict of arrays (logical order, C-contiguous).
    ///
    /// Two joints: y, yd (= J qd), J (2 x 2), Jdot (dJ/dt), J_inv, det_J, sigma_min,
    /// sigma_max, position (3-D, world), the joint-space M, C, G of the two active joints, and
    /// the Cartesian model of (25): H = J^-T M J^-1, D = J^-T (C - M J^-1 dJ/dt) J^-1,
    /// W = J^-T G.
    ///
    /// Redundant (k joints): y, yd, position, J (2 x k), Jdot, sigma_min, sigma_max, M, M_inv,
    /// C (k x k), G (k), and Khatib's model: Lambda = (J M^-1 J^T)^-1 (2 x 2),
    /// Jbar = M^-1 J^T Lambda (k x 2), N = I - Jbar J (k x k; torques project with N^T),
    /// mu = Jbar^T C qd - Lambda Jdot qd, p = Jbar^T G, D = Jbar^T (C - M Jbar Jdot) Jbar; under
    /// tau = J^T F + N^T tau_0 the link obeys Lambda ydd + mu + p = F whatever tau_0.
    ///
    /// Raises iivs.TaskError near a singularity.
    fn evaluate<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        match &mut self.form {
            Form::Square(t, ws) => {
                let (q, qd) = (vec2(q, "q")?, vec2(qd, "qd")?);
                let st = t.evaluate(ws, &q, &qd).map_err(errors::task)?;
                square_dict(py, st)
            }
            Form::Redundant(t, ws) => {
                let (q, qd) = (dvec(q, "q", t.k())?, dvec(qd, "qd", t.k())?);
                let st = t.evaluate(ws, &q, &qd).map_err(errors::task)?;
                redundant_dict(py, st)
            }
        }
    }

    /// The plant: joint accelerations qdd of the reduced model under torques tau (ABA).
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a: Vec<f64> = match &mut self.form {
            Form::Square(t, ws) => {
                let (q, qd, tau) = (vec2(q, "q")?, vec2(qd, "qd")?, vec2(tau, "tau")?);
                let a = t.forward_dynamics(ws, &q, &qd, &tau);
                a.map(|a| a.as_slice().to_vec())
            }
            Form::Redundant(t, ws) => {
                let k = t.k();
                let (q, qd) = (dvec(q, "q", k)?, dvec(qd, "qd", k)?);
                let a = t.forward_dynamics(ws, &q, &qd, &dvec(tau, "tau", k)?);
                a.map(|a| a.as_slice().to_vec())
            }
        }
        .map_err(errors::task)?;
        Ok(vector_out(py, &a))
    }

    /// tau = J(q)^T F: the joint torques of a Cartesian force F (the redundant form evaluates
    /// the task at q, and raises iivs.TaskError near a singularity).
    fn force_to_torque<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = vec2(force, "force")?;
        let tau: Vec<f64> = match &mut self.form {
            Form::Square(t, ws) => {
                let tau = t.force_to_torque(ws, &vec2(q, "q")?, &f);
                tau.map(|t| t.as_slice().to_vec())
            }
            Form::Redundant(t, ws) => {
                let q = dvec(q, "q", t.k())?;
                let st = t.evaluate(ws, &q, &DVector::zeros(t.k()));
                st.map(|st| st.j.tr_mul(&f).as_slice().to_vec())
            }
        }
        .map_err(errors::task)?;
        Ok(vector_out(py, &tau))
    }

    /// Joint angles q within the limits with y(q) = target (to 1e-9 m), by damped Newton from
    /// `seed` (default zeros, clamped into the limits) and then from a grid of seeds; raises
    /// iivs.TaskError if the target is out of reach. With three or more joints the solutions
    /// form a family: the one locally nearest the seed (k angles) is returned.
    #[pyo3(signature = (target, seed=None))]
    fn inverse_kinematics<'py>(
        &self,
        py: Python<'py>,
        target: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let task = match &self.form {
            Form::Square(t, _) => t,
            Form::Redundant(t, _) => {
                let target = vec2(target, "target")?;
                let seed = match seed {
                    Some(s) => dvec(s, "seed", t.k())?,
                    None => DVector::zeros(t.k()),
                };
                let q = t.inverse_kinematics(&target, &seed).map_err(errors::task)?;
                return Ok(vector_out(py, q.as_slice()));
            }
        };
        let target = vec2(target, "target")?;
        let seed = match seed {
            Some(s) => vec2(s, "seed")?,
            None => Vector2::zeros(),
        };
        let q = task
            .inverse_kinematics(&target, &seed)
            .map_err(errors::task)?;
        Ok(vector_out(py, q.as_slice()))
    }

    fn __repr__(&self) -> String {
        match &self.form {
            Form::Square(t, _) => format!(
                "iivs.PlanarTask('{}', link='{}', active_joints={:?})",
                t.robot_name(),
                t.end_link(),
                t.active_joints()
            ),
            Form::Redundant(t, _) => format!(
                "iivs.PlanarTask(link='{}', active_joints={:?}, redundant)",
                t.end_link(),
                t.active_joints()
            ),
        }
    }
}

/// The uncalibrated camera of (1): y_c = K_p y + y_c0, K_p nonsingular.
#[pyclass(frozen, name = "Camera", module = "iivs")]
pub struct PyCamera {
    pub inner: Camera,
}

#[pymethods]
impl PyCamera {
    /// Camera(kp, yc0=None): K_p a 2 x 2 array, y_c0 two numbers (default zero).
    #[new]
    #[pyo3(signature = (kp, yc0=None))]
    fn new(kp: &Bound<'_, PyAny>, yc0: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let k = Arg::new(kp, "kp")?.matrix_of(2, 2)?;
        let yc0 = match yc0 {
            Some(y) => vec2(y, "yc0")?,
            None => Vector2::zeros(),
        };
        Camera::from_matrix(Matrix2::new(k[0], k[1], k[2], k[3]), yc0)
            .map(|inner| Self { inner })
            .map_err(errors::vision)
    }

    /// The paper's K_p of (71): rotation phi, second image axis scaled by h, y_c0 = 0.
    #[staticmethod]
    fn from_rotation_and_discrepancy(phi: f64, h: f64) -> PyResult<Self> {
        Camera::from_rotation_and_discrepancy(phi, h)
            .map(|inner| Self { inner })
            .map_err(errors::vision)
    }

    /// K_p of (1).
    #[getter]
    fn kp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.kp())
    }

    /// The bias y_c0 of (1).
    #[getter]
    fn yc0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.yc0().as_slice())
    }

    /// The ideal parameters theta* of (6): row-major vec of -K_p^-1.
    #[getter]
    fn theta_star<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.theta_star().as_slice())
    }

    /// Image position of a workspace point: y_c = K_p y + y_c0.
    fn project<'py>(
        &self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(vector_out(
            py,
            self.inner.project(&vec2(y, "y")?).as_slice(),
        ))
    }

    /// Image velocity of a workspace velocity: dy_c/dt = K_p dy/dt.
    fn project_velocity<'py>(
        &self,
        py: Python<'py>,
        yd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(vector_out(
            py,
            self.inner.project_velocity(&vec2(yd, "yd")?).as_slice(),
        ))
    }

    /// The workspace point seen at image position y_c: K_p^-1 (y_c - y_c0).
    fn unproject<'py>(
        &self,
        py: Python<'py>,
        y_c: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(vector_out(
            py,
            self.inner.unproject(&vec2(y_c, "y_c")?).as_slice(),
        ))
    }

    fn __repr__(&self) -> String {
        let k = self.inner.kp();
        let b = self.inner.yc0();
        format!(
            "iivs.Camera(kp=[[{}, {}], [{}, {}]], yc0=[{}, {}])",
            k[(0, 0)],
            k[(0, 1)],
            k[(1, 0)],
            k[(1, 1)],
            b[0],
            b[1]
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPlanarTask>()?;
    m.add_class::<PyCamera>()?;
    Ok(())
}
