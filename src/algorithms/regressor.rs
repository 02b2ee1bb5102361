//! The joint-torque regressor: inverse dynamics written linear in the inertial parameters,
//! `tau = Y(q, v, a) pi`, and its Slotine-Li form
//! `Y(q, v, v_r, a_r) pi = M(q) a_r + C(q, v) v_r + g(q)` with the Coriolis matrix `C` of
//! [`super::coriolis_matrix`] (the one with `dM/dt = C + C^T`, so `dM/dt - 2C` is skew), which
//! an adaptive inner loop (Slotine and Li, the paper's reference 24) needs.
//!
//! Each moving body (one per joint, fixed children merged) has ten parameters, in Pinocchio's
//! order (`Inertia::toDynamicParameters`), expressed in its joint's frame:
//! `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`, the rotational inertia `I`
//! taken about the frame's origin (not the centre of mass). [`dynamic_parameters`] reads them off
//! a model and [`Model::with_dynamic_parameters`] builds a model from them.
//!
//! How it is computed: a forward pass gives each body's twist `v_k` (from `v`), the twist
//! `w_k` of `v_r` and the acceleration `b_k = X b_parent + S a_r + v_k x S v_r,k` (the base
//! accelerating upwards against gravity). The body's force is linear in its parameters,
//! `f_k = A_I(b_k) pi_k + B_k(v_k) w_k` with `I x = A_I(x) pi` and the Coriolis factor
//! `B(v) w = 1/2 [v x* (I w) - I (v x w) + w x* (I v)]` of
//! [`crate::spatial::BodyCoriolis`] (`B(v) v = v x* I v`: with `v_r = v` this is the RNEA force).
//! Joint `i` sees `S_i . f_k` for every body `k` of its subtree, carried to frame `i`.
//!
//! ```
//! use iivs::algorithms::{dynamic_parameters, joint_torque_regressor, rnea, Regressor};
//! use iivs::{Data, Model};
//!
//! let model = Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf")).unwrap();
//! let (mut data, mut reg) = (Data::new(&model), Regressor::new(&model));
//! let (q, v, a) = ([0.1, -0.4, 0.9, 0.2, -0.3, 0.5], [0.3; 6], [-0.2; 6]);
//! let y = joint_torque_regressor(&model, &mut data, &mut reg, &q, &v, &a).unwrap().clone();
//! let tau = y * dynamic_parameters(&model);
//! let tau_rnea = rnea(&model, &mut data, &q, &v, &a).unwrap();
//! assert!((tau - tau_rnea).norm() < 1e-9);
//! ```

use nalgebra::{DMatrix, DVector, Vector3};

use super::{check_len, forward_kinematics};
use crate::error::{DynamicsError, ModelError};
use crate::multibody::{BodyPart, Data, Model};
use crate::spatial::{Force, Inertia, Motion, OriginInertia};

/// Inertial parameters per moving body.
pub const PARAMS_PER_BODY: usize = 10;

/// Names of a body's ten parameters, in order (for tables and output columns).
pub const PARAMETER_NAMES: [&str; PARAMS_PER_BODY] = [
    "m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz",
];

/// The regressor matrix and its scratch, sized for one model (nothing is allocated per call).
#[derive(Debug, Clone)]
pub struct Regressor {
    /// `Y`, `nv x 10 nv`: column block `k` multiplies body `k`'s parameters.
    pub y: DMatrix<f64>,
    twist: Vec<Motion>,
    twist_r: Vec<Motion>,
    accel_r: Vec<Motion>,
}

impl Regressor {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        Self {
            y: DMatrix::zeros(n, PARAMS_PER_BODY * n),
            twist: vec![Motion::zero(); n],
            twist_r: vec![Motion::zero(); n],
            accel_r: vec![Motion::zero(); n],
        }
    }
}

/// `Y` with `tau = Y pi = rnea(q, v, a)` (Pinocchio's `computeJointTorqueRegressor`).
pub fn joint_torque_regressor<'r>(
    model: &Model,
    data: &mut Data,
    reg: &'r mut Regressor,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<&'r DMatrix<f64>, DynamicsError> {
    slotine_li_regressor(model, data, reg, q, v, v, a)
}

/// `Y` with `Y pi = M(q) a_r + C(q, v) v_r + g(q)`, `C` the Coriolis matrix of
/// [`super::coriolis_matrix`]; with `v_r = v` it is [`joint_torque_regressor`].
pub fn slotine_li_regressor<'r>(
    model: &Model,
    data: &mut Data,
    reg: &'r mut Regressor,
    q: &[f64],
    v: &[f64],
    v_r: &[f64],
    a_r: &[f64],
) -> Result<&'r DMatrix<f64>, DynamicsError> {
    check_len(model, "v", v)?;
    check_len(model, "v_r", v_r)?;
    check_len(model, "a_r", a_r)?;
    if reg.y.nrows() != model.nv() || reg.twist.len() != model.nv() {
        return Err(DynamicsError::Dimension {
            what: "regressor buffers (Regressor::new of another model)",
            expected: model.nv(),
            got: reg.twist.len(),
        });
    }
    forward_kinematics(model, data, q)?;
    forward_pass(model, data, reg, v, v_r, a_r);
    backward_pass(model, data, reg);
    Ok(&reg.y)
}

/// Body twists of `v` and `v_r` and the reference acceleration, in each joint's frame.
fn forward_pass(
    model: &Model,
    data: &Data,
    reg: &mut Regressor,
    v: &[f64],
    v_r: &[f64],
    a_r: &[f64],
) {
    let up = Motion::new(-model.gravity, Vector3::zeros());
    for (i, joint) in model.joints.iter().enumerate() {
        let x = &data.li_m_i[i];
        let (vp, wp, bp) = match joint.parent {
            Some(p) => (
                x.act_inv_motion(&reg.twist[p]),
                x.act_inv_motion(&reg.twist_r[p]),
                x.act_inv_motion(&reg.accel_r[p]),
            ),
            None => (Motion::zero(), Motion::zero(), x.act_inv_motion(&up)),
        };
        let s = joint.subspace();
        let vi = vp + s.scale(v[i]);
        let sw = s.scale(v_r[i]);
        reg.twist[i] = vi;
        reg.twist_r[i] = wp + sw;
        reg.accel_r[i] = bp + s.scale(a_r[i]) + vi.cross(&sw);
    }
}

/// Fills `Y` column block by column block: body `k`'s ten force columns carried from its frame
/// up through its ancestors, each joint taking `S . f`.
fn backward_pass(model: &Model, data: &Data, reg: &mut Regressor) {
    reg.y.fill(0.0);
    for k in 0..model.nv() {
        let mut cols = body_force_columns(&reg.twist[k], &reg.twist_r[k], &reg.accel_r[k]);
        let mut i = k;
        loop {
            let s = model.joints[i].subspace();
            for (c, f) in cols.iter().enumerate() {
                reg.y[(i, PARAMS_PER_BODY * k + c)] = s.dot(f);
            }
            let Some(p) = model.joints[i].parent else {
                break;
            };
            let x = &data.li_m_i[i];
            for f in cols.iter_mut() {
                *f = x.act_force(f);
            }
            i = p;
        }
    }
}

/// The ten columns of `f = I b + B(v) w` in the body's parameters:
/// `A_I(b) + 1/2 [v x* A_I(w) - A_I(v x w) + w x* A_I(v)]`.
fn body_force_columns(v: &Motion, w: &Motion, b: &Motion) -> [Force; PARAMS_PER_BODY] {
    let (ab, aw, av, avw) = (
        inertia_columns(b),
        inertia_columns(w),
        inertia_columns(v),
        inertia_columns(&v.cross(w)),
    );
    std::array::from_fn(|c| {
        let coriolis = v.cross_force(&aw[c]) - avw[c] + w.cross_force(&av[c]);
        ab[c] + coriolis.scale(0.5)
    })
}

/// The columns of `x -> I x` in the ten parameters: with `I x = (m x_l + x_a x h,
/// h x x_l + I_o x_a)`.
fn inertia_columns(x: &Motion) -> [Force; PARAMS_PER_BODY] {
    let (l, a) = (&x.linear, &x.angular);
    let z = Vector3::zeros();
    let e = [Vector3::x(), Vector3::y(), Vector3::z()];
    let h = |k: usize| Force::new(a.cross(&e[k]), e[k].cross(l));
    let rot = |r: Vector3<f64>| Force::new(z, r);
    [
        Force::new(*l, z),
        h(0),
        h(1),
        h(2),
        rot(Vector3::new(a.x, 0.0, 0.0)),
        rot(Vector3::new(a.y, a.x, 0.0)),
        rot(Vector3::new(0.0, a.y, 0.0)),
        rot(Vector3::new(a.z, 0.0, a.x)),
        rot(Vector3::new(0.0, a.z, a.y)),
        rot(Vector3::new(0.0, 0.0, a.z)),
    ]
}

/// The model's parameter vector `pi` (length `10 nv`, body by body in joint order).
pub fn dynamic_parameters(model: &Model) -> DVector<f64> {
    let mut pi = DVector::zeros(PARAMS_PER_BODY * model.nv());
    for (k, inertia) in model.inertias.iter().enumerate() {
        let o = OriginInertia::from_inertia(inertia);
        let r = &o.rot;
        let body = [
            o.mass,
            o.h.x,
            o.h.y,
            o.h.z,
            r[(0, 0)],
            r[(0, 1)],
            r[(1, 1)],
            r[(0, 2)],
            r[(1, 2)],
            r[(2, 2)],
        ];
        pi.rows_mut(PARAMS_PER_BODY * k, PARAMS_PER_BODY)
            .copy_from_slice(&body);
    }
    pi
}

impl Model {
    /// A copy of the model whose bodies carry the parameters `pi` (the layout of
    /// [`dynamic_parameters`]). Each body's inertia becomes one part (named after its first
    /// link), so [`Model::with_scaled_links`] then scales the body as a whole. Refused, naming
    /// the body, when `pi` has the wrong length or a body is not physical: a negative or
    /// non-finite mass, a first moment without mass, or a rotational inertia about the centre
    /// of mass that is not positive semi-definite.
    pub fn with_dynamic_parameters(&self, pi: &[f64]) -> Result<Model, ModelError> {
        let n = PARAMS_PER_BODY * self.nv();
        if pi.len() != n {
            return Err(ModelError::ParameterCount {
                got: pi.len(),
                bodies: self.nv(),
            });
        }
        let mut out = self.clone();
        for k in 0..self.nv() {
            let body = &pi[PARAMS_PER_BODY * k..PARAMS_PER_BODY * (k + 1)];
            let link = self.joints[k].child_link.clone();
            let inertia = body_inertia(body).map_err(|reason| ModelError::InvalidInertia {
                link: link.clone(),
                reason,
            })?;
            out.inertias[k] = inertia;
            let first = self.body_parts[k]
                .first()
                .map_or(link, |part| part.link.clone());
            out.body_parts[k] = vec![BodyPart {
                link: first,
                inertia,
            }];
        }
        Ok(out)
    }
}

/// A body's [`Inertia`] (about its centre of mass) from its ten parameters.
fn body_inertia(p: &[f64]) -> Result<Inertia, String> {
    if let Some(bad) = p.iter().find(|x| !x.is_finite()) {
        return Err(format!("parameter {bad} is not finite"));
    }
    let (m, h) = (p[0], Vector3::new(p[1], p[2], p[3]));
    #[rustfmt::skip]
    let rot = nalgebra::Matrix3::new(
        p[4], p[5], p[7],
        p[5], p[6], p[8],
        p[7], p[8], p[9],
    );
    if m < 0.0 {
        return Err(format!("mass {m} is negative"));
    }
    let scale = rot.abs().max().max(h.abs().max()).max(m);
    let c = if m > 0.0 {
        h / m
    } else if h.norm() <= 1e-12 * scale {
        Vector3::zeros()
    } else {
        return Err(format!("first moment {h:?} without mass"));
    };
    // I_c = I_o - m (|c|^2 1 - c c^T).
    let mut ic = rot + c * c.transpose() * m;
    let d = m * c.norm_squared();
    for i in 0..3 {
        ic[(i, i)] -= d;
    }
    let least = ic.symmetric_eigenvalues().min();
    if least < -1e-9 * scale.max(f64::MIN_POSITIVE) {
        return Err(format!(
            "rotational inertia about the centre of mass has eigenvalue {least:.3e} < 0"
        ));
    }
    Ok(Inertia::new(m, c, ic))
}

/// The identifiable (base) parameters of a set of motions: the columns of `Y` that the states
/// can tell apart, found by a QR decomposition with column pivoting of the stacked regressor.
/// `pi_base = pi[independent] + combination * pi[dependent]` and, at every state in the span of
/// the samples, `Y pi = Y[:, independent] pi_base`: an adaptation on `pi_base` sees everything
/// the motion can see and nothing it cannot.
#[derive(Debug, Clone)]
pub struct BaseParameters {
    /// Indices into `pi` of the base columns (the QR's first `rank` pivots, ascending).
    pub independent: Vec<usize>,
    /// Indices into `pi` of the other columns (those with a nonzero column among them are
    /// combinations of the independent ones; the rest are invisible to the motion).
    pub dependent: Vec<usize>,
    /// `rank x dependent.len()`: how each dependent parameter enters the base parameters.
    pub combination: DMatrix<f64>,
}

impl BaseParameters {
    /// `pi_base` of a full parameter vector.
    pub fn reduce(&self, pi: &DVector<f64>) -> DVector<f64> {
        let pick = |ix: &[usize]| DVector::from_iterator(ix.len(), ix.iter().map(|&i| pi[i]));
        pick(&self.independent) + &self.combination * pick(&self.dependent)
    }

    /// The base columns of a regressor `y` (all rows).
    pub fn columns(&self, y: &DMatrix<f64>) -> DMatrix<f64> {
        DMatrix::from_fn(y.nrows(), self.independent.len(), |r, c| {
            y[(r, self.independent[c])]
        })
    }
}

/// [`BaseParameters`] of the stacked rows `rows` (joint indices) of `Y(q, v, a)` over `states`
/// (each `(q, v, a)`). A column whose pivot falls below `1e-10` of the largest is dependent.
pub fn base_parameters(
    model: &Model,
    data: &mut Data,
    reg: &mut Regressor,
    states: &[(Vec<f64>, Vec<f64>, Vec<f64>)],
    rows: &[usize],
) -> Result<BaseParameters, DynamicsError> {
    if let Some(&bad) = rows.iter().find(|&&r| r >= model.nv()) {
        return Err(DynamicsError::JointIndex(bad));
    }
    let p = PARAMS_PER_BODY * model.nv();
    let mut stacked = DMatrix::zeros(rows.len() * states.len(), p);
    for (s, (q, v, a)) in states.iter().enumerate() {
        let y = joint_torque_regressor(model, data, reg, q, v, a)?;
        for (k, &r) in rows.iter().enumerate() {
            stacked.row_mut(s * rows.len() + k).copy_from(&y.row(r));
        }
    }
    if !stacked.iter().all(|x| x.is_finite()) {
        return Err(DynamicsError::NonFinite("the stacked regressor"));
    }
    let qr = stacked.col_piv_qr();
    let r = qr.r();
    let mut perm = DMatrix::<f64>::identity(p, p);
    qr.p().permute_columns(&mut perm);
    let order: Vec<usize> = (0..p).map(|c| perm.column(c).imax()).collect();
    let top = r.diagonal().amax();
    let rank = (0..r.nrows().min(p))
        .take_while(|&k| r[(k, k)].abs() > 1e-10 * top)
        .count();
    // R = [R1 R2]: Y P = Q [R1 R2], so Y pi = Q R1 (pi_1 + R1^-1 R2 pi_2).
    let r1 = r.view((0, 0), (rank, rank)).into_owned();
    let r2 = r.view((0, rank), (rank, p - rank)).into_owned();
    let beta = r1
        .solve_upper_triangular(&r2)
        .ok_or(DynamicsError::NonFinite("the base-parameter combination"))?;
    let (mut independent, dependent) = (order[..rank].to_vec(), order[rank..].to_vec());
    // Ascending base columns, the combination's rows permuted alike.
    let mut idx: Vec<usize> = (0..rank).collect();
    idx.sort_by_key(|&k| independent[k]);
    let combination = DMatrix::from_fn(rank, p - rank, |i, j| beta[(idx[i], j)]);
    independent = idx.iter().map(|&k| order[k]).collect();
    Ok(BaseParameters {
        independent,
        dependent,
        combination,
    })
}
