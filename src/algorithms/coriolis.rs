use nalgebra::{DMatrix, Matrix6, Vector6};

use super::forward_kinematics_velocity;
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::{skew, Motion};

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
    forward_kinematics_velocity(model, data, q, v)?;
    let n = model.nv();
    for i in 0..n {
        let o_inertia = model.inertias[i].transformed(&data.o_m_i[i]).matrix();
        data.o_ic[i] = o_inertia;
        data.o_bc[i] = body_coriolis(&data.o_v[i], &o_inertia);
    }
    for i in (0..n).rev() {
        let s_i = data.o_s[i].to_vector();
        let sd_i = data.o_sdot[i].to_vector();
        let ic = &data.o_ic[i];
        let bc = &data.o_bc[i];
        // Row i against ancestors j (and j = i): C_ji = S_j . (Ic_i Sdot_i + Bc_i S_i),
        // C_ij = (Ic_i S_i) . Sdot_j + (Bc_i^T S_i) . S_j.
        let f1 = ic * sd_i + bc * s_i;
        let f2 = ic * s_i;
        let f3 = bc.tr_mul(&s_i);
        data.c[(i, i)] = s_i.dot(&f1);
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            let s_p = data.o_s[p].to_vector();
            let sd_p = data.o_sdot[p].to_vector();
            data.c[(p, i)] = s_p.dot(&f1);
            data.c[(i, p)] = f2.dot(&sd_p) + f3.dot(&s_p);
            j = p;
        }
        if let Some(p) = model.joints[i].parent {
            let (ic, bc) = (data.o_ic[i], data.o_bc[i]);
            data.o_ic[p] += ic;
            data.o_bc[p] += bc;
        }
    }
    Ok(&data.c)
}

/// `B = 1/2 [ (v x*) I - I (v x) + (I v) x-bar ]` for a body of world inertia `I` and twist `v`.
pub(crate) fn body_coriolis(v: &Motion, inertia: &Matrix6<f64>) -> Matrix6<f64> {
    let vx = v.cross_matrix();
    let vx_star = -vx.transpose();
    let h: Vector6<f64> = inertia * v.to_vector();
    let f = skew(&nalgebra::Vector3::new(h[0], h[1], h[2]));
    let nn = skew(&nalgebra::Vector3::new(h[3], h[4], h[5]));
    let mut hbar = Matrix6::zeros();
    hbar.fixed_slice_mut::<3, 3>(0, 3).copy_from(&(-f));
    hbar.fixed_slice_mut::<3, 3>(3, 0).copy_from(&(-f));
    hbar.fixed_slice_mut::<3, 3>(3, 3).copy_from(&(-nn));
    (vx_star * inertia - inertia * vx + hbar) * 0.5
}
