use nalgebra::DMatrix;

use super::forward_kinematics;
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};

/// Composite rigid-body algorithm: the joint-space mass matrix `M(q)`, full and symmetric.
pub fn crba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    forward_kinematics(model, data, q)?;
    data.ycrb.copy_from_slice(&model.inertias);
    for i in (0..model.nv()).rev() {
        let joint = &model.joints[i];
        // F: the composite body's momentum when joint i moves at unit rate, carried to each ancestor.
        let mut f = data.ycrb[i].mul_motion(&joint.subspace());
        data.m[(i, i)] = joint.subspace().dot(&f);
        let mut j = i;
        while let Some(p) = model.joints[j].parent {
            f = data.li_m_i[j].act_force(&f);
            let mji = model.joints[p].subspace().dot(&f);
            data.m[(p, i)] = mji;
            data.m[(i, p)] = mji;
            j = p;
        }
        if let Some(p) = joint.parent {
            let child = data.ycrb[i].transformed(&data.li_m_i[i]);
            data.ycrb[p] = data.ycrb[p].combined(&child);
        }
    }
    Ok(&data.m)
}
