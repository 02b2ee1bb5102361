use nalgebra::DMatrix;

use super::kinematics::{world_velocities, world_velocities_at_placements};
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::{BodyCoriolis, OriginInertia};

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
        data.o_bc[i] = BodyCoriolis::new(&data.o_v[i], &inertia);
    }
    // Column-major n x n: (r, c) at r + c n.
    let c = data.c.as_mut_slice();
    for i in (0..n).rev() {
        let s_i = data.o_s[i];
        let ic = &data.o_yc[i];
        let bc = &data.o_bc[i];
        // Row i against ancestors j (and j = i): C_ji = S_j . (Ic_i Sdot_i + Bc_i S_i),
        // C_ij = (Ic_i S_i) . Sdot_j + (Bc_i^T S_i) . S_j (whose linear half is zero).
        let f1 = ic.mul_motion(&data.o_sdot[i]) + bc.mul_motion(&s_i);
        let f2 = ic.mul_motion(&s_i);
        let f3 = bc.tr_mul_angular(&s_i);
        c[i + i * n] = s_i.dot(&f1);
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            let (s_p, sd_p) = (&data.o_s[p], &data.o_sdot[p]);
            c[p + i * n] = s_p.dot(&f1);
            c[i + p * n] = sd_p.dot(&f2) + s_p.angular.dot(&f3);
            j = p;
        }
        if let Some(p) = model.joints[i].parent {
            let (ic, bc) = (data.o_yc[i], data.o_bc[i]);
            data.o_yc[p] += ic;
            data.o_bc[p] += bc;
        }
    }
}
