use nalgebra::{DVector, Vector6};

use super::{check_len, forward_kinematics};
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::{Force, Motion};

/// Articulated-body algorithm: joint accelerations `ddq` with `M ddq + C v + G = tau`
/// (forward dynamics), in O(n), stored in `data.ddq`.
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
    // Pass 1: twists, velocity-product accelerations and bias forces.
    for (i, joint) in model.joints.iter().enumerate() {
        let vj = joint.subspace().scale(v[i]);
        let vi = match joint.parent {
            Some(p) => data.li_m_i[i].act_inv_motion(&data.v[p]) + vj,
            None => vj,
        };
        data.v[i] = vi;
        data.c_bias[i] = vi.cross(&vj);
        let inertia = &model.inertias[i];
        data.ia[i] = inertia.matrix();
        data.pa[i] = vi.cross_force(&inertia.mul_motion(&vi)).to_vector();
    }
    // Pass 2: articulated inertias and bias forces, leaves to root.
    for i in (0..n).rev() {
        let joint = &model.joints[i];
        let s = joint.subspace().to_vector();
        let u = data.ia[i] * s;
        let d = s.dot(&u);
        let d_inv = 1.0 / d;
        let ui = tau[i] - s.dot(&data.pa[i]);
        data.u[i] = u;
        data.d_inv[i] = d_inv;
        data.u_bias[i] = ui;
        if let Some(p) = joint.parent {
            let ia = data.ia[i] - u * u.transpose() * d_inv;
            let pa: Vector6<f64> = data.pa[i] + ia * data.c_bias[i].to_vector() + u * (ui * d_inv);
            let x = &data.li_m_i[i];
            let xf = x.force_matrix();
            let ia_parent = xf * ia * xf.transpose();
            data.ia[p] += ia_parent;
            let fp = x.act_force(&Force::from_vector(&pa)).to_vector();
            data.pa[p] += fp;
        }
    }
    // Pass 3: accelerations, root to leaves (gravity as an upward base acceleration).
    let a0 = Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    for (i, joint) in model.joints.iter().enumerate() {
        let ap = match joint.parent {
            Some(p) => data.li_m_i[i].act_inv_motion(&data.a[p]),
            None => data.li_m_i[i].act_inv_motion(&a0),
        };
        let a = ap + data.c_bias[i];
        let qdd = (data.u_bias[i] - data.u[i].dot(&a.to_vector())) * data.d_inv[i];
        data.ddq[i] = qdd;
        data.a[i] = a + joint.subspace().scale(qdd);
    }
    Ok(&data.ddq)
}
