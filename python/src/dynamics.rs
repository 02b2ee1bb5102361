//! `Model`, `Data` and the rigid-body algorithms, in Pinocchio's names and argument order
//! (`rnea(model, data, q, v, a)`), plus batch forms over (N, nv) arrays that run with the GIL
//! released.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use iivs::algorithms::{self, ReferenceFrame};
use iivs::nalgebra::{Matrix4, Vector3};
use iivs::spatial::Se3;
use iivs::{Data, DynamicsError, Model};
use numpy::{PyArray1, PyArray2, PyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{self, array_out, matrix_out, vector_out, Arg};
use crate::errors;

static NEXT_MODEL: AtomicU64 = AtomicU64::new(1);

/// A URDF manipulator: an immutable kinematic tree with one coordinate per moving joint
/// (revolute, continuous or prismatic; fixed joints merged), fixed base.
#[pyclass(frozen, name = "Model", module = "iivs")]
pub struct PyModel {
    pub inner: Arc<Model>,
    /// Identifies the model a `Data` was made for.
    pub id: u64,
}

impl PyModel {
    pub fn wrap(model: Model) -> Self {
        Self {
            inner: Arc::new(model),
            id: NEXT_MODEL.fetch_add(1, Ordering::Relaxed),
        }
    }
}

/// A frame given by name (a URDF link) or by index.
pub fn frame_index(model: &Model, frame: &Bound<'_, PyAny>) -> PyResult<usize> {
    if let Ok(name) = frame.extract::<String>() {
        return model.frame_id(&name).ok_or_else(|| {
            errors::value(format!(
                "{} (frames: {})",
                DynamicsError::UnknownFrame(name),
                model
                    .frames
                    .iter()
                    .map(|f| f.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        });
    }
    let i: i64 = frame
        .extract()
        .map_err(|_| errors::value("frame must be a link name (str) or a frame index (int)"))?;
    match usize::try_from(i) {
        Ok(f) if f < model.frames.len() => Ok(f),
        Ok(f) => Err(errors::dynamics(DynamicsError::FrameIndex(f))),
        Err(_) => Err(errors::value(format!("frame index {i} is out of range"))),
    }
}

fn reference_frame(rf: &str) -> PyResult<ReferenceFrame> {
    rf.to_ascii_lowercase().parse().map_err(errors::value)
}

fn homogeneous(m: &Se3) -> Matrix4<f64> {
    let mut h = Matrix4::identity();
    h.fixed_view_mut::<3, 3>(0, 0).copy_from(&m.rot);
    h.fixed_view_mut::<3, 1>(0, 3).copy_from(&m.trans);
    h
}

#[pymethods]
impl PyModel {
    /// Loads a URDF file. Raises FileNotFoundError if it cannot be read and iivs.UrdfError if
    /// it is not a supported URDF (the message names the element).
    #[staticmethod]
    fn from_urdf(path: PathBuf) -> PyResult<Self> {
        Model::from_urdf_file(&path)
            .map(Self::wrap)
            .map_err(errors::model)
    }

    /// Builds the model from URDF text.
    #[staticmethod]
    fn from_urdf_string(text: &str) -> PyResult<Self> {
        Model::from_urdf_str(text)
            .map(Self::wrap)
            .map_err(errors::model)
    }

    /// The robot's name in the URDF.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Number of configuration coordinates: one per moving joint (a continuous joint is one
    /// angle, not Pinocchio's cos/sin pair), so nq == nv.
    #[getter]
    fn nq(&self) -> usize {
        self.inner.nv()
    }

    /// Number of velocity coordinates (degrees of freedom).
    #[getter]
    fn nv(&self) -> usize {
        self.inner.nv()
    }

    /// The moving joints, in coordinate order (parents before children).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Each moving joint's URDF type ("revolute", "continuous" or "prismatic").
    #[getter]
    fn joint_kinds(&self) -> Vec<&'static str> {
        self.inner.joints.iter().map(|j| j.kind.as_str()).collect()
    }

    /// Every frame (one per URDF link), in index order.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.inner.frames.iter().map(|f| f.name.clone()).collect()
    }

    /// Gravity in the world frame (default (0, 0, -9.81)).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.gravity.as_slice())
    }

    /// Lower position limits of the joints (-inf where the URDF gives none).
    #[getter]
    fn lower_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.inner.joints.iter().map(|j| j.limits.lower).collect();
        vector_out(py, &v)
    }

    /// Upper position limits of the joints (inf where the URDF gives none).
    #[getter]
    fn upper_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.inner.joints.iter().map(|j| j.limits.upper).collect();
        vector_out(py, &v)
    }

    /// Effort limits of the joints (inf where the URDF gives none).
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.inner.joints.iter().map(|j| j.limits.effort).collect();
        vector_out(py, &v)
    }

    /// Velocity limits of the joints (inf where the URDF gives none).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self
            .inner
            .joints
            .iter()
            .map(|j| j.limits.velocity)
            .collect();
        vector_out(py, &v)
    }

    /// Non-fatal findings of the URDF loader (mimic joints, massless bodies, ...).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    /// Index of a moving joint in the coordinates; ValueError if there is none of that name.
    fn joint_id(&self, name: &str) -> PyResult<usize> {
        self.inner.joint_id(name).ok_or_else(|| {
            errors::value(format!(
                "no joint named '{name}' in the model (moving joints: {})",
                self.inner.joint_names().join(", ")
            ))
        })
    }

    /// Index of a frame (URDF link); ValueError if there is none of that name.
    fn frame_id(&self, name: &Bound<'_, PyAny>) -> PyResult<usize> {
        frame_index(&self.inner, name)
    }

    /// A new Data (the algorithms' buffers) for this model.
    fn create_data(&self) -> PyData {
        PyData {
            inner: Data::new(&self.inner),
            model_id: self.id,
        }
    }

    /// A copy with another gravity vector (3 numbers, world frame).
    fn with_gravity(&self, gravity: &Bound<'_, PyAny>) -> PyResult<Self> {
        let a = Arg::new(gravity, "gravity")?;
        let g = a.vector_of(3)?;
        Ok(Self::wrap(
            (*self.inner)
                .clone()
                .with_gravity(Vector3::new(g[0], g[1], g[2])),
        ))
    }

    /// A copy with each URDF link's mass and rotational inertia (about its centre of mass)
    /// scaled: `scale` is one factor for every link, or a dict {link name: factor} (links not
    /// named keep factor 1). Models a plant that differs from the nominal model.
    fn with_scaled_links(&self, scale: &Bound<'_, PyAny>) -> PyResult<Self> {
        let model = (*self.inner).clone();
        if let Ok(k) = scale.extract::<f64>() {
            let scaled = model.with_scaled_links(|_| k).map_err(errors::value_of)?;
            return Ok(Self::wrap(scaled));
        }
        let dict = scale
            .cast::<PyDict>()
            .map_err(|_| errors::value("scale must be a number or a dict {link: factor}"))?;
        let mut factors = std::collections::HashMap::new();
        for (k, v) in dict.iter() {
            let link: String = k.extract()?;
            if model.frame_id(&link).is_none() {
                return Err(errors::value(format!(
                    "no link named '{link}' in the model"
                )));
            }
            factors.insert(link, v.extract::<f64>()?);
        }
        let scaled = model
            .with_scaled_links(|l| factors.get(l).copied().unwrap_or(1.0))
            .map_err(errors::value_of)?;
        Ok(Self::wrap(scaled))
    }

    fn __repr__(&self) -> String {
        format!(
            "iivs.Model('{}', nv={}, joints=[{}])",
            self.inner.name,
            self.inner.nv(),
            self.inner.joint_names().join(", ")
        )
    }
}

/// The buffers the algorithms write (one per model and thread). After a call the results are
/// readable here too, under Pinocchio's names: tau, M, C, g, nle, ddq, J, dJ, oMi, oMf.
#[pyclass(name = "Data", module = "iivs")]
pub struct PyData {
    pub inner: Data,
    pub model_id: u64,
}

#[pymethods]
impl PyData {
    /// Joint torques of the last rnea.
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.tau.as_slice())
    }
    /// Mass matrix of the last crba (full, symmetric).
    #[getter(M)]
    fn m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.m)
    }
    /// Coriolis matrix of the last coriolis_matrix.
    #[getter(C)]
    fn c<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.c)
    }
    /// Generalized gravity of the last generalized_gravity.
    #[getter]
    fn g<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.g.as_slice())
    }
    /// Nonlinear effects of the last nonlinear_effects.
    #[getter]
    fn nle<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.nle.as_slice())
    }
    /// Joint accelerations of the last aba.
    #[getter]
    fn ddq<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector_out(py, self.inner.ddq.as_slice())
    }
    /// Frame Jacobian of the last frame_jacobian or frame_jacobian_time_variation.
    #[getter(J)]
    fn j<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.j)
    }
    /// Its time derivative (last frame_jacobian_time_variation).
    #[getter(dJ)]
    fn dj<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_out(py, &self.inner.jdot)
    }
    /// World placements (4 x 4 homogeneous) of the joint frames after forward_kinematics.
    #[getter(oMi)]
    fn o_m_i<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            self.inner
                .o_m_i
                .iter()
                .map(|m| matrix_out(py, &homogeneous(m))),
        )
    }
    /// World placements (4 x 4 homogeneous) of every frame after forward_kinematics.
    #[getter(oMf)]
    fn o_m_f<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            self.inner
                .o_m_f
                .iter()
                .map(|m| matrix_out(py, &homogeneous(m))),
        )
    }
}

fn check_data(model: &PyModel, data: &PyData) -> PyResult<()> {
    if data.model_id == model.id {
        Ok(())
    } else {
        Err(errors::value(
            "data was created for another model: use model.create_data()",
        ))
    }
}

/// Recursive Newton-Euler: tau = M(q) a + C(q, v) v + G(q) (inverse dynamics). Also in data.tau.
#[pyfunction]
pub fn rnea<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    a: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    check_data(model, &data)?;
    let (q, v, a) = (Arg::new(q, "q")?, Arg::new(v, "v")?, Arg::new(a, "a")?);
    let tau = algorithms::rnea(
        &model.inner,
        &mut data.inner,
        &q.vector()?,
        &v.vector()?,
        &a.vector()?,
    )
    .map_err(errors::dynamics)?;
    Ok(vector_out(py, tau.as_slice()))
}

/// Composite rigid-body algorithm: the joint-space mass matrix M(q), full and symmetric (unlike
/// Pinocchio's crba, which fills only the upper triangle). Also in data.M.
#[pyfunction]
pub fn crba<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_data(model, &data)?;
    let q = Arg::new(q, "q")?;
    let m =
        algorithms::crba(&model.inner, &mut data.inner, &q.vector()?).map_err(errors::dynamics)?;
    Ok(matrix_out(py, m))
}

/// The Coriolis matrix C(q, v): C v is the Coriolis and centrifugal torque and dM/dt = C + C^T
/// (Pinocchio's computeCoriolisMatrix convention). Also in data.C.
#[pyfunction]
pub fn coriolis_matrix<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_data(model, &data)?;
    let (q, v) = (Arg::new(q, "q")?, Arg::new(v, "v")?);
    let c = algorithms::coriolis_matrix(&model.inner, &mut data.inner, &q.vector()?, &v.vector()?)
        .map_err(errors::dynamics)?;
    Ok(matrix_out(py, c))
}

/// Generalized gravity G(q) (the torque holding the arm still against gravity). Also in data.g.
#[pyfunction]
pub fn generalized_gravity<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    check_data(model, &data)?;
    let q = Arg::new(q, "q")?;
    let g = algorithms::generalized_gravity(&model.inner, &mut data.inner, &q.vector()?)
        .map_err(errors::dynamics)?;
    Ok(vector_out(py, g.as_slice()))
}

/// Nonlinear effects C(q, v) v + G(q). Also in data.nle.
#[pyfunction]
pub fn nonlinear_effects<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    check_data(model, &data)?;
    let (q, v) = (Arg::new(q, "q")?, Arg::new(v, "v")?);
    let nle =
        algorithms::nonlinear_effects(&model.inner, &mut data.inner, &q.vector()?, &v.vector()?)
            .map_err(errors::dynamics)?;
    Ok(vector_out(py, nle.as_slice()))
}

/// Articulated-body algorithm (forward dynamics): the accelerations ddq with
/// M(q) ddq + C(q, v) v + G(q) = tau. Also in data.ddq.
#[pyfunction]
pub fn aba<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    check_data(model, &data)?;
    let (q, v, tau) = (Arg::new(q, "q")?, Arg::new(v, "v")?, Arg::new(tau, "tau")?);
    let ddq = algorithms::aba(
        &model.inner,
        &mut data.inner,
        &q.vector()?,
        &v.vector()?,
        &tau.vector()?,
    )
    .map_err(errors::dynamics)?;
    Ok(vector_out(py, ddq.as_slice()))
}

/// Placements of every joint and frame at q (data.oMi, data.oMf); with v, the body twists as
/// well. Returns None, as Pinocchio's forwardKinematics.
#[pyfunction]
#[pyo3(signature = (model, data, q, v=None))]
pub fn forward_kinematics(
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'_, PyAny>,
    v: Option<&Bound<'_, PyAny>>,
) -> PyResult<()> {
    check_data(model, &data)?;
    let q = Arg::new(q, "q")?;
    match v {
        Some(v) => {
            let v = Arg::new(v, "v")?;
            algorithms::forward_kinematics_velocity(
                &model.inner,
                &mut data.inner,
                &q.vector()?,
                &v.vector()?,
            )
        }
        None => algorithms::forward_kinematics(&model.inner, &mut data.inner, &q.vector()?),
    }
    .map_err(errors::dynamics)?;
    algorithms::update_frame_placements(&model.inner, &mut data.inner);
    Ok(())
}

/// World placement of a frame (a link name or index) as a 4 x 4 homogeneous matrix, from the
/// joint placements of the last forward_kinematics, or at q when q is given.
#[pyfunction]
#[pyo3(signature = (model, data, frame, q=None))]
pub fn frame_placement<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    frame: &Bound<'py, PyAny>,
    q: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_data(model, &data)?;
    let f = frame_index(&model.inner, frame)?;
    if let Some(q) = q {
        let q = Arg::new(q, "q")?;
        algorithms::forward_kinematics(&model.inner, &mut data.inner, &q.vector()?)
            .map_err(errors::dynamics)?;
    }
    let m = algorithms::frame_placement(&model.inner, &data.inner, f).map_err(errors::dynamics)?;
    data.inner.o_m_f[f] = m;
    Ok(matrix_out(py, &homogeneous(&m)))
}

/// The 6 x nv Jacobian of a frame at q, rows [linear; angular], in `reference_frame`:
/// "local_world_aligned" (world axes at the frame's origin, the default), "local" or "world"
/// (Pinocchio's meanings). Also in data.J.
#[pyfunction]
#[pyo3(signature = (model, data, q, frame, reference_frame="local_world_aligned"))]
pub fn frame_jacobian<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    frame: &Bound<'py, PyAny>,
    reference_frame: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_data(model, &data)?;
    let f = frame_index(&model.inner, frame)?;
    let rf = self::reference_frame(reference_frame)?;
    let q = Arg::new(q, "q")?;
    let j = algorithms::frame_jacobian(&model.inner, &mut data.inner, &q.vector()?, f, rf)
        .map_err(errors::dynamics)?;
    Ok(matrix_out(py, j))
}

/// dJ/dt, the time derivative of frame_jacobian along (q, v), in the same reference frame.
/// Also in data.dJ (and the Jacobian itself in data.J).
#[pyfunction]
#[pyo3(signature = (model, data, q, v, frame, reference_frame="local_world_aligned"))]
pub fn frame_jacobian_time_variation<'py>(
    py: Python<'py>,
    model: &PyModel,
    mut data: PyRefMut<'_, PyData>,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    frame: &Bound<'py, PyAny>,
    reference_frame: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    check_data(model, &data)?;
    let f = frame_index(&model.inner, frame)?;
    let rf = self::reference_frame(reference_frame)?;
    let (q, v) = (Arg::new(q, "q")?, Arg::new(v, "v")?);
    let dj = algorithms::frame_jacobian_time_variation(
        &model.inner,
        &mut data.inner,
        &q.vector()?,
        &v.vector()?,
        f,
        rf,
    )
    .map_err(errors::dynamics)?;
    Ok(matrix_out(py, dj))
}

// ---------------------------------------------------------------------------------------------
// Batch forms.
// ---------------------------------------------------------------------------------------------

/// Runs `f` on every row of the (N, nv) inputs with the GIL released; `f` writes `width` numbers
/// per row. Rows are copied first, so Python cannot change them while Rust reads. The output's
/// size is checked against [`arrays::MAX_ARRAY_BYTES`] before anything is copied.
fn batch<'py, const K: usize>(
    py: Python<'py>,
    model: &PyModel,
    inputs: [(&Bound<'py, PyAny>, &'static str); K],
    row_shape: &[usize],
    f: impl Fn(&Model, &mut Data, [&[f64]; K], &mut [f64]) -> Result<(), DynamicsError> + Send,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    let args = inputs
        .iter()
        .map(|(x, what)| Arg::new(x, what))
        .collect::<PyResult<Vec<_>>>()?;
    let n = batch_rows(&args, &inputs, nv)?;
    let mut shape = vec![n];
    shape.extend_from_slice(row_shape);
    let width: usize = row_shape.iter().product();
    let size = arrays::elements(&shape).unwrap_or(usize::MAX);
    let mut out = arrays::buffer(size, "the batch's output")?;
    let columns = args
        .iter()
        .map(|a| Ok(a.rows_of(nv)?.1))
        .collect::<PyResult<Vec<_>>>()?;
    let m = model.inner.clone();
    let out = py.detach(move || -> Result<Vec<f64>, String> {
        let mut data = Data::new(&m);
        for k in 0..n {
            let rows: [&[f64]; K] = std::array::from_fn(|i| &columns[i][k * nv..(k + 1) * nv]);
            f(&m, &mut data, rows, &mut out[k * width..(k + 1) * width])
                .map_err(|e| format!("row {k}: {e}"))?;
        }
        Ok(out)
    });
    let out = out.map_err(errors::value)?;
    array_out(py, &shape, out)
}

/// The common number of rows of a batch's (N, nv) inputs (shapes checked, nothing copied).
fn batch_rows<const K: usize>(
    args: &[Arg<'_>],
    inputs: &[(&Bound<'_, PyAny>, &'static str); K],
    nv: usize,
) -> PyResult<usize> {
    let mut n_rows = None;
    for (a, (_, what)) in args.iter().zip(inputs) {
        let n = a.rows_shape(nv)?;
        match n_rows {
            Some(m) if m != n => {
                return Err(errors::value(format!(
                    "{what} has {n} rows, the first input has {m}: give one row per state"
                )))
            }
            _ => n_rows = Some(n),
        }
    }
    Ok(n_rows.unwrap_or(0))
}

/// Copies a column-major nalgebra matrix into a row-major slice.
fn rows_into<R: iivs::nalgebra::Dim, C: iivs::nalgebra::Dim, S>(
    m: &iivs::nalgebra::Matrix<f64, R, C, S>,
    out: &mut [f64],
) where
    S: iivs::nalgebra::RawStorage<f64, R, C>,
{
    let c = m.ncols();
    for i in 0..m.nrows() {
        for j in 0..c {
            out[i * c + j] = m[(i, j)];
        }
    }
}

/// rnea over N states: q, v, a are (N, nv); returns tau as (N, nv). GIL released.
#[pyfunction]
pub fn rnea_batch<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    a: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    batch(
        py,
        model,
        [(q, "q"), (v, "v"), (a, "a")],
        &[nv],
        |m, d, [q, v, a], out| {
            out.copy_from_slice(algorithms::rnea(m, d, q, v, a)?.as_slice());
            Ok(())
        },
    )
}

/// crba over N configurations: q is (N, nv); returns M as (N, nv, nv). GIL released.
#[pyfunction]
pub fn crba_batch<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    batch(py, model, [(q, "q")], &[nv, nv], |m, d, [q], out| {
        rows_into(algorithms::crba(m, d, q)?, out);
        Ok(())
    })
}

/// coriolis_matrix over N states: q, v are (N, nv); returns C as (N, nv, nv). GIL released.
#[pyfunction]
pub fn coriolis_matrix_batch<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    batch(
        py,
        model,
        [(q, "q"), (v, "v")],
        &[nv, nv],
        |m, d, [q, v], out| {
            rows_into(algorithms::coriolis_matrix(m, d, q, v)?, out);
            Ok(())
        },
    )
}

/// generalized_gravity over N configurations: q is (N, nv); returns G as (N, nv). GIL released.
#[pyfunction]
pub fn generalized_gravity_batch<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    batch(py, model, [(q, "q")], &[nv], |m, d, [q], out| {
        out.copy_from_slice(algorithms::generalized_gravity(m, d, q)?.as_slice());
        Ok(())
    })
}

/// nonlinear_effects over N states: q, v are (N, nv); returns C v + G as (N, nv). GIL released.
#[pyfunction]
pub fn nonlinear_effects_batch<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    batch(
        py,
        model,
        [(q, "q"), (v, "v")],
        &[nv],
        |m, d, [q, v], out| {
            out.copy_from_slice(algorithms::nonlinear_effects(m, d, q, v)?.as_slice());
            Ok(())
        },
    )
}

/// aba over N states: q, v, tau are (N, nv); returns ddq as (N, nv). GIL released.
#[pyfunction]
pub fn aba_batch<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    v: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    batch(
        py,
        model,
        [(q, "q"), (v, "v"), (tau, "tau")],
        &[nv],
        |m, d, [q, v, tau], out| {
            out.copy_from_slice(algorithms::aba(m, d, q, v, tau)?.as_slice());
            Ok(())
        },
    )
}

/// frame_jacobian over N configurations: q is (N, nv); returns J as (N, 6, nv). GIL released.
#[pyfunction]
#[pyo3(signature = (model, q, frame, reference_frame="local_world_aligned"))]
pub fn frame_jacobian_batch<'py>(
    py: Python<'py>,
    model: &PyModel,
    q: &Bound<'py, PyAny>,
    frame: &Bound<'py, PyAny>,
    reference_frame: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let nv = model.inner.nv();
    let f = frame_index(&model.inner, frame)?;
    let rf = self::reference_frame(reference_frame)?;
    batch(py, model, [(q, "q")], &[6, nv], move |m, d, [q], out| {
        rows_into(algorithms::frame_jacobian(m, d, q, f, rf)?, out);
        Ok(())
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_class::<PyData>()?;
    m.add_function(wrap_pyfunction!(rnea, m)?)?;
    m.add_function(wrap_pyfunction!(crba, m)?)?;
    m.add_function(wrap_pyfunction!(coriolis_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(generalized_gravity, m)?)?;
    m.add_function(wrap_pyfunction!(nonlinear_effects, m)?)?;
    m.add_function(wrap_pyfunction!(aba, m)?)?;
    m.add_function(wrap_pyfunction!(forward_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(frame_placement, m)?)?;
    m.add_function(wrap_pyfunction!(frame_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(frame_jacobian_time_variation, m)?)?;
    m.add_function(wrap_pyfunction!(rnea_batch, m)?)?;
    m.add_function(wrap_pyfunction!(crba_batch, m)?)?;
    m.add_function(wrap_pyfunction!(coriolis_matrix_batch, m)?)?;
    m.add_function(wrap_pyfunction!(generalized_gravity_batch, m)?)?;
    m.add_function(wrap_pyfunction!(nonlinear_effects_batch, m)?)?;
    m.add_function(wrap_pyfunction!(aba_batch, m)?)?;
    m.add_function(wrap_pyfunction!(frame_jacobian_batch, m)?)?;
    Ok(())
}
