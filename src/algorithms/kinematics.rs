use super::check_len;
use crate::error::DynamicsError;
use crate::multibody::{Data, Joint, Model};
use crate::spatial::{Motion, Se3};

/// Joint placements `li_m_i` and `o_m_i` at configuration `q`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DynamicsError> {
    check_len(model, "q", q)?;
    let n = model.nv();
    // Sliced to n once: indexing by the joint below needs no check of its own.
    let joints = &model.joints[..n];
    let (li_m_i, o_m_i) = (&mut data.li_m_i[..n], &mut data.o_m_i[..n]);
    for i in 0..n {
        let (li, o) = placement_of(&joints[i], q[i], o_m_i);
        o_m_i[i] = o;
        li_m_i[i] = li;
    }
    Ok(())
}

/// The placements of joint `i`, its parent's being up to date.
// Always inlined: out of line, every caller's loop paid a call with four saved registers and
// the placements' round trip through the stack per joint.
#[inline(always)]
pub(crate) fn placement_step(model: &Model, data: &mut Data, q: &[f64], i: usize) {
    let (li, o) = placement_of(&model.joints[i], q[i], &data.o_m_i);
    data.o_m_i[i] = o;
    data.li_m_i[i] = li;
}

/// The placements `(li_m_i, o_m_i)` of `joint` at coordinate `q`, its parent's world placement
/// being in `o_m_i`.
#[inline(always)]
pub(crate) fn placement_of(joint: &Joint, q: f64, o_m_i: &[Se3]) -> (Se3, Se3) {
    let li = joint.placement_at(q);
    let o = match joint.parent {
        Some(p) => o_m_i[p].compose(&li),
        None => li,
    };
    (li, o)
}

/// World twists, subspaces and subspace derivatives of joint `i` (`o_v`, `o_s`, `o_sdot`), its
/// placement and its parent's twist being up to date: `o_v_i = o_v_parent + o_s_i v_i` and
/// `o_sdot_i = o_v_i x o_s_i` (the subspace moves with its body).
// Always inlined: once the joint axis was cached, the compiler called it out of line from the
// Jacobians' support kinematics (jacobian_dot on Panda: 4588 -> 4815 instructions).
#[inline(always)]
fn world_velocity_step(model: &Model, data: &mut Data, v: &[f64], i: usize) {
    let joint = &model.joints[i];
    let o_s = joint.world_subspace(&data.o_m_i[i]);
    let vj = o_s.scale(v[i]);
    let o_v = match joint.parent {
        Some(p) => data.o_v[p] + vj,
        None => vj,
    };
    data.o_s[i] = o_s;
    data.o_v[i] = o_v;
    data.o_sdot[i] = o_v.cross(&o_s);
}

/// Placements and body twists: `v` (joint frames) and `o_v` (world, at the world origin), and the
/// world joint subspaces `o_s` with their derivatives `o_sdot = o_v x o_s`.
pub fn forward_kinematics_velocity(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<(), DynamicsError> {
    world_velocities(model, data, q, v)?;
    for i in 0..model.nv() {
        data.v[i] = data.o_m_i[i].act_inv_motion(&data.o_v[i]);
    }
    Ok(())
}

/// [`forward_kinematics_velocity`] without the joint-frame twists `v`.
pub(crate) fn world_velocities(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<(), DynamicsError> {
    check_len(model, "v", v)?;
    forward_kinematics(model, data, q)?;
    for i in 0..model.nv() {
        world_velocity_step(model, data, v, i);
    }
    Ok(())
}

/// Fills `data.path` with the joints that move `joint`'s body (it included), base first.
pub(crate) fn collect_support(model: &Model, data: &mut Data, joint: Option<usize>) {
    data.path.clear();
    let mut j = joint;
    while let Some(k) = j {
        data.path.push(k);
        j = model.joints[k].parent;
    }
    data.path.reverse();
}

/// Placements (and, given `v`, world twists, subspaces and their derivatives; without `v`, the
/// world subspaces only) of the joints that move `joint`'s body, and of no other joint; the
/// support is left in `data.path`.
// Always inlined: each caller passes `v` as a constant, so the per-joint branch on it folds away.
#[inline(always)]
pub(crate) fn support_kinematics(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: Option<&[f64]>,
    joint: Option<usize>,
) -> Result<(), DynamicsError> {
    check_len(model, "q", q)?;
    if let Some(v) = v {
        check_len(model, "v", v)?;
    }
    collect_support(model, data, joint);
    // The path vector is moved out and back, so no allocation happens.
    let path = std::mem::take(&mut data.path);
    for &i in &path {
        placement_step(model, data, q, i);
        match v {
            Some(v) => world_velocity_step(model, data, v, i),
            None => data.o_s[i] = model.joints[i].world_subspace(&data.o_m_i[i]),
        }
    }
    data.path = path;
    Ok(())
}

/// Placements of the joints that move `joint`'s body, and of no other joint; the support is
/// left in `data.path`.
#[inline(always)]
pub(crate) fn support_placements(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    joint: Option<usize>,
) -> Result<(), DynamicsError> {
    check_len(model, "q", q)?;
    collect_support(model, data, joint);
    let path = std::mem::take(&mut data.path);
    for &i in &path {
        placement_step(model, data, q, i);
    }
    data.path = path;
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
