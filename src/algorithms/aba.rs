use nalgebra::{DVector, Vector3};

use super::crba::world_inertias;
use super::{check_len, forward_kinematics};
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::Motion;

/// Articulated-body algorithm: joint accelerations `ddq` with `M ddq + C v + G = tau`
/// (forward dynamics), in O(n), stored in `data.ddq`.
///
/// Every spatial quantity is expressed in the world frame (at the world origin), so the
/// articulated inertias of children add to their parent's without a change of frame: the only
/// transforms are those of the rigid-body inertias into the world. The world subspaces and twists
/// are left in `data.o_s` and `data.o_v`.
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_len(model, "v", v)?;
    check_len(model, "tau", tau)?;
    forward_kinematics(model, data, q)?;
    let n = model.nv();
    world_inertias(&model.inertias, &data.o_m_i, &mut data.o_yc[..n]);
    // Pass 1: twists, velocity-product accelerations c = v x (S qdot) and bias forces.
    for (i, joint) in model.joints.iter().enumerate() {
        let o_s = joint.world_subspace(&data.o_m_i[i]);
        let vj = o_s.scale(v[i]);
        let o_v = match joint.parent {
            Some(p) => data.o_v[p] + vj,
            None => vj,
        };
        data.o_s[i] = o_s;
        data.o_v[i] = o_v;
        data.c_bias[i] = o_v.cross(&vj);
        let inertia = &data.o_yc[i];
        data.ia[i] = inertia.matrix();
        data.pa[i] = o_v.cross_force(&inertia.mul_motion(&o_v)).to_vector();
    }
    // Pass 2: articulated inertias and bias forces, leaves to root.
    for i in (0..n).rev() {
        let s = data.o_s[i].to_vector();
        let u = data.ia[i] * s;
        let d_inv = 1.0 / s.dot(&u);
        let ui = tau[i] - s.dot(&data.pa[i]);
        data.u[i] = u;
        data.d_inv[i] = d_inv;
        data.u_bias[i] = ui;
        if let Some(p) = model.joints[i].parent {
            let ia = data.ia[i] - u * (u.transpose() * d_inv);
            let pa = data.pa[i] + ia * data.c_bias[i].to_vector() + u * (ui * d_inv);
            data.ia[p] += ia;
            data.pa[p] += pa;
        }
    }
    // Pass 3: accelerations, root to leaves (gravity as an upward base acceleration).
    let a0 = Motion::new(-model.gravity, Vector3::zeros());
    for (i, joint) in model.joints.iter().enumerate() {
        let a = joint.parent.map_or(a0, |p| data.o_a[p]) + data.c_bias[i];
        let qdd = (data.u_bias[i] - data.u[i].dot(&a.to_vector())) * data.d_inv[i];
        data.ddq[i] = qdd;
        data.o_a[i] = a + data.o_s[i].scale(qdd);
    }
    Ok(&data.ddq)
}
