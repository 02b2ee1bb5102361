use nalgebra::DVector;

use super::{check_len, forward_kinematics};
use crate::error::DynamicsError;
use crate::multibody::{Data, JointKind, Model};
use crate::spatial::{Force, Motion};

/// Recursive Newton-Euler: `tau = M(q) a + C(q, v) v + G(q)` (inverse dynamics).
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_len(model, "v", v)?;
    check_len(model, "a", a)?;
    forward_kinematics(model, data, q)?;
    rnea_passes(model, data, Some(v), Some(a));
    Ok(&data.tau)
}

/// Nonlinear effects `C(q, v) v + G(q)`, stored in `data.nle`.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_len(model, "v", v)?;
    forward_kinematics(model, data, q)?;
    rnea_passes(model, data, Some(v), None);
    data.nle.copy_from(&data.tau);
    Ok(&data.nle)
}

/// Generalized gravity `G(q)`, stored in `data.g`.
///
/// Gravity's wrench on the subtree of joint `i` at the world origin depends only on the subtree's
/// mass `m_i` and first moment `h_i = sum m_k c_k` (world frame, plain sums): with the base
/// acceleration `a_g = -g`, `G_i = S_i . (m_i a_g, h_i x a_g)`.
pub fn generalized_gravity<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    forward_kinematics(model, data, q)?;
    gravity_at_placements(model, data);
    Ok(&data.g)
}

/// [`generalized_gravity`] at the world placements `data.o_m_i` already in `data`.
fn gravity_at_placements(model: &Model, data: &mut Data) {
    for (i, inertia) in model.inertias.iter().enumerate() {
        data.subtree_mass[i] = inertia.mass;
        data.subtree_moment[i] = data.o_m_i[i].act_point(&inertia.com) * inertia.mass;
    }
    let a_g = -model.gravity;
    for i in (0..model.nv()).rev() {
        let joint = &model.joints[i];
        let s = joint.world_subspace(&data.o_m_i[i]);
        let f = Force::holding_up(data.subtree_mass[i], &data.subtree_moment[i], &a_g);
        data.g[i] = s.dot(&f);
        if let Some(p) = joint.parent {
            data.subtree_mass[p] += data.subtree_mass[i];
            let h = data.subtree_moment[i];
            data.subtree_moment[p] += h;
        }
    }
}

/// The two RNEA passes over the placements already in `data`; `None` stands for zero.
/// Gravity enters as an upward acceleration of the base.
pub(crate) fn rnea_passes(model: &Model, data: &mut Data, v: Option<&[f64]>, a: Option<&[f64]>) {
    let a0 = Motion::new(-model.gravity, nalgebra::Vector3::zeros());
    for (i, joint) in model.joints.iter().enumerate() {
        let (vp, ap) = match joint.parent {
            Some(p) => (
                data.li_m_i[i].act_inv_motion(&data.v[p]),
                data.li_m_i[i].act_inv_motion(&data.a[p]),
            ),
            None => (Motion::zero(), data.li_m_i[i].act_inv_motion(&a0)),
        };
        let qd = v.map_or(0.0, |v| v[i]);
        let qdd = a.map_or(0.0, |a| a[i]);
        let axis = joint.axis().into_inner();
        // v_i = v_p + S qd, a_i = a_p + v_i x S qd + S qdd, with S's zero half left out.
        let (vi, ai) = match joint.kind {
            JointKind::Prismatic => {
                let (vj, aj) = (axis * qd, axis * qdd);
                let vi = Motion::new(vp.linear + vj, vp.angular);
                let bias = vi.angular.cross(&vj);
                (vi, Motion::new(ap.linear + bias + aj, ap.angular))
            }
            _ => {
                let (wj, wdj) = (axis * qd, axis * qdd);
                let vi = Motion::new(vp.linear, vp.angular + wj);
                let bias = Motion::new(vi.linear.cross(&wj), vi.angular.cross(&wj));
                (
                    vi,
                    Motion::new(ap.linear + bias.linear, ap.angular + bias.angular + wdj),
                )
            }
        };
        let inertia = &model.inertias[i];
        data.f[i] = inertia.mul_motion(&ai) + vi.cross_force(&inertia.mul_motion(&vi));
        data.v[i] = vi;
        data.a[i] = ai;
    }
    for i in (0..model.nv()).rev() {
        let joint = &model.joints[i];
        let f = &data.f[i];
        // S . f, S being a unit twist with one zero half.
        data.tau[i] = match joint.kind {
            JointKind::Prismatic => joint.axis().dot(&f.linear),
            _ => joint.axis().dot(&f.angular),
        };
        if let Some(p) = joint.parent {
            let fp = data.li_m_i[i].act_force(&data.f[i]);
            data.f[p] += fp;
        }
    }
}
