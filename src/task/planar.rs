//! [`PlanarTask`]: the planar Cartesian model (25) of any URDF arm with two active joints.

use nalgebra::{Matrix2, Matrix3x2, Matrix6, Matrix6x2, Vector2, Vector3, Vector6};

use super::pairs::{axes_plane, line_angle, AxesFault};
use super::parallel_axes::ParallelAxes;
use super::TaskError;
use crate::algorithms::{
    aba, coriolis_matrix, crba_and_nonlinear_effects, forward_kinematics, frame_jacobian,
    frame_jacobian_time_variation, frame_jacobian_time_variation_at_velocities, frame_placement,
    generalized_gravity, mass_coriolis_gravity, ReferenceFrame,
};
use crate::multibody::{Data, Frame, JointKind, Model};
use crate::spatial::{BodyCoriolis, OriginInertia};
use crate::spatial::{Motion, Se3};

/// How nearness to a singular Jacobian is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SingularityMeasure {
    /// `|det J|` (m^2 for two revolute joints; the quantity in the paper's (70)).
    Determinant,
    /// The smallest singular value of `J` (m/rad for revolute joints): `1 / |J^-1|`.
    #[default]
    SmallestSingularValue,
}

/// A task plane: an origin and two orthonormal in-plane axes, all in world coordinates.
/// The in-plane coordinates of a world point `p` are `y = [e1 . (p - origin), e2 . (p - origin)]`;
/// the plane's normal is `n = e1 x e2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskPlane {
    pub origin: Vector3<f64>,
    pub e1: Vector3<f64>,
    pub e2: Vector3<f64>,
}

impl TaskPlane {
    pub fn normal(&self) -> Vector3<f64> {
        self.e1.cross(&self.e2)
    }
}

/// Tolerances of the planar-projectability checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarTolerances {
    /// Largest angle (rad) between axes that must be parallel, or of an axis that must lie in
    /// the plane out of it (default 1e-4: real URDFs round their rotations, 1.5708 for pi/2, to
    /// about 4e-6 rad a joint).
    pub angle: f64,
    /// Largest distance (m) the end effector may move out of its plane over the sampled range
    /// of the active joints (default 1e-4).
    pub distance: f64,
    /// Samples per active joint for the motion check (default 7, a 7 x 7 grid over the range).
    pub samples: usize,
}

impl Default for PlanarTolerances {
    fn default() -> Self {
        Self {
            angle: 1e-4,
            distance: 1e-4,
            samples: 7,
        }
    }
}

/// What a [`PlanarTask`] is built from.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarTaskSpec {
    /// The URDF link that carries the controlled point `y` (its origin, or [`Self::marker`]).
    pub end_link: String,
    /// The controlled point in the end link's frame (m; default the origin, `[0, 0, 0]`): `y`,
    /// `J`, `dJ/dt` and so H, D, W of (25) are those of this point. A point off the last
    /// joint's axis where the link's origin lies on it (the double pendulum's link2).
    pub marker: Vector3<f64>,
    /// The two active joints, root first (the order of q; leaf first is refused,
    /// [`TaskError::ActiveOrder`]).
    pub active: [String; 2],
    /// Angles of locked joints; every joint neither active nor listed is locked at 0. Every
    /// lock, listed or that implicit 0, must lie within the joint's limits
    /// ([`TaskError::LockedOutsideLimits`]); [`PlanarTaskSpec::with_valid_locks`] lists the
    /// others within theirs.
    pub locked: Vec<(String, f64)>,
    /// The task plane; `None`: the default plane (see [`PlanarTask::new`]).
    pub plane: Option<TaskPlane>,
    /// Below this value of `measure` the Jacobian counts as singular (default 1e-4).
    pub singularity_threshold: f64,
    pub singularity_measure: SingularityMeasure,
    pub tolerances: PlanarTolerances,
}

impl PlanarTaskSpec {
    /// A spec with every other joint locked at 0, the default plane and default thresholds.
    pub fn new(end_link: &str, active: [&str; 2]) -> Self {
        Self {
            end_link: end_link.to_string(),
            marker: Vector3::zeros(),
            active: [active[0].to_string(), active[1].to_string()],
            locked: Vec::new(),
            plane: None,
            singularity_threshold: 1e-4,
            singularity_measure: SingularityMeasure::default(),
            tolerances: PlanarTolerances::default(),
        }
    }

    /// Adds a locked joint angle.
    pub fn lock(mut self, joint: &str, angle: f64) -> Self {
        self.locked.push((joint.to_string(), angle));
        self
    }

    /// Locks every joint of `model` that is neither active nor listed at
    /// [`valid_lock_angle`] (0 within its limits, else their middle) instead of the implicit 0.
    pub fn with_valid_locks(mut self, model: &Model) -> Self {
        for joint in &model.joints {
            let listed = self.locked.iter().any(|(n, _)| *n == joint.name);
            if !listed && !self.active.contains(&joint.name) {
                self.locked
                    .push((joint.name.clone(), valid_lock_angle(&joint.limits)));
            }
        }
        self
    }

    /// The controlled point at `marker` in the end link's frame (see [`Self::marker`]).
    pub fn with_marker(mut self, marker: [f64; 3]) -> Self {
        self.marker = Vector3::from(marker);
        self
    }

    pub fn with_plane(mut self, plane: TaskPlane) -> Self {
        self.plane = Some(plane);
        self
    }

    pub fn with_singularity(mut self, measure: SingularityMeasure, threshold: f64) -> Self {
        self.singularity_measure = measure;
        self.singularity_threshold = threshold;
        self
    }
}

/// The angle a joint is locked at when none is given: 0 when it lies within the joint's limits,
/// else the middle of them (a joint whose limits exclude 0, such as a wrist with limits
/// [0.52, 5.76], would be posed where it cannot be).
pub fn valid_lock_angle(limits: &crate::multibody::JointLimits) -> f64 {
    if limits.lower <= 0.0 && 0.0 <= limits.upper {
        0.0
    } else {
        0.5 * (limits.lower + limits.upper)
    }
}

/// One URDF link of the reduced model at the current state: its carrier joint (0 or 1), its
/// spatial inertia in world coordinates at the world origin and its Coriolis factor `B`
/// (see [`crate::algorithms::coriolis_matrix`]). Used for the per-link uncertainty bound.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyTerm {
    pub link: String,
    pub carrier: usize,
    pub inertia: Matrix6<f64>,
    pub coriolis: Matrix6<f64>,
}

/// Everything [`PlanarTask::evaluate`] computes at `(q, qd)`. Joint quantities are those of the
/// two active joints of the full model with the rest locked; Cartesian ones follow (25).
#[derive(Clone, Debug, PartialEq)]
pub struct TaskState {
    pub q: Vector2<f64>,
    pub qd: Vector2<f64>,
    /// World position of the end link.
    pub position: Vector3<f64>,
    /// In-plane coordinates of the end link and their rate `J qd`.
    pub y: Vector2<f64>,
    pub yd: Vector2<f64>,
    /// `J = E^T J_linear` (LOCAL_WORLD_ALIGNED, `E = [e1 e2]`), its time derivative and inverse.
    pub j: Matrix2<f64>,
    pub jdot: Matrix2<f64>,
    pub j_inv: Matrix2<f64>,
    pub det_j: f64,
    /// Singular values of `J` (`|J^-1| = 1 / sigma_min`).
    pub sigma_min: f64,
    pub sigma_max: f64,
    /// Joint-space `M(q)`, `C(q, qd)` (with `dM/dt = C + C^T`) and `G(q)`.
    pub m: Matrix2<f64>,
    pub c: Matrix2<f64>,
    pub g: Vector2<f64>,
    /// The Cartesian model (25).
    pub h: Matrix2<f64>,
    pub d: Matrix2<f64>,
    pub w: Vector2<f64>,
    /// Per URDF link terms (sum to M, C, G; see [`TaskState::body_matrices`]).
    pub bodies: Vec<BodyTerm>,
    /// World joint subspaces (columns of the world-frame body Jacobians) and their rates.
    pub o_s: Matrix6x2<f64>,
    pub o_sdot: Matrix6x2<f64>,
    /// Gravity as a spatial base acceleration `(-g, 0)`.
    pub a_gravity: Vector6<f64>,
}

impl TaskState {
    fn zeros(bodies: Vec<BodyTerm>) -> Self {
        Self {
            q: Vector2::zeros(),
            qd: Vector2::zeros(),
            position: Vector3::zeros(),
            y: Vector2::zeros(),
            yd: Vector2::zeros(),
            j: Matrix2::zeros(),
            jdot: Matrix2::zeros(),
            j_inv: Matrix2::zeros(),
            det_j: 0.0,
            sigma_min: 0.0,
            sigma_max: 0.0,
            m: Matrix2::zeros(),
            c: Matrix2::zeros(),
            g: Vector2::zeros(),
            h: Matrix2::zeros(),
            d: Matrix2::zeros(),
            w: Vector2::zeros(),
            bodies,
            o_s: Matrix6x2::zeros(),
            o_sdot: Matrix6x2::zeros(),
            a_gravity: Vector6::zeros(),
        }
    }

    /// `det J` and the singular values of `J`.
    fn set_jacobian_measures(&mut self) {
        self.det_j = self.j.determinant();
        (self.sigma_max, self.sigma_min) = singular_values(&self.j);
    }

    /// `tau = J^T F`.
    #[inline]
    pub fn force_to_torque(&self, f: &Vector2<f64>) -> Vector2<f64> {
        self.j.tr_mul(f)
    }

    /// `F = J^-T tau`.
    #[inline]
    pub fn torque_to_force(&self, tau: &Vector2<f64>) -> Vector2<f64> {
        self.j_inv.tr_mul(tau)
    }

    /// `|J^-1|` (spectral norm).
    #[inline]
    pub fn j_inv_norm(&self) -> f64 {
        1.0 / self.sigma_min
    }

    /// The Cartesian acceleration `H^-1 (F - D yd - W)` of (25).
    pub fn cartesian_acceleration(&self, f: &Vector2<f64>) -> Option<Vector2<f64>> {
        self.h
            .cholesky()
            .map(|ch| ch.solve(&(f - self.d * self.yd - self.w)))
    }

    /// The contribution `(M_b, C_b, G_b)` of one link to `M`, `C(q, qd)`, `G`: with `J_b` its
    /// world-frame body Jacobian (columns `o_s` of the joints carrying it), `I_b` its world
    /// inertia and `B_b` its Coriolis factor, `M_b = J_b^T I_b J_b`,
    /// `C_b = J_b^T (I_b dJ_b/dt + B_b J_b)`, `G_b = J_b^T I_b a_g`. All are linear in the link's
    /// ten inertial parameters, and they sum over the links to `M`, `C`, `G`.
    pub fn body_matrices(&self, body: &BodyTerm) -> (Matrix2<f64>, Matrix2<f64>, Vector2<f64>) {
        let mut jb = self.o_s;
        let mut jbd = self.o_sdot;
        if body.carrier == 0 {
            jb.column_mut(1).fill(0.0);
            jbd.column_mut(1).fill(0.0);
        }
        let ij = body.inertia * jb;
        let mb = jb.tr_mul(&ij);
        let cb = jb.tr_mul(&(body.inertia * jbd + body.coriolis * jb));
        let gb = jb.tr_mul(&(body.inertia * self.a_gravity));
        (mb, cb, gb)
    }

    /// `M_b a + C_b w + G_b` of [`TaskState::body_matrices`] for joint accelerations `a` and
    /// velocities `w`, without forming the matrices: `J_b^T (I_b (J_b a + dJ_b/dt w + a_g) +
    /// B_b J_b w)` is two 6 x 6 products instead of six (the per-body rho reads only this).
    pub fn body_torque(&self, body: &BodyTerm, a: &Vector2<f64>, w: &Vector2<f64>) -> Vector2<f64> {
        let (s0, s1) = (self.o_s.column(0), self.o_s.column(1));
        let (d0, d1) = (self.o_sdot.column(0), self.o_sdot.column(1));
        let (mut acc, mut vel) = (s0 * a.x + d0 * w.x + self.a_gravity, s0 * w.x);
        if body.carrier == 1 {
            acc += s1 * a.y + d1 * w.y;
            vel += s1 * w.y;
        }
        let f = body.inertia * acc + body.coriolis * vel;
        let t1 = if body.carrier == 1 { s1.dot(&f) } else { 0.0 };
        Vector2::new(s0.dot(&f), t1)
    }
}

/// Scratch for one [`PlanarTask`]: a [`Data`] of the reduced model and the [`TaskState`].
/// Create it once with [`PlanarTask::workspace`]; evaluation then allocates nothing.
#[derive(Clone, Debug)]
pub struct TaskWorkspace {
    pub data: Data,
    pub state: TaskState,
    /// Whether [`PlanarTask::evaluate`] fills the per-link terms `state.bodies` (default true;
    /// only the per-body rho needs them, and they cost about a third of an evaluation).
    pub per_body_terms: bool,
    /// Whether [`PlanarTask::evaluate`] computes the dynamics `M`, `C`, `G`, `H`, `D`, `W` and the
    /// per-link terms (default true). Off, they keep their last values: for a controller that
    /// reads only `y`, `yd`, `J`, `dJ/dt` and `J^-1` (rho of (70) with `F^ = 0`).
    pub dynamics_terms: bool,
    /// The `q` at which the state's `y`, `J`, `J^-1`, singular values and `jdot_basis` are
    /// current (kept only while `dynamics_terms` is off; see [`PlanarTask::evaluate`]).
    kinematics_at: Option<[f64; 2]>,
    /// `dJ/dq_1`, `dJ/dq_2` at `kinematics_at`: `dJ/dt = qd_1 dJ/dq_1 + qd_2 dJ/dq_2`.
    jdot_basis: [Matrix2<f64>; 2],
}

/// A planar task: the end link of an arm driven in a plane by two active joints, every other
/// joint locked (see [`PlanarTask::new`]).
#[derive(Clone, Debug)]
pub struct PlanarTask {
    /// The reduced two-joint model (locked joints fixed, bodies merged).
    pub(crate) model: Model,
    pub(crate) end_frame: usize,
    pub(crate) end_link: String,
    /// The controlled point in the end link's frame ([`PlanarTaskSpec::marker`]).
    pub(crate) marker: Vector3<f64>,
    /// Active joint names, root first (the order of `q`).
    pub(crate) active: [String; 2],
    /// Full-model indices of the active joints, and the full configuration template.
    pub(crate) active_full: [usize; 2],
    pub(crate) q_full: Vec<f64>,
    pub(crate) full_joint_names: Vec<String>,
    pub(crate) plane: TaskPlane,
    pub(crate) normal: Vector3<f64>,
    /// Distance of the end effector's plane from `plane` along the normal.
    pub(crate) offset: f64,
    pub(crate) e: Matrix3x2<f64>,
    pub(crate) measure: SingularityMeasure,
    pub(crate) threshold: f64,
    pub(crate) robot_name: String,
    pub(crate) locked: Vec<(String, f64)>,
    /// The closed forms of the reduced model when its joints turn about parallel axes (see
    /// [`ParallelAxes`]): every evaluation but the per-link terms' reads them.
    pub(crate) closed_form: Option<ParallelAxes>,
}

/// The sampling range of a joint: its limits, cut to one turn for rotational joints.
pub(crate) fn joint_range(model: &Model, j: usize) -> Result<(f64, f64), TaskError> {
    let joint = &model.joints[j];
    let (lo, hi) = (joint.limits.lower, joint.limits.upper);
    if joint.kind.is_rotational() {
        let (lo, hi) = (lo.max(-std::f64::consts::PI), hi.min(std::f64::consts::PI));
        if lo <= hi {
            return Ok((lo, hi));
        }
    } else if (hi - lo).is_finite() {
        return Ok((lo, hi));
    }
    Err(TaskError::UnboundedRange {
        joint: joint.name.clone(),
        lower: lo,
        upper: hi,
    })
}

/// Every named vector finite, or the name of the first that is not.
pub(crate) fn check_finite(named: &[(&Vector2<f64>, &'static str)]) -> Result<(), TaskError> {
    // Fast path, branch-free (the plants call this at every stage of every step): x * 0 is
    // zero for every finite x and NaN otherwise.
    let probe = named
        .iter()
        .fold(0.0, |acc, (x, _)| acc + x.x * 0.0 + x.y * 0.0);
    if probe == 0.0 {
        return Ok(());
    }
    match named.iter().find(|(x, _)| !x.iter().all(|v| v.is_finite())) {
        Some((_, what)) => Err(TaskError::NonFinite(what)),
        None => Ok(()),
    }
}

/// x with `m x = b` for a 2 x 2 `m`: the partial-pivoting LU that nalgebra's
/// `m.lu().solve(b)` performs, in its order of operations (the same bits, checked by a test
/// on random and singular matrices) without its generic machinery, which cost a plant's
/// forward dynamics about a quarter of its time. `None` where that LU has a zero pivot.
pub(crate) fn solve_2x2(m: &Matrix2<f64>, b: &Vector2<f64>) -> Option<Vector2<f64>> {
    let (mut a00, mut a01, mut a10, mut a11) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    let (mut b0, mut b1) = (b.x, b.y);
    // The first largest |entry| of the column pivots (a strict comparison, as nalgebra's).
    if a10.abs() > a00.abs() {
        (a00, a10, a01, a11, b0, b1) = (a10, a00, a11, a01, b1, b0);
    }
    if a00 == 0.0 {
        return None;
    }
    // Multiplier by the reciprocal, then the elimination and the two triangular solves.
    let l = a10 * (1.0 / a00);
    let u11 = a11 - a01 * l;
    let y1 = b1 - b0 * l;
    if u11 == 0.0 {
        return None;
    }
    let x1 = y1 / u11;
    let x0 = (b0 - x1 * a01) / a00;
    Some(Vector2::new(x0, x1))
}

/// Spectral norm and smallest singular value of a 2 x 2 matrix, in the closed form
/// `(sqrt((a + d)^2 + (c - b)^2) +- sqrt((a - d)^2 + (b + c)^2)) / 2`, which (unlike the
/// eigenvalues of `A^T A`) loses no accuracy when the two are close.
pub(crate) fn singular_values(m: &Matrix2<f64>) -> (f64, f64) {
    let (a, b, c, d) = (m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
    let p = (a + d).hypot(c - b);
    let r = (a - d).hypot(b + c);
    (0.5 * (p + r), 0.5 * (p - r).abs())
}

/// The active joints of the full model (root first, as they must be given) and its
/// configuration with every locked joint at its angle in `spec.locked` (others at 0).
fn select_joints(
    model: &Model,
    spec: &PlanarTaskSpec,
) -> Result<([usize; 2], Vec<f64>), TaskError> {
    let mut active_full = [0usize; 2];
    for (slot, name) in active_full.iter_mut().zip(&spec.active) {
        *slot = model
            .joint_id(name)
            .ok_or_else(|| TaskError::UnknownJoint(name.clone()))?;
    }
    if active_full[0] == active_full[1] {
        return Err(TaskError::SameJoint(spec.active[0].clone()));
    }
    // Sorting them silently would swap the user's q: refused as the CLI refuses it.
    if active_full[0] > active_full[1] {
        return Err(TaskError::ActiveOrder(spec.active.clone()));
    }
    let mut q_full = vec![0.0; model.nv()];
    for (name, angle) in &spec.locked {
        let j = model
            .joint_id(name)
            .ok_or_else(|| TaskError::UnknownJoint(name.clone()))?;
        if active_full.contains(&j) {
            return Err(TaskError::LockedActive(name.clone()));
        }
        if !angle.is_finite() {
            return Err(TaskError::NonFinite("locked joint angle"));
        }
        q_full[j] = *angle;
    }
    check_locks_in_limits(model, &spec.locked, &active_full, &q_full)?;
    Ok((active_full, q_full))
}

/// Every lock within its joint's URDF position limits, the listed ones and the implicit 0 of
/// the joints not listed alike: a lock outside them poses the arm as it cannot be (a wrist
/// folded through the elbow; the CLI refuses both). [`PlanarTaskSpec::with_valid_locks`] lists
/// a valid angle for every joint not given.
pub(super) fn check_locks_in_limits(
    model: &Model,
    locked: &[(String, f64)],
    active: &[usize],
    q_full: &[f64],
) -> Result<(), TaskError> {
    for (j, joint) in model.joints.iter().enumerate() {
        let (q, lim) = (q_full[j], joint.limits);
        let listed = locked.iter().any(|(n, _)| *n == joint.name);
        if active.contains(&j) || (lim.lower <= q && q <= lim.upper) {
            continue;
        }
        return Err(TaskError::LockedOutsideLimits {
            joint: joint.name.clone(),
            angle: q,
            lower: lim.lower,
            upper: lim.upper,
            listed,
        });
    }
    Ok(())
}

/// The controlled point's frame: the end link's, or with a marker `model` with a frame
/// `LINK+marker` added at `spec.marker` in the end link's frame (on the same joint body), and
/// the frame's index. That frame's position, Jacobian and its derivative are then the
/// controlled point's (y, J, dJ/dt of (25)).
fn marker_frame(model: &Model, spec: &PlanarTaskSpec) -> Result<(Option<Model>, usize), TaskError> {
    let end_frame = model
        .frame_id(&spec.end_link)
        .ok_or_else(|| TaskError::UnknownLink(spec.end_link.clone()))?;
    let marker = &spec.marker;
    if !marker.iter().all(|x| x.is_finite()) {
        return Err(TaskError::InvalidOption(format!(
            "marker [{}, {}, {}] must be finite (m, in the end link's frame)",
            marker.x, marker.y, marker.z
        )));
    }
    if *marker == Vector3::zeros() {
        return Ok((None, end_frame));
    }
    let end = &model.frames[end_frame];
    let frame = Frame {
        name: format!("{}+marker", end.name),
        parent_joint: end.parent_joint,
        placement: end.placement.compose(&Se3::translation(*marker)),
    };
    let mut marked = model.clone();
    marked.frames.push(frame);
    Ok((Some(marked), model.frames.len()))
}

/// Both active joints of the reduced model move the end link: it is carried by joint 1, whose
/// parent is joint 0.
fn check_moved(
    reduced: &Model,
    end_frame: usize,
    active: &[String; 2],
    end_link: &str,
) -> Result<(), TaskError> {
    let not_moved = |j: usize| TaskError::NotMovedBy {
        joint: active[j].clone(),
        end_link: end_link.to_string(),
    };
    match reduced.frames[end_frame].parent_joint {
        Some(1) => {}
        _ => return Err(not_moved(1)),
    }
    if reduced.joints[1].parent != Some(0) {
        return Err(not_moved(0));
    }
    Ok(())
}

/// A given plane: orthonormal axes, a finite origin and a normal parallel to the joints' normal
/// `n0` (within `angle_tol`).
pub(super) fn checked_plane(
    p: TaskPlane,
    n0: &Vector3<f64>,
    angle_tol: f64,
) -> Result<TaskPlane, TaskError> {
    let (n1, n2, dot) = (p.e1.norm(), p.e2.norm(), p.e1.dot(&p.e2));
    let ok = |x: f64| x.is_finite() && x.abs() <= 1e-9;
    let finite_origin = p.origin.iter().all(|x| x.is_finite());
    if !(ok(n1 - 1.0) && ok(n2 - 1.0) && ok(dot) && finite_origin) {
        return Err(TaskError::InvalidPlane {
            e1_norm: n1,
            e2_norm: n2,
            dot,
        });
    }
    let angle = line_angle(&p.normal(), n0);
    if angle > angle_tol {
        return Err(TaskError::PlaneNotNormalToAxes {
            angle,
            tolerance: angle_tol,
        });
    }
    Ok(p)
}

/// The Jacobian is regular somewhere on the grid: the largest smallest singular value found
/// exceeds the threshold (as a singular value; at least 1e-12).
fn check_regular(
    max_sigma_min: f64,
    max_column: [f64; 2],
    spec: &PlanarTaskSpec,
) -> Result<(), TaskError> {
    let sigma_threshold = match spec.singularity_measure {
        SingularityMeasure::SmallestSingularValue => spec.singularity_threshold,
        SingularityMeasure::Determinant => spec.singularity_threshold.sqrt(),
    };
    if max_sigma_min <= sigma_threshold.max(1e-12) {
        let threshold = sigma_threshold.max(1e-12);
        let still = (0..2)
            .find(|&k| max_column[k] <= threshold)
            .map(|k| spec.active[k].clone());
        return Err(TaskError::DegenerateJacobian {
            max_sigma_min,
            threshold,
            still,
        });
    }
    Ok(())
}

/// The motion check of [`PlanarTask::new`] over a grid of the active joints' range, for the
/// reduced model, its end frame and the task plane (`normal`, the end link's offset `d_ref`
/// along it, in-plane axes `e`).
struct GridCheck<'a> {
    model: &'a Model,
    active: &'a [String; 2],
    end_frame: usize,
    normal: Vector3<f64>,
    d_ref: f64,
    e: Matrix3x2<f64>,
    tol: PlanarTolerances,
}

impl GridCheck<'_> {
    /// Over `tol.samples`^2 points (at least 2 x 2) of `ranges`: the axes stay parallel and the
    /// end link stays in its plane; returns the largest smallest singular value of `J` met and
    /// the largest norm of each of its columns.
    fn max_sigma_min(
        &self,
        data: &mut Data,
        ranges: [(f64, f64); 2],
    ) -> Result<(f64, [f64; 2]), TaskError> {
        let (model, tol) = (self.model, &self.tol);
        let ns = tol.samples.max(2);
        let mut max_sigma_min: f64 = 0.0;
        let mut max_column = [0.0f64; 2];
        let at = |k: usize, (lo, hi): (f64, f64)| lo + (hi - lo) * k as f64 / (ns - 1) as f64;
        for a in 0..ns {
            for b in 0..ns {
                let q = [at(a, ranges[0]), at(b, ranges[1])];
                joint_normal(model, data, &q, self.active, tol.angle)?;
                frame_jacobian(
                    model,
                    data,
                    &q,
                    self.end_frame,
                    ReferenceFrame::LocalWorldAligned,
                )?;
                let jl = data.j.fixed_view::<3, 2>(0, 0).into_owned();
                let p = data.o_m_f[self.end_frame].trans;
                let distance = (self.normal.dot(&p) - self.d_ref).abs();
                if !(distance <= tol.distance) {
                    return Err(TaskError::LeavesPlane {
                        q,
                        distance,
                        tolerance: tol.distance,
                    });
                }
                let j = self.e.transpose() * jl;
                let (_, smin) = singular_values(&j);
                max_sigma_min = max_sigma_min.max(smin);
                for (k, m) in max_column.iter_mut().enumerate() {
                    *m = m.max(j.column(k).norm());
                }
            }
        }
        Ok((max_sigma_min, max_column))
    }
}

impl PlanarTask {
    /// Builds the task and checks that the arm is planar-projectable.
    ///
    /// Every joint that is not active is locked (at its angle in `spec.locked`, else 0) and the
    /// reduced two-joint model is built ([`Model::locked`]). The checks, each failing with its
    /// own [`TaskError`] carrying the numbers:
    /// - both active joints move the end link;
    /// - revolute/continuous active joints have parallel axes (within `tolerances.angle`), whose
    ///   direction is the plane normal; a prismatic active joint's axis lies in the plane (two
    ///   prismatic joints span it);
    /// - a given plane has orthonormal axes and its normal is parallel to the joints' normal;
    /// - over a grid of the active joints' range (limits, cut to one turn) the axes stay
    ///   parallel and the end link stays in its plane (within `tolerances.distance`);
    /// - the Jacobian is not singular over the whole grid.
    ///
    /// **Default plane.** With `n0` the joints' normal: `e1` is world X projected on the plane
    /// and normalised (world Y instead if `|X . n0| > 0.9`); `e2` is the in-plane unit vector
    /// orthogonal to `e1` whose world-Z component is positive (if it is zero: whose world-Y
    /// component is positive, then X); the normal is `n = e1 x e2`; the origin is the foot of
    /// the perpendicular from the world origin to the end effector's plane, so `y` are the
    /// in-plane world coordinates of the end link: `y = [e1 . p, e2 . p]`. For a horizontal arm
    /// this is `y = (x, y)` of the world, as in (64)-(65); for a vertical one, e.g. a plane
    /// normal to world Y, `y = (x, z)`.
    ///
    /// With a given plane the end effector may move in a plane parallel to it; `y` are then the
    /// coordinates of its projection and [`PlanarTask::plane_offset`] the distance.
    pub fn new(model: &Model, spec: &PlanarTaskSpec) -> Result<PlanarTask, TaskError> {
        // Frames keep their indices in the reduced model.
        let (marked, end_frame) = marker_frame(model, spec)?;
        let model = marked.as_ref().unwrap_or(model);
        let (active_full, q_full) = select_joints(model, spec)?;
        let locks: Vec<(usize, f64)> = (0..model.nv())
            .filter(|j| !active_full.contains(j))
            .map(|j| (j, q_full[j]))
            .collect();
        let reduced = model.locked(&locks)?;
        let active = active_full.map(|j| model.joints[j].name.clone());
        check_moved(&reduced, end_frame, &active, &spec.end_link)?;
        let tol = spec.tolerances;
        if !(spec.singularity_threshold >= 0.0) {
            return Err(TaskError::InvalidOption(format!(
                "singularity threshold {} must be >= 0",
                spec.singularity_threshold
            )));
        }
        let ranges = [joint_range(&reduced, 0)?, joint_range(&reduced, 1)?];
        let q_ref = ranges.map(|(lo, hi)| {
            if lo <= 0.0 && 0.0 <= hi {
                0.0
            } else {
                0.5 * (lo + hi)
            }
        });
        let mut data = Data::new(&reduced);
        let (n0, _) = joint_normal(&reduced, &mut data, &q_ref, &active, tol.angle)?;
        forward_kinematics(&reduced, &mut data, &q_ref)?;
        let p_ref = frame_placement(&reduced, &data, end_frame)?.trans;
        let plane = match spec.plane {
            Some(p) => checked_plane(p, &n0, tol.angle)?,
            None => default_plane(&n0, &p_ref),
        };
        let normal = plane.normal();
        let e = Matrix3x2::from_columns(&[plane.e1, plane.e2]);
        let grid = GridCheck {
            model: &reduced,
            active: &active,
            end_frame,
            normal,
            d_ref: normal.dot(&p_ref),
            e,
            tol,
        };
        let (max_sigma_min, max_column) = grid.max_sigma_min(&mut data, ranges)?;
        check_regular(max_sigma_min, max_column, spec)?;
        let offset = if spec.plane.is_some() {
            normal.dot(&(p_ref - plane.origin))
        } else {
            0.0
        };
        let locked = (0..model.nv())
            .filter(|j| !active_full.contains(j))
            .map(|j| (model.joints[j].name.clone(), q_full[j]))
            .collect();
        let closed_form = ParallelAxes::identify(&reduced, end_frame, &e, &plane.origin);
        Ok(PlanarTask {
            closed_form,
            model: reduced,
            end_frame,
            end_link: spec.end_link.clone(),
            marker: spec.marker,
            active,
            active_full,
            q_full,
            full_joint_names: model.joints.iter().map(|j| j.name.clone()).collect(),
            plane,
            normal,
            offset,
            e,
            measure: spec.singularity_measure,
            threshold: spec.singularity_threshold,
            robot_name: model.name.clone(),
            locked,
        })
    }

    /// The reduced two-joint model (the plant's joint space).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The closed forms the evaluations use, when the joints turn about parallel axes.
    pub fn closed_form(&self) -> Option<&ParallelAxes> {
        self.closed_form.as_ref()
    }

    /// Active joint names in the order of `q` (root first).
    pub fn active_joints(&self) -> &[String; 2] {
        &self.active
    }

    /// Locked joints (name, angle), in the full model's order.
    pub fn locked_joints(&self) -> &[(String, f64)] {
        &self.locked
    }

    pub fn end_link(&self) -> &str {
        &self.end_link
    }

    /// The controlled point in the end link's frame ([`PlanarTaskSpec::marker`]).
    pub fn marker(&self) -> [f64; 3] {
        self.marker.into()
    }

    pub fn robot_name(&self) -> &str {
        &self.robot_name
    }

    /// The task plane (default or given).
    pub fn plane(&self) -> &TaskPlane {
        &self.plane
    }

    /// Unit normal `e1 x e2` of the task plane.
    pub fn normal(&self) -> Vector3<f64> {
        self.normal
    }

    /// Signed distance of the end effector's plane from the task plane along the normal.
    pub fn plane_offset(&self) -> f64 {
        self.offset
    }

    pub fn singularity(&self) -> (SingularityMeasure, f64) {
        (self.measure, self.threshold)
    }

    /// The sampling range of active joint `i` (limits, cut to one turn for rotational joints).
    pub fn joint_range(&self, i: usize) -> Result<(f64, f64), TaskError> {
        joint_range(&self.model, i)
    }

    /// A workspace for [`PlanarTask::evaluate`] (the one allocation).
    pub fn workspace(&self) -> TaskWorkspace {
        let bodies = self
            .model
            .body_parts
            .iter()
            .enumerate()
            .flat_map(|(c, parts)| {
                parts.iter().map(move |p| BodyTerm {
                    link: p.link.clone(),
                    carrier: c,
                    inertia: Matrix6::zeros(),
                    coriolis: Matrix6::zeros(),
                })
            })
            .collect();
        TaskWorkspace {
            data: Data::new(&self.model),
            state: TaskState::zeros(bodies),
            per_body_terms: true,
            dynamics_terms: true,
            kinematics_at: None,
            jdot_basis: [Matrix2::zeros(); 2],
        }
    }

    /// The full model's configuration: locked joints at their angles, the active ones at `q`.
    pub fn full_configuration(&self, q: &Vector2<f64>) -> Vec<f64> {
        let mut full = self.q_full.clone();
        full[self.active_full[0]] = q[0];
        full[self.active_full[1]] = q[1];
        full
    }

    /// Full-model indices of the active joints (order of `q`).
    pub fn active_indices(&self) -> [usize; 2] {
        self.active_full
    }

    /// Names of the full model's joints (the order of [`PlanarTask::full_configuration`]).
    pub fn full_joint_names(&self) -> &[String] {
        &self.full_joint_names
    }

    /// In-plane coordinates of a world point.
    #[inline]
    pub fn project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        self.e.tr_mul(&(p - self.plane.origin))
    }

    /// The world point of in-plane coordinates `y` on the end effector's plane.
    #[inline]
    pub fn lift(&self, y: &Vector2<f64>) -> Vector3<f64> {
        self.plane.origin + self.e * y + self.normal * self.offset
    }

    /// Forward kinematics only: `y(q)`.
    pub fn position(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        check_finite(&[(q, "q")])?;
        if let Some(closed) = &self.closed_form {
            return Ok(closed.position(q));
        }
        forward_kinematics(&self.model, &mut ws.data, q.as_slice())?;
        let p = frame_placement(&self.model, &ws.data, self.end_frame)?.trans;
        Ok(self.project(&p))
    }

    /// Everything at `(q, qd)`: `y`, `yd`, `J`, `dJ/dt`, `M`, `C`, `G` and `H`, `D`, `W` of (25).
    /// Fails with [`TaskError::Singular`] when the configured measure of `J` is below the
    /// threshold; never returns inf or NaN.
    pub fn evaluate<'w>(
        &self,
        ws: &'w mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<&'w TaskState, TaskError> {
        if !ws.dynamics_terms {
            return self.evaluate_kinematics(ws, q, qd);
        }
        check_finite(&[(q, "q"), (qd, "qd")])?;
        if let Some(closed) = self.closed_form.as_ref().filter(|_| !ws.per_body_terms) {
            self.fill_closed_form(closed, ws, q, qd, true);
        } else {
            // The dynamics first: the Jacobian and dJ/dt then come from the placements,
            // subspaces and their derivatives they leave (one forward kinematics for all).
            self.joint_dynamics(ws, q, qd, true)?;
            ws.kinematics_at = None;
            frame_jacobian_time_variation_at_velocities(
                &self.model,
                &mut ws.data,
                self.end_frame,
                ReferenceFrame::LocalWorldAligned,
            )?;
            self.fill_kinematics(ws, q, qd);
        }
        self.check_singular_and_invert(ws, q)?;
        let st = &mut ws.state;
        let inv = st.j_inv;
        let inv_t = inv.transpose();
        st.h = inv_t * st.m * inv;
        st.h = (st.h + st.h.transpose()) * 0.5;
        st.d = inv_t * (st.c - st.m * inv * st.jdot) * inv;
        st.w = inv_t * st.g;
        Ok(&ws.state)
    }

    /// The kinematic part of [`PlanarTask::evaluate`]: `y`, `yd`, `J`, `dJ/dt`, `J^-1`, `det J`
    /// and singular values at `(q, qd)`, with the same singularity check; the dynamics terms
    /// keep their last values whatever `ws.dynamics_terms` says.
    pub fn evaluate_kinematics<'w>(
        &self,
        ws: &'w mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<&'w TaskState, TaskError> {
        if let Some(closed) = &self.closed_form {
            check_finite(&[(q, "q"), (qd, "qd")])?;
            self.fill_closed_form(closed, ws, q, qd, false);
        } else if ws.dynamics_terms {
            self.kinematics(ws, q, qd)?;
        } else {
            self.kinematics_per_q(ws, q, qd)?;
        }
        self.check_singular_and_invert(ws, q)?;
        if !ws.dynamics_terms && self.closed_form.is_none() {
            ws.kinematics_at = Some([q.x, q.y]);
        }
        Ok(&ws.state)
    }

    /// The singularity check of [`PlanarTask::evaluate`] on the kinematics in `ws`, then
    /// `J^-1`.
    fn check_singular_and_invert(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
    ) -> Result<(), TaskError> {
        let st = &ws.state;
        let value = match self.measure {
            SingularityMeasure::Determinant => st.det_j.abs(),
            SingularityMeasure::SmallestSingularValue => st.sigma_min,
        };
        // The second test keeps 1/det finite whatever the configured threshold.
        if !(value >= self.threshold) || !(st.sigma_min > 1e-150) || !st.det_j.is_normal() {
            return Err(TaskError::Singular {
                q: [q[0], q[1]],
                measure: self.measure,
                value,
                threshold: self.threshold,
            });
        }
        let st = &mut ws.state;
        let j = st.j;
        st.j_inv = Matrix2::new(j[(1, 1)], -j[(0, 1)], -j[(1, 0)], j[(0, 0)]) / st.det_j;
        Ok(())
    }

    /// [`PlanarTask::kinematics`] with the terms of `q` alone kept between calls: at a `q` seen
    /// last, only `yd = J qd` and `dJ/dt = qd_1 dJ/dq_1 + qd_2 dJ/dq_2` (dJ/dt is linear in qd)
    /// are formed. A new `q` costs two passes, at unit velocities, for the two partials.
    fn kinematics_per_q(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(), TaskError> {
        if ws.kinematics_at != Some([q.x, q.y]) {
            self.kinematics(ws, q, &Vector2::new(1.0, 0.0))?;
            let a1 = ws.state.jdot;
            self.kinematics(ws, q, &Vector2::new(0.0, 1.0))?;
            ws.jdot_basis = [a1, ws.state.jdot];
        }
        check_finite(&[(qd, "qd")])?;
        let st = &mut ws.state;
        st.qd = *qd;
        st.yd = st.j * qd;
        st.jdot = ws.jdot_basis[0] * qd.x + ws.jdot_basis[1] * qd.y;
        Ok(())
    }

    /// `y`, `yd`, `J`, `dJ/dt`, `det J` and singular values (no dynamics, no singularity check).
    pub(crate) fn kinematics(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(), TaskError> {
        check_finite(&[(q, "q"), (qd, "qd")])?;
        // The state is being rewritten: whatever it held for another q no longer holds.
        ws.kinematics_at = None;
        frame_jacobian_time_variation(
            &self.model,
            &mut ws.data,
            q.as_slice(),
            qd.as_slice(),
            self.end_frame,
            ReferenceFrame::LocalWorldAligned,
        )?;
        self.fill_kinematics(ws, q, qd);
        Ok(())
    }

    /// The task-space kinematics in the state from the frame placement, `data.j` and
    /// `data.jdot` just computed at `(q, qd)`.
    fn fill_kinematics(&self, ws: &mut TaskWorkspace, q: &Vector2<f64>, qd: &Vector2<f64>) {
        let data = &ws.data;
        let st = &mut ws.state;
        st.q = *q;
        st.qd = *qd;
        st.position = data.o_m_f[self.end_frame].trans;
        st.y = self.project(&st.position);
        st.j = self.e.tr_mul(&data.j.fixed_view::<3, 2>(0, 0));
        st.jdot = self.e.tr_mul(&data.jdot.fixed_view::<3, 2>(0, 0));
        st.yd = st.j * qd;
        st.set_jacobian_measures();
    }

    /// The state at `(q, qd)` from the closed forms: the kinematics, and with `dynamics` `M`,
    /// `C`, `G` and the world subspaces (the per-link terms are not written).
    fn fill_closed_form(
        &self,
        closed: &ParallelAxes,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        dynamics: bool,
    ) {
        ws.kinematics_at = None;
        let st = &mut ws.state;
        (st.q, st.qd) = (*q, *qd);
        if dynamics {
            let t = closed.terms(q, qd);
            (st.position, st.y, st.yd, st.j, st.jdot) = (t.position, t.y, t.yd, t.j, t.jdot);
            (st.m, st.c, st.g, st.o_s, st.o_sdot) = (t.m, t.c, t.g, t.o_s, t.o_sdot);
            st.a_gravity = Motion::new(-self.model.gravity, Vector3::zeros()).to_vector();
        } else {
            let t = closed.kinematics(q, qd);
            (st.position, st.y, st.yd, st.j, st.jdot) = (t.position, t.y, t.yd, t.j, t.jdot);
        }
        st.set_jacobian_measures();
    }

    /// `M`, `C`, `G` and the per-link terms at `(q, qd)` (no Jacobian needed). With
    /// `mass_and_gravity` false, `M` and `G` are left as they are (same `q`, another `qd`).
    pub(crate) fn joint_dynamics(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        mass_and_gravity: bool,
    ) -> Result<(), TaskError> {
        let (model, data) = (&self.model, &mut ws.data);
        if mass_and_gravity {
            // The three from one forward kinematics and one pass.
            mass_coriolis_gravity(model, data, q.as_slice(), qd.as_slice())?;
        } else {
            coriolis_matrix(model, data, q.as_slice(), qd.as_slice())?;
        }
        // The Coriolis matrix last, so that o_m_i, o_v, o_s, o_sdot below are those of (q, qd).
        let st = &mut ws.state;
        for r in 0..2 {
            for c in 0..2 {
                st.m[(r, c)] = data.m[(r, c)];
                st.c[(r, c)] = data.c[(r, c)];
            }
            st.g[r] = data.g[r];
        }
        for i in 0..2 {
            st.o_s.set_column(i, &data.o_s[i].to_vector());
            st.o_sdot.set_column(i, &data.o_sdot[i].to_vector());
        }
        st.a_gravity = Motion::new(-model.gravity, Vector3::zeros()).to_vector();
        if !ws.per_body_terms {
            return Ok(());
        }
        let mut k = 0;
        for (c, parts) in model.body_parts.iter().enumerate() {
            for part in parts {
                let inertia = OriginInertia::from_inertia_in(&part.inertia, &data.o_m_i[c]);
                let body = &mut st.bodies[k];
                body.coriolis = BodyCoriolis::new(&data.o_v[c], &inertia).matrix();
                body.inertia = inertia.matrix();
                k += 1;
            }
        }
        Ok(())
    }

    /// The plant: joint accelerations `qdd` of the reduced model under torques `tau` (ABA, or
    /// `M qdd = tau - (C qd + G)` from the closed forms when there are some).
    pub fn forward_dynamics(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        if self.closed_form.is_some() {
            return self.forward_dynamics_with_rotor(ws, q, qd, tau, &Matrix2::zeros());
        }
        check_finite(&[(q, "q"), (qd, "qd"), (tau, "tau")])?;
        let ddq = aba(
            &self.model,
            &mut ws.data,
            q.as_slice(),
            qd.as_slice(),
            tau.as_slice(),
        )?;
        Ok(Vector2::new(ddq[0], ddq[1]))
    }

    /// The plant with reflected rotor inertia: `qdd` with `(M(q) + rotor) qdd = tau - (C(q, qd) qd
    /// + G(q))`, from CRBA and RNEA alone or the closed forms (no Jacobian or task-space term is
    /// formed, so a kinematic singularity of the task is no concern here). A zero `rotor` is
    /// [`PlanarTask::forward_dynamics`].
    pub fn forward_dynamics_with_rotor(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
        rotor: &Matrix2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        if *rotor == Matrix2::zeros() && self.closed_form.is_none() {
            return self.forward_dynamics(ws, q, qd, tau);
        }
        check_finite(&[(q, "q"), (qd, "qd"), (tau, "tau")])?;
        let (m, h) = match &self.closed_form {
            Some(closed) => closed.dynamics(q, qd),
            None => {
                let (model, data) = (&self.model, &mut ws.data);
                let (m, h) = crba_and_nonlinear_effects(model, data, q.as_slice(), qd.as_slice())?;
                (Matrix2::from_fn(|r, c| m[(r, c)]), Vector2::new(h[0], h[1]))
            }
        };
        let (m, rhs) = (m + rotor, tau - h);
        // Not `ok_or`: an eagerly built TaskError is dropped at every call (it has drop glue),
        // a measurable cost at the Section VI servo's rate.
        match solve_2x2(&m, &rhs) {
            Some(qdd) => Ok(qdd),
            None => Err(TaskError::NonFinite("qdd")),
        }
    }

    /// The task-plane position `y` and velocity `yd = J qd` of the end frame at `(q, qd)`, and
    /// nothing else: one frame Jacobian (no dJ/dt, no singular values, no singularity check), what
    /// a sensor on the plant reads. The values equal [`PlanarTask::evaluate_kinematics`]'s.
    pub fn position_velocity(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(Vector2<f64>, Vector2<f64>), TaskError> {
        check_finite(&[(q, "q"), (qd, "qd")])?;
        if let Some(closed) = &self.closed_form {
            return Ok(closed.position_velocity(q, qd));
        }
        let data = &mut ws.data;
        let lwa = ReferenceFrame::LocalWorldAligned;
        frame_jacobian(&self.model, data, q.as_slice(), self.end_frame, lwa)?;
        let y = self.project(&data.o_m_f[self.end_frame].trans);
        let j = self.e.tr_mul(&data.j.fixed_view::<3, 2>(0, 0));
        Ok((y, j * qd))
    }

    /// [`PlanarTask::position_velocity`] from the placements and world twists already in `ws`
    /// at `(q, qd)` (as [`crate::algorithms::crba_and_nonlinear_effects`] leaves them): the
    /// end frame's origin moves at `v + w x p` with `(v, w)` its carrier's world twist, so no
    /// Jacobian is formed. Equal to [`PlanarTask::position_velocity`] to rounding.
    #[cfg(feature = "scenario")]
    pub(crate) fn position_velocity_at_velocities(
        &self,
        ws: &TaskWorkspace,
    ) -> Result<(Vector2<f64>, Vector2<f64>), TaskError> {
        let data = &ws.data;
        let p = frame_placement(&self.model, data, self.end_frame)?.trans;
        let twist = self.model.frames[self.end_frame]
            .parent_joint
            .map_or(Motion::zero(), |j| data.o_v[j]);
        let velocity = twist.linear + twist.angular.cross(&p);
        Ok((self.project(&p), self.e.tr_mul(&velocity)))
    }

    /// The generalized gravity `G(q)` of the reduced model alone.
    pub fn gravity(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        check_finite(&[(q, "q")])?;
        if let Some(closed) = &self.closed_form {
            return Ok(closed.gravity(q));
        }
        let g = generalized_gravity(&self.model, &mut ws.data, q.as_slice())?;
        Ok(Vector2::new(g[0], g[1]))
    }

    /// `tau = J^T F` at `q`.
    pub fn force_to_torque(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        f: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        self.kinematics(ws, q, &Vector2::zeros())?;
        Ok(ws.state.force_to_torque(f))
    }

    /// `F = J^-T tau` at `q` (fails near a singularity).
    pub fn torque_to_force(
        &self,
        ws: &mut TaskWorkspace,
        q: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        let st = self.evaluate(ws, q, &Vector2::zeros())?;
        Ok(st.torque_to_force(tau))
    }
}

/// The plane normal of the two active joints at `q` (world), checking the joint conditions.
/// Returns the normal and whether it comes from a revolute axis.
fn joint_normal(
    model: &Model,
    data: &mut Data,
    q: &[f64; 2],
    names: &[String; 2],
    tol: f64,
) -> Result<(Vector3<f64>, bool), TaskError> {
    forward_kinematics(model, data, q)?;
    let axis = |i: usize| model.joints[i].world_axis(&data.o_m_i[i]);
    let rot = |i: usize| model.joints[i].kind != JointKind::Prismatic;
    axes_plane([axis(0), axis(1)], [rot(0), rot(1)], tol).map_err(|fault| match fault {
        AxesFault::NotParallel(angle) => TaskError::AxesNotParallel {
            first: names[0].clone(),
            second: names[1].clone(),
            angle,
            q: *q,
            tolerance: tol,
        },
        AxesFault::PrismaticOutOfPlane { joint, angle } => TaskError::PrismaticNotInPlane {
            joint: names[joint].clone(),
            angle,
            tolerance: tol,
        },
        AxesFault::PrismaticParallel(angle) => TaskError::PrismaticAxesParallel {
            first: names[0].clone(),
            second: names[1].clone(),
            angle,
        },
    })
}

/// The default plane for normal `n0` through the point `p` (see [`PlanarTask::new`]).
pub(super) fn default_plane(n0: &Vector3<f64>, p: &Vector3<f64>) -> TaskPlane {
    let n0 = n0.normalize();
    let x = Vector3::x();
    let first = if n0.dot(&x).abs() <= 0.9 {
        x
    } else {
        Vector3::y()
    };
    let e1 = (first - n0 * n0.dot(&first)).normalize();
    let mut e2 = n0.cross(&e1);
    let sign_of = |v: &Vector3<f64>| {
        for k in [2, 1, 0] {
            if v[k].abs() > 1e-12 {
                return v[k].signum();
            }
        }
        1.0
    };
    e2 *= sign_of(&e2);
    let n = e1.cross(&e2);
    TaskPlane {
        origin: n * n.dot(p),
        e1,
        e2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand-written 2 x 2 solve gives nalgebra's LU solve to the bit: random matrices over
    /// twelve decades (both pivot orders), signed zeros, singular and non-finite ones.
    #[test]
    fn solve_2x2_is_nalgebras_lu_solve_to_the_bit() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut entry = || (uniform() - 0.5) * 10f64.powf(12.0 * uniform() - 6.0);
        let mut cases: Vec<(Matrix2<f64>, Vector2<f64>)> = (0..100_000)
            .map(|_| {
                let m = Matrix2::new(entry(), entry(), entry(), entry());
                (m, Vector2::new(entry(), entry()))
            })
            .collect();
        let b = Vector2::new(0.3, -1.7);
        for m in [
            Matrix2::new(2.0, 1.0, -2.0, 3.0),
            Matrix2::new(0.0, 1.0, 2.0, 3.0),
            Matrix2::new(-0.0, 1.0, 0.0, 3.0),
            Matrix2::new(0.0, 0.0, 0.0, 0.0),
            Matrix2::new(1.0, 2.0, 2.0, 4.0),
            Matrix2::new(1.0, 2.0, 0.0, 0.0),
            Matrix2::new(f64::NAN, 1.0, 1.0, 1.0),
            Matrix2::new(f64::INFINITY, 1.0, 1.0, 1.0),
            Matrix2::new(1.0, 1.0, f64::NAN, 1.0),
        ] {
            cases.push((m, b));
        }
        // Bits, but for a NaN's payload (which the two orders of operations need not share).
        let bit = |x: f64| if x.is_nan() { u64::MAX } else { x.to_bits() };
        let bits = |v: Option<Vector2<f64>>| v.map(|v| (bit(v.x), bit(v.y)));
        for (m, b) in cases {
            assert_eq!(bits(solve_2x2(&m, &b)), bits(m.lu().solve(&b)), "{m} {b}");
        }
    }

    #[test]
    fn the_sensor_view_from_the_dynamics_matches_the_jacobian() {
        for (robot, end, pair) in [
            ("two_link_planar", "ee", ["joint1", "joint2"]),
            ("ur5", "tool0", ["shoulder_lift_joint", "elbow_joint"]),
            ("panda", "panda_hand_tcp", ["panda_joint2", "panda_joint4"]),
        ] {
            let path = format!("{}/robots/{robot}.urdf", env!("CARGO_MANIFEST_DIR"));
            let model = Model::from_urdf_file(path).unwrap();
            let task = PlanarTask::new(&model, &PlanarTaskSpec::new(end, pair)).unwrap();
            let (mut a, mut b) = (task.workspace(), task.workspace());
            let mut x = 0.61f64;
            for _ in 0..50 {
                let mut next = || {
                    x = (x * 7.31 + 0.123).fract();
                    4.0 * x - 2.0
                };
                let (q, qd) = (Vector2::new(next(), next()), Vector2::new(next(), next()));
                let (y, yd) = task.position_velocity(&mut a, &q, &qd).unwrap();
                crba_and_nonlinear_effects(task.model(), &mut b.data, q.as_slice(), qd.as_slice())
                    .unwrap();
                let (y2, yd2) = task.position_velocity_at_velocities(&b).unwrap();
                assert!(
                    (y - y2).norm() <= 1e-15 * (1.0 + y.norm()),
                    "{robot}: {y} {y2}"
                );
                assert!(
                    (yd - yd2).norm() <= 1e-14 * (1.0 + yd.norm()),
                    "{robot}: {yd} {yd2}"
                );
            }
        }
    }

    #[test]
    fn singular_values_match_nalgebra_svd() {
        let mut x = 0.37f64;
        let mut next = || {
            x = (x * 7.31 + 0.123).fract();
            4.0 * x - 2.0
        };
        for _ in 0..200 {
            let m = Matrix2::new(next(), next(), next(), next());
            let sv = m.svd(false, false).singular_values;
            let (smax, smin) = singular_values(&m);
            assert!((smax - sv.max()).abs() < 1e-14 * smax.max(1.0));
            assert!((smin - sv.min()).abs() < 1e-14 * smax.max(1.0));
        }
        // Equal singular values (a rotation times 3): no loss of accuracy.
        let r = Matrix2::new(0.6, -0.8, 0.8, 0.6) * 3.0;
        let (smax, smin) = singular_values(&r);
        assert!((smax - 3.0).abs() < 1e-15 && (smin - 3.0).abs() < 1e-15);
    }

    #[test]
    fn default_plane_rule() {
        let p = Vector3::new(0.3, -0.2, 0.5);
        // Horizontal arm: e1 = X, e2 = Y (Z component zero, so the Y rule), n = +Z.
        for n0 in [Vector3::z(), -Vector3::z()] {
            let pl = default_plane(&n0, &p);
            assert_eq!((pl.e1, pl.e2), (Vector3::x(), Vector3::y()));
            assert!((pl.origin - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-15);
        }
        // Vertical plane normal to Y: e1 = X, e2 = +Z, n = -Y; y = (x, z).
        let pl = default_plane(&Vector3::y(), &p);
        assert!((pl.e1 - Vector3::x()).norm() < 1e-15 && (pl.e2 - Vector3::z()).norm() < 1e-15);
        assert!((pl.normal() + Vector3::y()).norm() < 1e-15);
        // Normal along X: X is the normal, so e1 = Y, e2 = Z.
        let pl = default_plane(&Vector3::x(), &p);
        assert!((pl.e1 - Vector3::y()).norm() < 1e-15 && (pl.e2 - Vector3::z()).norm() < 1e-15);
        // Tilted: e1 is X projected, e2 has a positive Z component.
        let n0 = Vector3::new(0.2, 0.5, 0.8).normalize();
        let pl = default_plane(&n0, &p);
        assert!(pl.e1.dot(&n0).abs() < 1e-15 && pl.e2.dot(&n0).abs() < 1e-15 && pl.e2.z > 0.0);
        assert!(pl.e1.x > 0.0 && pl.e1.y.abs() < 1.0 && (pl.e1.norm() - 1.0).abs() < 1e-15);
        let y = pl.e1.dot(&(p - pl.origin));
        assert!((y - pl.e1.dot(&p)).abs() < 1e-15);
    }
}
