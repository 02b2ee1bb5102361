use nalgebra::{DMatrix, DVector, Matrix6, Matrix6xX, Vector6};

use super::Model;
use nalgebra::Vector3;

use crate::spatial::{BodyCoriolis, Force, Motion, OriginInertia, Se3};

/// Every buffer the algorithms write. Create one per model (and per thread) with [`Data::new`];
/// after that no algorithm allocates.
#[derive(Clone, Debug)]
pub struct Data {
    /// Placement of each joint frame in its parent's frame at the current q.
    pub li_m_i: Vec<Se3>,
    /// Placement of each joint frame in the world.
    pub o_m_i: Vec<Se3>,
    /// Placement of each frame in the world (after [`crate::algorithms::update_frame_placements`]).
    pub o_m_f: Vec<Se3>,
    /// Body twists in the joint frames.
    pub v: Vec<Motion>,
    /// Body spatial accelerations in the joint frames (gravity included as a base acceleration).
    pub a: Vec<Motion>,
    /// Body forces in the joint frames (RNEA).
    pub f: Vec<Force>,
    /// Joint torques (RNEA output).
    pub tau: DVector<f64>,
    /// Generalized gravity G(q).
    pub g: DVector<f64>,
    /// Nonlinear effects C(q, v) v + G(q).
    pub nle: DVector<f64>,
    /// Joint accelerations (ABA output).
    pub ddq: DVector<f64>,
    /// Mass matrix M(q), full and symmetric (CRBA output).
    pub m: DMatrix<f64>,
    /// Coriolis matrix with dM/dt = C + C^T.
    pub c: DMatrix<f64>,
    /// Frame Jacobian, rows [linear; angular].
    pub j: Matrix6xX<f64>,
    /// Time derivative of the frame Jacobian.
    pub jdot: Matrix6xX<f64>,
    /// World-frame joint motion subspaces (columns of the joint Jacobian at the world origin).
    pub o_s: Vec<Motion>,
    /// Their time derivatives.
    pub o_sdot: Vec<Motion>,
    /// World-frame body twists at the world origin.
    pub o_v: Vec<Motion>,
    /// World-frame (composite) inertias about the world origin (CRBA, Coriolis).
    pub(crate) o_yc: Vec<OriginInertia>,
    /// World-frame spatial accelerations (ABA, [`crate::algorithms::crba_and_nonlinear_effects`]).
    pub(crate) o_a: Vec<Motion>,
    /// World-frame body forces about the world origin
    /// ([`crate::algorithms::crba_and_nonlinear_effects`]).
    pub(crate) o_f: Vec<Force>,
    /// Subtree masses and first moments in the world frame (generalized gravity).
    pub(crate) subtree_mass: Vec<f64>,
    pub(crate) subtree_moment: Vec<Vector3<f64>>,
    /// The joints that move one frame, base first (capacity nv, so filling it never allocates).
    pub(crate) path: Vec<usize>,
    /// Composite Coriolis factors of the subtrees (Coriolis matrix).
    pub(crate) o_bc: Vec<BodyCoriolis>,
    pub(crate) ia: Vec<Matrix6<f64>>,
    pub(crate) pa: Vec<Vector6<f64>>,
    pub(crate) u: Vec<Vector6<f64>>,
    pub(crate) d_inv: Vec<f64>,
    pub(crate) u_bias: Vec<f64>,
    pub(crate) c_bias: Vec<Motion>,
}

impl Data {
    pub fn new(model: &Model) -> Data {
        let n = model.nv();
        let nf = model.frames.len();
        Data {
            li_m_i: vec![Se3::identity(); n],
            o_m_i: vec![Se3::identity(); n],
            o_m_f: vec![Se3::identity(); nf],
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            tau: DVector::zeros(n),
            g: DVector::zeros(n),
            nle: DVector::zeros(n),
            ddq: DVector::zeros(n),
            m: DMatrix::zeros(n, n),
            c: DMatrix::zeros(n, n),
            j: Matrix6xX::zeros(n),
            jdot: Matrix6xX::zeros(n),
            o_s: vec![Motion::zero(); n],
            o_sdot: vec![Motion::zero(); n],
            o_v: vec![Motion::zero(); n],
            o_yc: vec![OriginInertia::zero(); n],
            o_a: vec![Motion::zero(); n],
            o_f: vec![Force::zero(); n],
            subtree_mass: vec![0.0; n],
            subtree_moment: vec![Vector3::zeros(); n],
            path: Vec::with_capacity(n),
            o_bc: vec![BodyCoriolis::zero(); n],
            ia: vec![Matrix6::zeros(); n],
            pa: vec![Vector6::zeros(); n],
            u: vec![Vector6::zeros(); n],
            d_inv: vec![0.0; n],
            u_bias: vec![0.0; n],
            c_bias: vec![Motion::zero(); n],
        }
    }
}
