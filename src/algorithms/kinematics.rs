use super::check_len;
use crate::error::DynamicsError;
use crate::multibody::{Data, Model};
use crate::spatial::{Motion, Se3};

/// Joint placements `li_m_i` and `o_m_i` at configuration `q`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsError> {
    check_len(model, "q", q)?;
    for (i, joint) in model.joints.iter().enumerate() {
        let li = joint.placement_at(q[i]);
        data.o_m_i[i] = match joint.parent {
            Some(p) => data.o_m_i[p].compose(&li),
            None => li,
        };
        data.li_m_i[i] = li;
    }
    Ok(())
}

/// Placements and body twists: `v` (joint frames) and `o_v` (world, at the world origin), and the
/// world joint subspaces `o_s` with their derivatives `o_sdot = o_v x o_s`.
pub fn forward_kinematics_velocity(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<(), DynamicsError> {
    forward_kinematics(model, data, q)?;
    check_len(model, "v", v)?;
    for (i, joint) in model.joints.iter().enumerate() {
        let s = joint.subspace();
        let vi = match joint.parent {
            Some(p) => data.li_m_i[i].act_inv_motion(&data.v[p]) + s.scale(v[i]),
            None => s.scale(v[i]),
        };
        data.v[i] = vi;
        let o_v = data.o_m_i[i].act_motion(&vi);
        let o_s = data.o_m_i[i].act_motion(&s);
        data.o_v[i] = o_v;
        data.o_s[i] = o_s;
        data.o_sdot[i] = o_v.cross(&o_s);
    }
    Ok(())
}

/// World placements of every frame from the joint placements of the last forward kinematics.
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (f, frame) in model.frames.iter().enumerate() {
        data.o_m_f[f] = frame_world(data, frame.parent_joint, &frame.placement);
    }
}

/// World placement of one frame from the joint placements of the last forward kinematics.
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> Result<Se3, DynamicsError> {
    let fr = model
        .frames
        .get(frame)
        .ok_or(DynamicsError::FrameIndex(frame))?;
    Ok(frame_world(data, fr.parent_joint, &fr.placement))
}

#[inline]
fn frame_world(data: &Data, parent: Option<usize>, placement: &Se3) -> Se3 {
    match parent {
        Some(j) => data.o_m_i[j].compose(placement),
        None => *placement,
    }
}

/// The world twist of a frame's carrier body (zero on the base).
#[inline]
pub(crate) fn carrier_twist(data: &Data, parent: Option<usize>) -> Motion {
    parent.map_or(Motion::zero(), |j| data.o_v[j])
}
