//! `PlanarTask` (the task space of the paper's (25)) and `Camera` (the uncalibrated camera of (1)).

use iivs::nalgebra::{Matrix2, Vector2, Vector3};
use iivs::task::{PlanarTask, PlanarTaskSpec, SingularityMeasure, TaskPlane, TaskWorkspace};
use iivs::vision::Camera;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{matrix_out, vec2, vector_out, Arg};
use crate::dynamics::PyModel;
use crate::errors;

/// The planar task of (25): the origin of link `link` (or the point `marker` in its frame), driven in a plane by the two active
/// joints, every other joint locked (at its angle in `locked`, else 0). Construction checks that
/// the arm is planar-projectable (raises iivs.TaskError with the numbers if not).
#[pyclass(name = "PlanarTask", module = "iivs")]
pub struct PyPlanarTask {
    pub task: PlanarTask,
    ws: TaskWorkspace,
}

impl PyPlanarTask {
    pub fn wrap(task: PlanarTask) -> Self {
        let ws = task.workspace();
        Self { task, ws }
    }
}

fn vec3(x: &Bound<'_, PyAny>, what: &'static str) -> PyResult<Vector3<f64>> {
    let a = Arg::new(x, what)?;
    let v = a.vector_of(3)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

#[pymethods]
impl PyPlanarTask {
    /// PlanarTask(model, link, active_joints, locked=None, plane=None,
    ///            singularity_threshold=1e-4, singularity_measure="smallest_singular_value",
    ///            marker=None)
    ///
    /// `active_joints`: two joint names, root first (the order of q; leaf first raises
    /// iivs.TaskError, as the CLI refuses it).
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
        active_joints: [String; 2],
        locked: Option<&Bound<'_, PyDict>>,
        plane: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>)>,
        singularity_threshold: f64,
        singularity_measure: &str,
        marker: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let measure = match singularity_measure {
            "smallest_singular_value" => SingularityMeasure::SmallestSingularValue,
            "determinant" => SingularityMeasure::Determinant,
            other => {
                return Err(errors::value(format!(
                    "unknown singularity_measure '{other}' (smallest_singular_value, determinant)"
                )))
            }
        };
        let mut spec = PlanarTaskSpec::new(link, [&active_joints[0], &active_joints[1]])
            .with_singularity(measure, singularity_threshold);
        if let Some(locked) = locked {
            for (k, v) in locked.iter() {
                spec = spec.lock(&k.extract::<String>()?, v.extract()?);
            }
        }
        if let Some((o, e1, e2)) = plane {
            spec = spec.with_plane(TaskPlane {
                origin: vec3(&o, "plane origin")?,
                e1: vec3(&e1, "plane e1")?,
                e2: vec3(&e2, "plane e2")?,
            });
        }
        if let Some(m) = marker {
            spec = spec.with_marker(vec3(m, "marker")?.into());
        }
        let task = PlanarTask::new(&model.inner, &spec).map_err(errors::task)?;
        Ok(Self::wrap(task))
    }

    /// The two active joints, in the order of q (root first).
    #[getter]
    fn active_joints(&self) -> Vec<String> {
        self.task.active_joints().to_vec()
    }

    /// The locked joints and their angles.
    #[getter]
    fn locked_joints(&self) -> Vec<(String, f64)> {
        self.task.locked_joints().to_vec()
    }

    /// The controlled link.
    #[getter]
    fn end_link(&self) -> &str {
        self.task.end_link()
    }

    /// The controlled point [x, y, z] in the end link's frame ([0, 0, 0]: its origin).
    #[getter]
    fn marker(&self) -> [f64; 3] {
        self.task.marker()
    }

    /// The reduced two-joint model (locked joints fixed): the plant's joint space.
    #[getter]
    fn model(&self) -> PyModel {
        PyModel::wrap(self.task.model().clone())
    }

    /// The task plane as (origin, e1, e2), world coordinates.
    #[getter]
    fn plane<'py>(&self, py: Python<'py>) -> [Bound<'py, PyArray1<f64>>; 3] {
        let p = self.task.plane();
        [
            vector_out(py, p.origin.as_slice()),
            vector_out(py, p.e1.as_slice()),
            vector_out(py, p.e2.as_slice()),
        ]
    }

    /// The sampling range (lower, upper) of active joint i: its limits, cut to one turn.
    fn joint_range(&self, i: usize) -> PyResult<(f64, f64)> {
        if i > 1 {
            return Err(errors::value(format!(
                "active joint index {i} is not 0 or 1"
            )));
        }
        self.task.joint_range(i).map_err(errors::task)
    }

    /// The full model's configuration: locked joints at their angles, the active ones at q.
    fn full_configuration<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec2(q, "q")?;
        Ok(vector_out(py, &self.task.full_configuration(&q)))
    }

    /// y(q): the in-plane coordinates of the end link (forward kinematics only).
    fn position<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec2(q, "q")?;
        let y = self.task.position(&mut self.ws, &q).map_err(errors::task)?;
        Ok(vector_out(py, y.as_slice()))
    }

    /// Everything at (q, qd), as a dict of arrays: y, yd (= J qd), J (2 x 2), Jdot (dJ/dt),
    /// J_inv, det_J, sigma_min, sigma_max, position (3-D, world), the joint-space M, C, G of the
    /// two active joints, and the Cartesian model of (25): H = J^-T M J^-1,
    /// D = J^-T (C - M J^-1 dJ/dt) J^-1, W = J^-T G. Raises iivs.TaskError near a singularity.
    fn evaluate<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (q, qd) = (vec2(q, "q")?, vec2(qd, "qd")?);
        let st = self
            .task
            .evaluate(&mut self.ws, &q, &qd)
            .map_err(errors::task)?;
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

    /// The plant: joint accelerations qdd of the reduced model under torques tau (ABA).
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd, tau) = (vec2(q, "q")?, vec2(qd, "qd")?, vec2(tau, "tau")?);
        let a = self
            .task
            .forward_dynamics(&mut self.ws, &q, &qd, &tau)
            .map_err(errors::task)?;
        Ok(vector_out(py, a.as_slice()))
    }

    /// tau = J(q)^T F: the joint torques of a Cartesian force F.
    fn force_to_torque<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, f) = (vec2(q, "q")?, vec2(force, "force")?);
        let tau = self
            .task
            .force_to_torque(&mut self.ws, &q, &f)
            .map_err(errors::task)?;
        Ok(vector_out(py, tau.as_slice()))
    }

    /// Joint angles q within the limits with y(q) = target (to 1e-9 m), by damped Newton from
    /// `seed` and then from a grid of seeds; raises iivs.TaskError if the target is out of reach.
    #[pyo3(signature = (target, seed=None))]
    fn inverse_kinematics<'py>(
        &self,
        py: Python<'py>,
        target: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let target = vec2(target, "target")?;
        let seed = match seed {
            Some(s) => vec2(s, "seed")?,
            None => Vector2::zeros(),
        };
        let q = self
            .task
            .inverse_kinematics(&target, &seed)
            .map_err(errors::task)?;
        Ok(vector_out(py, q.as_slice()))
    }

    fn __repr__(&self) -> String {
        format!(
            "iivs.PlanarTask('{}', link='{}', active_joints={:?})",
            self.task.robot_name(),
            self.task.end_link(),
            self.task.active_joints()
        )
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
