use nalgebra::DMatrix;

use super::check_len;
use super::kinematics::placement_step;
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::OriginInertia;

/// Composite rigid-body algorithm: the joint-space mass matrix `M(q)`, full and symmetric.
///
/// Everything is expressed in the world frame: with `Ic_i` the composite inertia of the subtree
/// of joint `i` (a plain sum of world-frame [`OriginInertia`]s) and `S_j` the world subspaces,
/// `M_ji = S_j . (Ic_i S_i)` for every `j` on the path from `i` to the base, so no force is
/// carried from frame to frame. The placements `data.li_m_i` and `data.o_m_i` are left at `q`
/// (the forward kinematics is fused into the first pass), and the world subspaces `data.o_s`.
pub fn crba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    check_len(model, "q", q)?;
    // Forward kinematics fused with the world inertias and subspaces: one pass.
    for (i, joint) in model.joints.iter().enumerate() {
        placement_step(model, data, q, i);
        let o_m_i = &data.o_m_i[i];
        data.o_s[i] = joint.world_subspace(o_m_i);
        data.o_yc[i] = OriginInertia::from_inertia_in(&model.inertias[i], o_m_i);
    }
    let nv = model.nv();
    // Column-major nv x nv: (r, c) at r + c nv (a slice, not the matrix's two-index checks).
    let m = data.m.as_mut_slice();
    for i in (0..nv).rev() {
        // The composite body's momentum when joint i moves at unit rate.
        let f = data.o_yc[i].mul_motion(&data.o_s[i]);
        m[i + i * nv] = data.o_s[i].dot(&f);
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            let mji = data.o_s[p].dot(&f);
            m[p + i * nv] = mji;
            m[i + p * nv] = mji;
            j = p;
        }
        if let Some(p) = model.joints[i].parent {
            let child = data.o_yc[i];
            data.o_yc[p] += child;
        }
    }
    Ok(&data.m)
}
