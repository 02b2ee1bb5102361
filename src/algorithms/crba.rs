use nalgebra::DMatrix;

use super::check_len;
use super::kinematics::placement_of;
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
    let nv = model.nv();
    // Every per-joint array sliced to nv once, so that indexing by a joint below needs no check
    // of its own (only parent indices are checked).
    let (joints, inertias) = (&model.joints[..nv], &model.inertias[..nv]);
    let o_m_i = &mut data.o_m_i[..nv];
    let li_m_i = &mut data.li_m_i[..nv];
    let o_s = &mut data.o_s[..nv];
    let o_yc = &mut data.o_yc[..nv];
    // Forward kinematics fused with the world inertias and subspaces: one pass.
    for i in 0..nv {
        let joint = &joints[i];
        let (li, o) = placement_of(joint, q[i], o_m_i);
        o_m_i[i] = o;
        li_m_i[i] = li;
        let o = &o_m_i[i];
        o_s[i] = joint.world_subspace(o);
        o_yc[i] = OriginInertia::from_inertia_in(&inertias[i], o);
    }
    // Column-major nv x nv: (r, c) at r + c nv (a slice, not the matrix's two-index checks).
    let m = &mut data.m.as_mut_slice()[..nv * nv];
    for i in (0..nv).rev() {
        // The composite body's momentum when joint i moves at unit rate.
        let f = o_yc[i].mul_motion(&o_s[i]);
        m[i + i * nv] = o_s[i].dot(&f);
        let mut j = i;
        while let Some(p) = joints[j].parent {
            let mji = o_s[p].dot(&f);
            m[p + i * nv] = mji;
            m[i + p * nv] = mji;
            j = p;
        }
        if let Some(p) = joints[i].parent {
            let child = o_yc[i];
            o_yc[p] += child;
        }
    }
    Ok(&data.m)
}
