use nalgebra::{DMatrix, DVector};

use super::crba::world_inertias;
use super::kinematics::world_velocities;
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::{BodyCoriolis, Force};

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
    coriolis_passes::<false>(model, data);
    Ok(&data.c)
}

/// The mass matrix `M(q)` (as [`crate::algorithms::crba`]), the Coriolis matrix `C(q, v)` (as
/// [`coriolis_matrix`]) and the generalized gravity `G(q)` (as
/// [`crate::algorithms::generalized_gravity`]) from one forward kinematics and one pass over
/// the subtrees: the Coriolis passes already form each composite body's momentum `Ic_i S_i`,
/// whose pairings with the ancestors' subspaces are M's entries, and the composite inertia's
/// mass and first moment give `G_i = S_i . (m_i a_g, h_i x a_g)`. The joint-space terms of the
/// task model (25) at the cost of the Coriolis matrix alone. Stored in `data.m`, `data.c`,
/// `data.g`.
pub fn mass_coriolis_gravity<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<MassCoriolisGravity<'d>, DynamicsError> {
    world_velocities(model, data, q, v)?;
    coriolis_passes::<true>(model, data);
    let data: &'d Data = data;
    Ok(MassCoriolisGravity {
        m: &data.m,
        c: &data.c,
        g: &data.g,
    })
}

/// What [`mass_coriolis_gravity`] returns.
#[derive(Clone, Copy, Debug)]
pub struct MassCoriolisGravity<'d> {
    pub m: &'d DMatrix<f64>,
    pub c: &'d DMatrix<f64>,
    pub g: &'d DVector<f64>,
}

/// The two passes of [`coriolis_matrix`] over the world placements and twists in `data`; with
/// `MASS`, M and G of [`mass_coriolis_gravity`] too (a constant, so that the Coriolis matrix
/// alone carries none of it).
fn coriolis_passes<const MASS: bool>(model: &Model, data: &mut Data) {
    let n = model.nv();
    world_inertias(&model.inertias, &data.o_m_i, &mut data.o_yc[..n]);
    for i in 0..n {
        data.o_bc[i] = BodyCoriolis::new(&data.o_v[i], &data.o_yc[i]);
    }
    let a_g = -model.gravity;
    // Column-major n x n: (r, c) at r + c n.
    let c = data.c.as_mut_slice();
    let m = &mut data.m.as_mut_slice()[..if MASS { n * n } else { 0 }];
    let g = &mut data.g.as_mut_slice()[..if MASS { n } else { 0 }];
    for i in (0..n).rev() {
        let s_i = data.o_s[i];
        let ic = &data.o_yc[i];
        let bc = &data.o_bc[i];
        // Row i against ancestors j (and j = i): C_ji = S_j . (Ic_i Sdot_i + Bc_i S_i),
        // C_ij = (Ic_i S_i) . Sdot_j + (Bc_i^T S_i) . S_j (whose linear half is zero);
        // M_ji = S_j . (Ic_i S_i).
        let f1 = ic.mul_motion(&data.o_sdot[i]) + bc.mul_motion(&s_i);
        let f2 = ic.mul_motion(&s_i);
        let f3 = bc.tr_mul_angular(&s_i);
        c[i + i * n] = s_i.dot(&f1);
        if MASS {
            m[i + i * n] = s_i.dot(&f2);
            g[i] = s_i.dot(&Force::holding_up(ic.mass, &ic.h, &a_g));
        }
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            let (s_p, sd_p) = (&data.o_s[p], &data.o_sdot[p]);
            c[p + i * n] = s_p.dot(&f1);
            c[i + p * n] = sd_p.dot(&f2) + s_p.angular.dot(&f3);
            if MASS {
                let mpi = s_p.dot(&f2);
                m[p + i * n] = mpi;
                m[i + p * n] = mpi;
            }
            j = p;
        }
        if let Some(p) = model.joints[i].parent {
            let (ic, bc) = (data.o_yc[i], data.o_bc[i]);
            data.o_yc[p] += ic;
            data.o_bc[p] += bc;
        }
    }
}
