use nalgebra::{DMatrix, DVector};

use super::check_len;
use super::kinematics::placement_of;
use crate::error::DynamicsError;
use crate::multibody::{Data, Joint, Model};
use crate::spatial::{Inertia, Motion, OriginInertia, Se3};

/// Composite rigid-body algorithm: the joint-space mass matrix `M(q)`, full and symmetric.
///
/// Everything is expressed in the world frame: with `Ic_i` the composite inertia of the subtree
/// of joint `i` (a plain sum of world-frame [`OriginInertia`]s) and `S_j` the world subspaces,
/// `M_ji = S_j . (Ic_i S_i)` for every `j` on the path from `i` to the base, so no force is
/// carried from frame to frame. The world placements `data.o_m_i` are left at `q` (the forward
/// kinematics is fused into the first pass), and the world subspaces `data.o_s`; the
/// parent-relative placements `data.li_m_i` are not written (nothing here needs them, and
/// storing them cost a sixth of the first pass's stores).
pub fn crba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    check_len(model, "q", q)?;
    mass_matrix_passes::<false>(model, data, q, &[]);
    Ok(&data.m)
}

/// [`crba`] and the nonlinear effects `h = C(q, v) v + G(q)` (in `data.nle`) in the same two
/// passes: what forward dynamics `M qdd = tau - h` needs.
///
/// The bias is Newton-Euler in the world frame, on crba's world inertias `Y_i` and subspaces
/// `S_i`: `v_i = v_p + S_i qd_i`, `a_i = a_p + v_i x S_i qd_i` (gravity as the base's upward
/// acceleration), `f_i = Y_i a_i + v_i x* Y_i v_i`, summed toward the base as they are (every
/// force is about the world origin), `h_i = S_i . f_i`. Against [`crba`] then
/// [`super::nonlinear_effects`] it saves the frame-to-frame transforms of the local RNEA and a
/// forward kinematics. Leaves what [`crba`] leaves, and the world twists in `data.o_v`.
pub fn crba_and_nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<(&'d DMatrix<f64>, &'d DVector<f64>), DynamicsError> {
    check_len(model, "q", q)?;
    check_len(model, "v", v)?;
    mass_matrix_passes::<true>(model, data, q, v);
    let data: &'d Data = data;
    Ok((&data.m, &data.nle))
}

/// CRBA's two passes; with `BIAS`, the world-frame Newton-Euler of
/// [`crba_and_nonlinear_effects`] at velocity `v` alongside (a constant, so that [`crba`]'s own
/// code carries none of it).
fn mass_matrix_passes<const BIAS: bool>(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    let nv = model.nv();
    // Every per-joint array sliced to nv once, so that indexing by a joint below needs no check
    // of its own (only parent indices are checked).
    let (joints, inertias) = (&model.joints[..nv], &model.inertias[..nv]);
    let o_m_i = &mut data.o_m_i[..nv];
    let o_s = &mut data.o_s[..nv];
    let o_yc = &mut data.o_yc[..nv];
    // Empty without the bias: crba pays for no slicing it does not use.
    let n_bias = if BIAS { nv } else { 0 };
    let (o_v, o_a) = (&mut data.o_v[..n_bias], &mut data.o_a[..n_bias]);
    let o_f = &mut data.o_f[..n_bias];
    let a0 = Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    // Forward kinematics fused with the world inertias and subspaces: one pass.
    for i in 0..nv {
        let joint = &joints[i];
        let (_, o) = placement_of(joint, q[i], o_m_i);
        o_m_i[i] = o;
        let o = &o_m_i[i];
        o_s[i] = joint.world_subspace(o);
        if BIAS {
            let vj = o_s[i].scale(v[i]);
            let (vp, ap) = joint
                .parent
                .map_or((Motion::zero(), a0), |p| (o_v[p], o_a[p]));
            let vi = vp + vj;
            let ai = ap + vi.cross(&vj);
            o_v[i] = vi;
            o_a[i] = ai;
        }
    }
    world_inertias(inertias, o_m_i, o_yc);
    if BIAS {
        for i in 0..nv {
            let (y, vi, ai) = (&o_yc[i], &o_v[i], &o_a[i]);
            o_f[i] = y.mul_motion(ai) + vi.cross_force(&y.mul_motion(vi));
        }
    }
    // Composite inertias (and, with the bias, composite forces), leaves to base: a child's
    // index is above its parent's, so each is complete when it is added to its parent.
    let nle = &mut data.nle.as_mut_slice()[..n_bias];
    for i in (0..nv).rev() {
        if BIAS {
            nle[i] = o_s[i].dot(&o_f[i]);
        }
        if let Some(p) = joints[i].parent {
            let child = o_yc[i];
            o_yc[p] += child;
            if BIAS {
                let fi = o_f[i];
                o_f[p] += fi;
            }
        }
    }
    mass_matrix_columns(joints, o_s, o_yc, &mut data.m.as_mut_slice()[..nv * nv]);
}

/// `M_ji = S_j . (Ic_i S_i)` for every joint `i` and each `j` on its path to the base, both
/// halves of the symmetric matrix `m` (column-major, nv x nv). A joint whose child is the next
/// joint takes that child along in the second SIMD lane: the two share every ancestor, so
/// each ancestor's subspace is paired with both momenta at once.
#[inline(always)]
fn mass_matrix_columns(joints: &[Joint], o_s: &[Motion], o_yc: &[OriginInertia], m: &mut [f64]) {
    let nv = joints.len();
    let (o_s, o_yc) = (&o_s[..nv], &o_yc[..nv]);
    let mut put = |r: usize, c: usize, x: f64| {
        m[r + c * nv] = x;
        m[c + r * nv] = x;
    };
    let mut i = 0;
    while i < nv {
        let paired = i + 1 < nv && joints[i + 1].parent == Some(i);
        if !paired {
            // The composite body's momentum when joint i moves at unit rate.
            let f = o_yc[i].mul_motion(&o_s[i]);
            put(i, i, o_s[i].dot(&f));
            let mut j = i;
            while let Some(p) = joints[j].parent {
                put(p, i, o_s[p].dot(&f));
                j = p;
            }
            i += 1;
            continue;
        }
        let k = i + 1;
        let f = OriginInertia::mul_motions([&o_yc[i], &o_yc[k]], [&o_s[i], &o_s[k]]);
        let [m_ii, m_ik] = f.dot_with(&o_s[i]);
        put(i, i, m_ii);
        put(i, k, m_ik);
        put(k, k, f.dot_with(&o_s[k])[1]);
        let mut j = i;
        while let Some(p) = joints[j].parent {
            let [m_pi, m_pk] = f.dot_with(&o_s[p]);
            put(p, i, m_pi);
            put(p, k, m_pk);
            j = p;
        }
        i += 2;
    }
}

/// The bodies' inertias about the world origin at their world placements `o_m_i`, into `out`
/// (all three sliced alike), two bodies at a time: each is independent of the others, so the
/// two-lane kernel [`OriginInertia::from_inertias_in`] takes one body per lane.
#[inline(always)]
pub(crate) fn world_inertias(inertias: &[Inertia], o_m_i: &[Se3], out: &mut [OriginInertia]) {
    let n = out.len();
    let (inertias, o_m_i) = (&inertias[..n], &o_m_i[..n]);
    let mut pairs = out.chunks_exact_mut(2);
    for (k, pair) in (&mut pairs).enumerate() {
        let (a, b) = (2 * k, 2 * k + 1);
        let two = [&inertias[a], &inertias[b]];
        let [ya, yb] = OriginInertia::from_inertias_in(two, [&o_m_i[a], &o_m_i[b]]);
        pair[0] = ya;
        pair[1] = yb;
    }
    if let [last] = pairs.into_remainder() {
        *last = OriginInertia::from_inertia_in(&inertias[n - 1], &o_m_i[n - 1]);
    }
}
