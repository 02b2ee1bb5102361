use nalgebra::{DMatrix, Matrix3, Matrix6};

use super::kinematics::{world_velocities, world_velocities_at_placements};
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::{skew, Force, Motion, OriginInertia};

/// The Coriolis matrix `C(q, v)` with `C v` the Coriolis and centrifugal torques and
/// `dM/dt = C + C^T` (so `dM/dt - 2C` is skew-symmetric, the property used after (30)).
///
/// With world-frame body Jacobians `J_k`, inertias `I_k` and twists `v_k`,
/// `C = sum_k J_k^T (I_k dJ_k/dt + B_k J_k)` where
/// `B_k = 1/2 [ (v_k x*) I_k - I_k (v_k x) + (I_k v_k) x-bar ]` and `(h x-bar) m = m x* h`.
/// `B_k + B_k^T = dI_k/dt` gives the symmetric split of `dM/dt`, and `B_k v_k = v_k x* I_k v_k`
/// gives the right `C v`. Entries are assembled from subtree sums of `I_k` and `B_k`.
pub fn coriolis_matrix<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    world_velocities(model, data, q, v)?;
    coriolis_passes(model, data);
    Ok(&data.c)
}

/// [`coriolis_matrix`] at the placements already in `data` (the last forward kinematics, or
/// [`crate::algorithms::crba`]'s): one forward kinematics fewer after the mass matrix.
pub(crate) fn coriolis_matrix_at_placements<'d>(
    model: &Model,
    data: &'d mut Data,
    v: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    world_velocities_at_placements(model, data, v)?;
    coriolis_passes(model, data);
    Ok(&data.c)
}

/// The two passes of [`coriolis_matrix`] over the world placements and twists in `data`.
fn coriolis_passes(model: &Model, data: &mut Data) {
    let n = model.nv();
    for i in 0..n {
        let inertia = OriginInertia::from_inertia_in(&model.inertias[i], &data.o_m_i[i]);
        data.o_yc[i] = inertia;
        data.o_bc[i] = body_coriolis(&data.o_v[i], &inertia);
    }
    for i in (0..n).rev() {
        let s_i = data.o_s[i];
        let sd_i = data.o_sdot[i];
        let s_iv = s_i.to_vector();
        let ic = &data.o_yc[i];
        let bc = &data.o_bc[i];
        // Row i against ancestors j (and j = i): C_ji = S_j . (Ic_i Sdot_i + Bc_i S_i),
        // C_ij = (Ic_i S_i) . Sdot_j + (Bc_i^T S_i) . S_j.
        let f1 = ic.mul_motion(&sd_i) + Force::from_vector(&(bc * s_iv));
        let f2 = ic.mul_motion(&s_i);
        let f3 = Force::from_vector(&bc.tr_mul(&s_iv));
        data.c[(i, i)] = s_i.dot(&f1);
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            let (s_p, sd_p) = (&data.o_s[p], &data.o_sdot[p]);
            data.c[(p, i)] = s_p.dot(&f1);
            data.c[(i, p)] = sd_p.dot(&f2) + s_p.dot(&f3);
            j = p;
        }
        if let Some(p) = model.joints[i].parent {
            let (ic, bc) = (data.o_yc[i], data.o_bc[i]);
            data.o_yc[p] += ic;
            data.o_bc[p] += bc;
        }
    }
}

/// `B = 1/2 [ (v x*) I - I (v x) + (I v) x-bar ]` for a body of world inertia `I` and twist `v`,
/// by 3x3 blocks. `I` is symmetric and `(v x*) = -(v x)^T`, so `(v x*) I - I (v x) = A + A^T`
/// with `A = (v x*) I`; with `I = [[m 1, -H], [H, I_o]]` (`H = [h]x`) and `v = (v, w)`,
/// `V = [v]x`, `W = [w]x`: `A = [[m W, -W H], [m V + W H, W I_o - V H]]`, whose upper left block
/// is skew and drops out of `A + A^T`. With the momentum `(k_l, k_a) = I v`,
/// `(I v) x-bar = [[0, -[k_l]x], [-[k_l]x, -[k_a]x]]`.
pub(crate) fn body_coriolis(v: &Motion, inertia: &OriginInertia) -> Matrix6<f64> {
    let vx = skew(&v.linear);
    let wx = skew(&v.angular);
    let hx = skew(&inertia.h);
    let k = inertia.mul_motion(v);
    let (klx, kax) = (skew(&k.linear), skew(&k.angular));
    let wh = wx * hx;
    let a12: Matrix3<f64> = -wh;
    let a21: Matrix3<f64> = vx * inertia.mass + wh;
    let a22: Matrix3<f64> = wx * inertia.rot - vx * hx;
    let mut b = Matrix6::zeros();
    b.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&((a12 + a21.transpose() - klx) * 0.5));
    b.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&((a21 + a12.transpose() - klx) * 0.5));
    b.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&((a22 + a22.transpose() - kax) * 0.5));
    b
}
