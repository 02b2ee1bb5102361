//! [`RedundantTask`]: a planar task of k >= 2 active joints turning about parallel axes (issue
//! 37), and its task-space model through the dynamically consistent inverse (Khatib, "A unified
//! approach for motion and force control of robot manipulators", 1987).
//!
//! The image task is two-dimensional, so with k > 2 joints the arm is redundant for it: the
//! 2 x k Jacobian `J` has no inverse and the Cartesian model (25) (`H = J^-T M J^-1`, ...) is
//! not defined. Its place is taken by the task dynamics seen through
//! `Jbar = M^-1 J^T Lambda`, the inverse of `J` weighted by the mass matrix:
//!
//! - `Lambda = (J M^-1 J^T)^-1` (2 x 2, symmetric positive definite where `J` has rank 2);
//! - `mu = Jbar^T C qd - Lambda dJ/dt qd` and `p = Jbar^T G`, the task's Coriolis/centrifugal
//!   and gravity forces;
//! - `N = I - Jbar J` (k x k), whose transpose `N^T = I - J^T Jbar^T` projects joint torques
//!   into the null space: with `tau = J^T F + N^T tau_0` the end link obeys
//!   `Lambda ydd + mu + p = F` whatever `tau_0` (`J M^-1 N^T = 0`), the task dynamics of (25)
//!   with `H = Lambda`, `D yd + W = mu + p`.
//!
//! For k = 2, `Jbar = J^-1`, `N = 0`, and `Lambda`, [`RedundantState::d`], `p` are (25)'s `H`,
//! `D`, `W` (tests/redundant_task.rs compares them with [`super::PlanarTask`]'s to 1e-12). For
//! k > 2, `mu = D yd + (Jbar^T C - Lambda dJ/dt) N qd`: the null-space motion adds a coupling
//! term the paper's model has not, which the bound rho of (32) has to cover (see
//! `control::null_space`).

use nalgebra::{DMatrix, DVector, Matrix2, Matrix2xX, Matrix3x2, MatrixXx2, Vector2, Vector3};

use super::pairs::{axes_plane, line_angle, AxesFault};
use super::planar::{
    check_locks_in_limits, checked_plane, default_plane, joint_range, singular_values,
};
use super::redundant_links::LinkTerms;
use super::{PlanarTolerances, TaskError, TaskPlane};
use crate::algorithms::{
    aba, forward_kinematics, frame_jacobian, frame_jacobian_time_variation_at_velocities,
    frame_placement, mass_coriolis_gravity, ReferenceFrame,
};
use crate::multibody::{Data, JointKind, Model};

/// At most this many points in the motion check's grid over the k active joints (the samples
/// per joint are lowered until `samples^k` fits; see `grid_points`).
const MAX_GRID_POINTS: usize = 4096;

/// What a [`RedundantTask`] is built from.
#[derive(Clone, Debug, PartialEq)]
pub struct RedundantTaskSpec {
    /// The URDF link whose origin is the controlled point `y`.
    pub end_link: String,
    /// The k >= 2 active joints, root first (the order of q).
    pub active: Vec<String>,
    /// Angles of locked joints; every joint neither active nor listed is locked at 0, and every
    /// lock must lie within the joint's limits (as [`super::PlanarTaskSpec::locked`]).
    pub locked: Vec<(String, f64)>,
    /// The task plane; `None`: the default plane of [`super::PlanarTask::new`].
    pub plane: Option<TaskPlane>,
    /// Below this smallest singular value of `J` (m/rad) the task counts as singular (default
    /// 1e-4).
    pub singularity_threshold: f64,
    pub tolerances: PlanarTolerances,
}

impl RedundantTaskSpec {
    /// A spec with every other joint locked at 0, the default plane and thresholds.
    pub fn new(end_link: &str, active: &[&str]) -> Self {
        Self {
            end_link: end_link.to_string(),
            active: active.iter().map(|s| s.to_string()).collect(),
            locked: Vec::new(),
            plane: None,
            singularity_threshold: 1e-4,
            tolerances: PlanarTolerances::default(),
        }
    }

    /// Adds a locked joint angle.
    pub fn lock(mut self, joint: &str, angle: f64) -> Self {
        self.locked.push((joint.to_string(), angle));
        self
    }

    /// Locks every joint that is neither active nor listed at [`super::valid_lock_angle`].
    pub fn with_valid_locks(mut self, model: &Model) -> Self {
        for joint in &model.joints {
            let listed = self.locked.iter().any(|(n, _)| *n == joint.name);
            if !listed && !self.active.contains(&joint.name) {
                let angle = super::valid_lock_angle(&joint.limits);
                self.locked.push((joint.name.clone(), angle));
            }
        }
        self
    }

    pub fn with_plane(mut self, plane: TaskPlane) -> Self {
        self.plane = Some(plane);
        self
    }
}

/// Everything [`RedundantTask::evaluate`] computes at `(q, qd)` (k active joints).
#[derive(Clone, Debug, PartialEq)]
pub struct RedundantState {
    pub q: DVector<f64>,
    pub qd: DVector<f64>,
    /// World position of the end link, its in-plane coordinates and their rate `J qd`.
    pub position: Vector3<f64>,
    pub y: Vector2<f64>,
    pub yd: Vector2<f64>,
    /// `J = E^T J_linear` (2 x k, LOCAL_WORLD_ALIGNED) and its time derivative.
    pub j: Matrix2xX<f64>,
    pub jdot: Matrix2xX<f64>,
    /// Singular values of `J`.
    pub sigma_min: f64,
    pub sigma_max: f64,
    /// Joint-space `M(q)`, `M^-1`, `C(q, qd)` (with `dM/dt = C + C^T`) and `G(q)` (k joints).
    pub m: DMatrix<f64>,
    pub m_inv: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub g: DVector<f64>,
    /// `Lambda = (J M^-1 J^T)^-1`: the task-space inertia (25)'s `H` becomes.
    pub lambda: Matrix2<f64>,
    /// `Jbar = M^-1 J^T Lambda` (k x 2), the dynamically consistent inverse: `J Jbar = I`.
    pub j_bar: MatrixXx2<f64>,
    /// `N = I - Jbar J` (k x k); `N^T` projects torques into the null space.
    pub null: DMatrix<f64>,
    /// `mu = Jbar^T C qd - Lambda dJ/dt qd` and `p = Jbar^T G`: the task's Coriolis and
    /// gravity forces (`Lambda ydd + mu + p = F` under `tau = J^T F + N^T tau_0`).
    pub mu: Vector2<f64>,
    pub p: Vector2<f64>,
    /// `D = Jbar^T (C - M Jbar dJ/dt) Jbar`: (25)'s `D` for k = 2; for k > 2,
    /// `mu = D yd + (Jbar^T C - Lambda dJ/dt) N qd`.
    pub d: Matrix2<f64>,
    /// Each URDF link's share of `M`, `C`, `G` at this state (the per-link rho of (32)).
    pub links: LinkTerms,
}

impl RedundantState {
    /// The number of active joints.
    pub fn k(&self) -> usize {
        self.q.len()
    }

    /// `N^T tau_0`: the part of `tau_0` that leaves the task's acceleration unchanged.
    pub fn null_space_torque(&self, tau0: &DVector<f64>) -> DVector<f64> {
        self.null.tr_mul(tau0)
    }

    /// `tau = J^T F + N^T tau_0`.
    pub fn torque(&self, f: &Vector2<f64>, tau0: &DVector<f64>) -> DVector<f64> {
        self.j.tr_mul(f) + self.null_space_torque(tau0)
    }

    /// The end link's in-plane acceleration `J qdd + dJ/dt qd` for joint accelerations `qdd`.
    pub fn task_acceleration(&self, qdd: &DVector<f64>) -> Vector2<f64> {
        &self.j * qdd + &self.jdot * &self.qd
    }

    /// `Lambda^-1 (F - mu - p)`: the task acceleration the model gives under
    /// `tau = J^T F + N^T tau_0`.
    pub fn model_task_acceleration(&self, f: &Vector2<f64>) -> Option<Vector2<f64>> {
        self.lambda
            .cholesky()
            .map(|ch| ch.solve(&(f - self.mu - self.p)))
    }

    /// `|Jbar|`, the spectral norm of the dynamically consistent inverse (`|J^-1|` for k = 2):
    /// the gain from joint torques to task forces in bounds such as rho of (32).
    pub fn j_bar_norm(&self) -> f64 {
        let jb = &self.j_bar;
        singular_values(&(jb.transpose() * jb)).0.sqrt()
    }
}

/// Scratch for one [`RedundantTask`]: a [`Data`] of the reduced model and the state.
#[derive(Clone, Debug)]
pub struct RedundantWorkspace {
    pub data: Data,
    pub state: RedundantState,
}

/// A planar task driven by k >= 2 active joints about parallel axes (see the module docs).
#[derive(Clone, Debug)]
pub struct RedundantTask {
    /// The reduced k-joint model (locked joints fixed, bodies merged).
    model: Model,
    end_frame: usize,
    end_link: String,
    active: Vec<String>,
    active_full: Vec<usize>,
    q_full: Vec<f64>,
    plane: TaskPlane,
    normal: Vector3<f64>,
    offset: f64,
    e: Matrix3x2<f64>,
    threshold: f64,
    locked: Vec<(String, f64)>,
}

/// The active joints of the full model (k >= 2, distinct, root first) and its configuration
/// with every locked joint at its angle in `spec.locked` (others at 0).
fn select_joints(
    model: &Model,
    spec: &RedundantTaskSpec,
) -> Result<(Vec<usize>, Vec<f64>), TaskError> {
    if spec.active.len() < 2 {
        return Err(TaskError::TooFewActive(spec.active.clone()));
    }
    let mut active = Vec::with_capacity(spec.active.len());
    for name in &spec.active {
        let j = model
            .joint_id(name)
            .ok_or_else(|| TaskError::UnknownJoint(name.clone()))?;
        if active.contains(&j) {
            return Err(TaskError::SameJoint(name.clone()));
        }
        active.push(j);
    }
    if active.windows(2).any(|w| w[0] > w[1]) {
        return Err(TaskError::ActiveOrderOfMany(spec.active.clone()));
    }
    let mut q_full = vec![0.0; model.nv()];
    for (name, angle) in &spec.locked {
        let j = model
            .joint_id(name)
            .ok_or_else(|| TaskError::UnknownJoint(name.clone()))?;
        if active.contains(&j) {
            return Err(TaskError::LockedActive(name.clone()));
        }
        if !angle.is_finite() {
            return Err(TaskError::NonFinite("locked joint angle"));
        }
        q_full[j] = *angle;
    }
    check_locks_in_limits(model, &spec.locked, &active, &q_full)?;
    Ok((active, q_full))
}

/// Every active joint of the reduced model moves the end link: the chain `0 <- 1 <- ... <- k-1`
/// carries its frame.
fn check_chain(
    reduced: &Model,
    end_frame: usize,
    active: &[String],
    end_link: &str,
) -> Result<(), TaskError> {
    let k = active.len();
    let not_moved = |j: usize| TaskError::NotMovedBy {
        joint: active[j].clone(),
        end_link: end_link.to_string(),
    };
    if reduced.frames[end_frame].parent_joint != Some(k - 1) {
        return Err(not_moved(k - 1));
    }
    match (1..k).find(|&i| reduced.joints[i].parent != Some(i - 1)) {
        Some(i) => Err(not_moved(i - 1)),
        None => Ok(()),
    }
}

/// The plane normal of the k active joints at `q`, checking the axis conditions for every pair
/// (rotational axes parallel, prismatic ones in the plane, no two prismatic along one line).
fn joints_normal(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    names: &[String],
    tol: f64,
) -> Result<Vector3<f64>, TaskError> {
    forward_kinematics(model, data, q)?;
    let axis = |i: usize| model.joints[i].world_axis(&data.o_m_i[i]);
    let rot = |i: usize| model.joints[i].kind != JointKind::Prismatic;
    let k = names.len();
    let mut first_pair = None;
    for a in 0..k {
        for b in a + 1..k {
            match axes_plane([axis(a), axis(b)], [rot(a), rot(b)], tol) {
                Ok((n, _)) => first_pair = first_pair.or(Some(n)),
                Err(fault) => return Err(pair_fault(fault, [a, b], names, q, tol)),
            }
        }
    }
    // Every pair passed: the rotational axes are parallel and the prismatic ones in their
    // plane, so the normal is the first rotational axis (the first pair's, with none).
    match (0..k).find(|&i| rot(i)) {
        Some(i) => Ok(axis(i)),
        None => first_pair.ok_or_else(|| TaskError::TooFewActive(names.to_vec())),
    }
}

/// The [`TaskError`] of an axis fault of the pair `[a, b]`.
fn pair_fault(
    fault: AxesFault,
    [a, b]: [usize; 2],
    names: &[String],
    q: &[f64],
    tol: f64,
) -> TaskError {
    match fault {
        AxesFault::NotParallel(angle) => TaskError::AxesNotParallelOfMany {
            first: names[a].clone(),
            second: names[b].clone(),
            angle,
            q: q.to_vec(),
            tolerance: tol,
        },
        AxesFault::PrismaticOutOfPlane { joint, angle } => TaskError::PrismaticNotInPlane {
            joint: names[[a, b][joint]].clone(),
            angle,
            tolerance: tol,
        },
        AxesFault::PrismaticParallel(angle) => TaskError::PrismaticAxesParallel {
            first: names[a].clone(),
            second: names[b].clone(),
            angle,
        },
    }
}

/// The points of the motion check: `n^k` points of the box `ranges`, `n` the samples per joint
/// lowered until the grid has at most [`MAX_GRID_POINTS`]; when even `2^k` has more (k > 12),
/// [`MAX_GRID_POINTS`] points drawn from a fixed-seed generator in the box instead.
fn grid_points(ranges: &[(f64, f64)], samples: usize) -> Box<dyn Iterator<Item = Vec<f64>> + '_> {
    let k = ranges.len() as u32;
    let fits = |n: usize| n.checked_pow(k).is_some_and(|p| p <= MAX_GRID_POINTS);
    if !fits(2) {
        let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
        return Box::new((0..MAX_GRID_POINTS).map(move |_| {
            ranges
                .iter()
                .map(|&(lo, hi)| {
                    seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                    lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
                })
                .collect()
        }));
    }
    let mut n = samples.max(2);
    while !fits(n) {
        n -= 1;
    }
    Box::new((0..n.pow(k)).map(move |mut index| {
        ranges
            .iter()
            .map(|&(lo, hi)| {
                let i = index % n;
                index /= n;
                lo + (hi - lo) * i as f64 / (n - 1) as f64
            })
            .collect()
    }))
}

/// Smallest and largest singular values of a 2 x k matrix, through the 2 x 2 factor `R^T` of
/// `J = R^T Q^T` (the QR decomposition of `J^T`), which keeps them accurate.
fn singular_values_2xk(j: &Matrix2xX<f64>) -> (f64, f64) {
    let r = j.transpose().qr().r();
    let r2 = Matrix2::from_fn(|a, b| if a < r.nrows() { r[(a, b)] } else { 0.0 });
    let (smax, smin) = singular_values(&r2.transpose());
    (smin, smax)
}

impl RedundantTask {
    /// Builds the task and checks that the arm is planar-projectable with these k joints, as
    /// [`super::PlanarTask::new`] does for two: every active joint moves the end link (a chain
    /// root first), the axis conditions hold for every pair of active joints (at the reference
    /// pose and over a grid of their ranges, at most 4096 points), the end link stays in its
    /// plane over the grid, and the Jacobian is not singular over the whole grid.
    pub fn new(model: &Model, spec: &RedundantTaskSpec) -> Result<RedundantTask, TaskError> {
        let end_frame = model
            .frame_id(&spec.end_link)
            .ok_or_else(|| TaskError::UnknownLink(spec.end_link.clone()))?;
        let (active_full, q_full) = select_joints(model, spec)?;
        let locks: Vec<(usize, f64)> = (0..model.nv())
            .filter(|j| !active_full.contains(j))
            .map(|j| (j, q_full[j]))
            .collect();
        let reduced = model.locked(&locks)?;
        let active: Vec<String> = active_full
            .iter()
            .map(|&j| model.joints[j].name.clone())
            .collect();
        check_chain(&reduced, end_frame, &active, &spec.end_link)?;
        if !(spec.singularity_threshold >= 0.0) {
            return Err(TaskError::InvalidOption(format!(
                "singularity threshold {} must be >= 0",
                spec.singularity_threshold
            )));
        }
        let ranges = (0..active.len())
            .map(|i| joint_range(&reduced, i))
            .collect::<Result<Vec<_>, _>>()?;
        let q_ref: Vec<f64> = ranges
            .iter()
            .map(|&(lo, hi)| {
                if lo <= 0.0 && 0.0 <= hi {
                    0.0
                } else {
                    0.5 * (lo + hi)
                }
            })
            .collect();
        let tol = spec.tolerances;
        let mut data = Data::new(&reduced);
        let n0 = joints_normal(&reduced, &mut data, &q_ref, &active, tol.angle)?;
        let p_ref = frame_placement(&reduced, &data, end_frame)?.trans;
        let plane = match spec.plane {
            Some(p) => checked_plane(p, &n0, tol.angle)?,
            None => default_plane(&n0, &p_ref),
        };
        let normal = plane.normal();
        let offset = normal.dot(&(p_ref - plane.origin));
        let locked = locks
            .iter()
            .map(|&(j, q)| (model.joints[j].name.clone(), q))
            .collect();
        let task = RedundantTask {
            model: reduced,
            end_frame,
            end_link: spec.end_link.clone(),
            active,
            active_full,
            q_full,
            plane,
            normal,
            offset,
            e: Matrix3x2::from_columns(&[plane.e1, plane.e2]),
            threshold: spec.singularity_threshold,
            locked,
        };
        task.check_grid(&mut data, &ranges, &tol)?;
        Ok(task)
    }

    /// The motion check over the grid of `ranges`: axes parallel, the end link in its plane,
    /// and somewhere a smallest singular value of `J` above the threshold.
    fn check_grid(
        &self,
        data: &mut Data,
        ranges: &[(f64, f64)],
        tol: &PlanarTolerances,
    ) -> Result<(), TaskError> {
        let k = self.k();
        let mut max_sigma_min: f64 = 0.0;
        let mut max_column = vec![0.0f64; k];
        for q in grid_points(ranges, tol.samples) {
            joints_normal(&self.model, data, &q, &self.active, tol.angle)?;
            let lwa = ReferenceFrame::LocalWorldAligned;
            frame_jacobian(&self.model, data, &q, self.end_frame, lwa)?;
            let p = data.o_m_f[self.end_frame].trans;
            let distance = self.normal.dot(&(p - self.plane.origin)) - self.offset;
            if !(distance.abs() <= tol.distance) {
                return Err(TaskError::LeavesPlaneOfMany {
                    q,
                    distance: distance.abs(),
                    tolerance: tol.distance,
                });
            }
            let j = self.e.tr_mul(&data.j.fixed_rows::<3>(0).columns(0, k));
            max_sigma_min = max_sigma_min.max(singular_values_2xk(&j).0);
            for (c, m) in max_column.iter_mut().enumerate() {
                *m = m.max(j.column(c).norm());
            }
        }
        let threshold = self.threshold.max(1e-12);
        if max_sigma_min <= threshold {
            let still = (0..k)
                .find(|&c| max_column[c] <= threshold)
                .map(|c| self.active[c].clone());
            return Err(TaskError::DegenerateJacobian {
                max_sigma_min,
                threshold,
                still,
            });
        }
        Ok(())
    }

    /// The number of active joints.
    pub fn k(&self) -> usize {
        self.active.len()
    }

    /// The reduced k-joint model (the plant's joint space).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Active joint names in the order of `q` (root first).
    pub fn active_joints(&self) -> &[String] {
        &self.active
    }

    /// Full-model indices of the active joints.
    pub fn active_indices(&self) -> &[usize] {
        &self.active_full
    }

    /// Locked joints (name, angle), in the full model's order.
    pub fn locked_joints(&self) -> &[(String, f64)] {
        &self.locked
    }

    pub fn end_link(&self) -> &str {
        &self.end_link
    }

    pub fn plane(&self) -> &TaskPlane {
        &self.plane
    }

    /// Signed distance of the end effector's plane from the task plane along the normal.
    pub fn plane_offset(&self) -> f64 {
        self.offset
    }

    /// The smallest singular value of `J` below which the task counts as singular.
    pub fn singularity_threshold(&self) -> f64 {
        self.threshold
    }

    /// The sampling range of active joint `i` (its limits, cut to one turn for rotational
    /// joints), as [`super::PlanarTask::joint_range`].
    pub fn joint_range(&self, i: usize) -> Result<(f64, f64), TaskError> {
        joint_range(&self.model, i)
    }

    /// The URDF position limits `(lower, upper)` of active joint `i`.
    pub fn limits(&self, i: usize) -> (f64, f64) {
        let l = &self.model.joints[i].limits;
        (l.lower, l.upper)
    }

    /// The full model's configuration: locked joints at their angles, the active ones at `q`.
    pub fn full_configuration(&self, q: &DVector<f64>) -> Vec<f64> {
        let mut full = self.q_full.clone();
        for (&j, &x) in self.active_full.iter().zip(q.iter()) {
            full[j] = x;
        }
        full
    }

    /// In-plane coordinates of a world point.
    pub fn project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        self.e.tr_mul(&(p - self.plane.origin))
    }

    /// A workspace for [`RedundantTask::evaluate`].
    pub fn workspace(&self) -> RedundantWorkspace {
        let k = self.k();
        let (v, m) = (DVector::zeros(k), DMatrix::zeros(k, k));
        RedundantWorkspace {
            data: Data::new(&self.model),
            state: RedundantState {
                q: v.clone(),
                qd: v.clone(),
                position: Vector3::zeros(),
                y: Vector2::zeros(),
                yd: Vector2::zeros(),
                j: Matrix2xX::zeros(k),
                jdot: Matrix2xX::zeros(k),
                sigma_min: 0.0,
                sigma_max: 0.0,
                m_inv: m.clone(),
                c: m.clone(),
                null: m.clone(),
                m,
                g: v,
                lambda: Matrix2::zeros(),
                j_bar: MatrixXx2::zeros(k),
                mu: Vector2::zeros(),
                p: Vector2::zeros(),
                d: Matrix2::zeros(),
                links: LinkTerms::new(&self.model),
            },
        }
    }

    /// `q` and `qd` of k finite numbers each.
    pub(super) fn check_state(
        &self,
        named: &[(&DVector<f64>, &'static str)],
    ) -> Result<(), TaskError> {
        for (x, what) in named {
            if x.len() != self.k() {
                return Err(TaskError::WrongLength {
                    what,
                    expected: self.k(),
                    got: x.len(),
                });
            }
            if !x.iter().all(|v| v.is_finite()) {
                return Err(TaskError::NonFinite(what));
            }
        }
        Ok(())
    }

    /// The in-plane position `y(q)` and the 2 x k Jacobian at `q` (for the inverse
    /// kinematics; `q` is checked by the caller).
    pub(super) fn position_and_jacobian(
        &self,
        data: &mut Data,
        q: &DVector<f64>,
    ) -> Result<(Vector2<f64>, Matrix2xX<f64>), TaskError> {
        let lwa = ReferenceFrame::LocalWorldAligned;
        let jac = frame_jacobian(&self.model, data, q.as_slice(), self.end_frame, lwa)?;
        let j = self.e.tr_mul(&jac.fixed_rows::<3>(0).columns(0, self.k()));
        Ok((self.project(&data.o_m_f[self.end_frame].trans), j))
    }

    /// The in-plane position `y(q)` alone.
    pub fn position(
        &self,
        ws: &mut RedundantWorkspace,
        q: &DVector<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        self.check_state(&[(q, "q")])?;
        forward_kinematics(&self.model, &mut ws.data, q.as_slice())?;
        let p = frame_placement(&self.model, &ws.data, self.end_frame)?.trans;
        Ok(self.project(&p))
    }

    /// Everything at `(q, qd)`: `y`, `yd`, `J`, `dJ/dt`, `M`, `M^-1`, `C`, `G` and the task
    /// model `Lambda`, `Jbar`, `N`, `mu`, `p`, `D` (see the module docs). Fails with
    /// [`TaskError::SingularOfMany`] when the smallest singular value of `J` is below the
    /// threshold.
    pub fn evaluate<'w>(
        &self,
        ws: &'w mut RedundantWorkspace,
        q: &DVector<f64>,
        qd: &DVector<f64>,
    ) -> Result<&'w RedundantState, TaskError> {
        self.joint_dynamics(ws, q, qd)?;
        let k = self.k();
        let (model, data) = (&self.model, &mut ws.data);
        let lwa = ReferenceFrame::LocalWorldAligned;
        frame_jacobian_time_variation_at_velocities(model, data, self.end_frame, lwa)?;
        let st = &mut ws.state;
        st.position = data.o_m_f[self.end_frame].trans;
        st.y = self.project(&st.position);
        st.j = self.e.tr_mul(&data.j.fixed_rows::<3>(0).columns(0, k));
        st.jdot = self.e.tr_mul(&data.jdot.fixed_rows::<3>(0).columns(0, k));
        st.yd = &st.j * qd;
        (st.sigma_min, st.sigma_max) = singular_values_2xk(&st.j);
        if !(st.sigma_min >= self.threshold) || !(st.sigma_min > 1e-150) {
            return Err(TaskError::SingularOfMany {
                q: q.iter().copied().collect(),
                value: st.sigma_min,
                threshold: self.threshold,
            });
        }
        task_model(st)
    }

    /// The joint-space part of [`RedundantTask::evaluate`]: `q`, `qd`, `M`, `C`, `G` and the
    /// per-link terms in `ws.state` (the task quantities are left as they were), whatever `J`'s
    /// rank (the derived bounds sample the whole range).
    pub(super) fn joint_dynamics(
        &self,
        ws: &mut RedundantWorkspace,
        q: &DVector<f64>,
        qd: &DVector<f64>,
    ) -> Result<(), TaskError> {
        self.check_state(&[(q, "q"), (qd, "qd")])?;
        let (model, data) = (&self.model, &mut ws.data);
        mass_coriolis_gravity(model, data, q.as_slice(), qd.as_slice())?;
        let st = &mut ws.state;
        st.q.copy_from(q);
        st.qd.copy_from(qd);
        st.m.copy_from(&data.m);
        st.c.copy_from(&data.c);
        st.g.copy_from(&data.g);
        st.links.update(model, data);
        Ok(())
    }

    /// The plant: joint accelerations of the reduced model under torques `tau` (ABA).
    pub fn forward_dynamics(
        &self,
        ws: &mut RedundantWorkspace,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
    ) -> Result<DVector<f64>, TaskError> {
        self.check_state(&[(q, "q"), (qd, "qd"), (tau, "tau")])?;
        let qdd = aba(
            &self.model,
            &mut ws.data,
            q.as_slice(),
            qd.as_slice(),
            tau.as_slice(),
        )?;
        Ok(qdd.clone())
    }

    /// The angle of the axes' normal and the task plane's normal (0 within rounding: checked
    /// at construction), for reports.
    pub fn normal_angle(&self, ws: &mut RedundantWorkspace, q: &DVector<f64>) -> f64 {
        if forward_kinematics(&self.model, &mut ws.data, q.as_slice()).is_err() {
            return f64::NAN;
        }
        let axis = self.model.joints[0].world_axis(&ws.data.o_m_i[0]);
        line_angle(&axis, &self.normal)
    }
}

/// Khatib's task model from `J`, `dJ/dt`, `M`, `C`, `G` in `st` (see the module docs).
fn task_model(st: &mut RedundantState) -> Result<&RedundantState, TaskError> {
    let m_inv =
        st.m.clone()
            .cholesky()
            .ok_or(TaskError::MassNotPositiveDefinite)?
            .inverse();
    st.m_inv = (&m_inv + m_inv.transpose()) * 0.5;
    let mj = &st.m_inv * st.j.transpose();
    let a: Matrix2<f64> = &st.j * &mj;
    let lambda = a
        .try_inverse()
        .ok_or(TaskError::NonFinite("(J M^-1 J^T)^-1"))?;
    st.lambda = (lambda + lambda.transpose()) * 0.5;
    st.j_bar = &mj * st.lambda;
    let k = st.k();
    st.null = DMatrix::identity(k, k) - &st.j_bar * &st.j;
    let jbt = st.j_bar.transpose();
    st.mu = &jbt * (&st.c * &st.qd) - st.lambda * (&st.jdot * &st.qd);
    st.p = &jbt * &st.g;
    let coupling = &st.c - &st.m * &st.j_bar * &st.jdot;
    st.d = &jbt * coupling * &st.j_bar;
    let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
    if !(finite(st.lambda.as_slice())
        && finite(st.mu.as_slice())
        && finite(st.p.as_slice())
        && finite(st.d.as_slice()))
    {
        return Err(TaskError::NonFinite("the task model"));
    }
    Ok(st)
}
