use nalgebra::{Matrix6xX, Vector3};

use super::kinematics::{
    carrier_twist, collect_support, forward_kinematics, support_kinematics, support_placements,
};
use crate::error::DynamicsError;
use crate::multibody::{Data, JointKind, Model};
use crate::spatial::Motion;

/// The frame a Jacobian's columns are expressed in (Pinocchio's meanings).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ReferenceFrame {
    /// Axes of the world, origin at the frame: `[d position / dq; d angle / dq]` in world axes.
    #[default]
    LocalWorldAligned,
    /// Axes and origin of the frame itself.
    Local,
    /// Axes and origin of the world (spatial twist at the world origin).
    World,
}

impl std::str::FromStr for ReferenceFrame {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "local_world_aligned" => Ok(Self::LocalWorldAligned),
            "local" => Ok(Self::Local),
            "world" => Ok(Self::World),
            other => Err(format!(
                "unknown reference frame '{other}' (local_world_aligned, local, world)"
            )),
        }
    }
}

/// World joint subspaces `o_s` (the joint Jacobian at the world origin) at `q`.
pub fn compute_joint_jacobians(
    model: &Model,
    data: &mut Data,
    q: &[f64],
) -> Result<(), DynamicsError> {
    forward_kinematics(model, data, q)?;
    for (i, joint) in model.joints.iter().enumerate() {
        data.o_s[i] = joint.world_subspace(&data.o_m_i[i]);
    }
    Ok(())
}

fn frame_check(model: &Model, frame: usize) -> Result<(), DynamicsError> {
    if frame < model.frames.len() {
        Ok(())
    } else {
        Err(DynamicsError::FrameIndex(frame))
    }
}

/// The 6 x nv Jacobian of frame `frame` at `q`, stored in `data.j` (columns of joints that do not
/// move the frame are zero). Only the joints that move the frame are visited: their placements
/// are updated (and, for the `World` and `Local` frames, their world subspaces `o_s`), the
/// other joints' are left as they were.
pub fn frame_jacobian<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    frame: usize,
    rf: ReferenceFrame,
) -> Result<&'d Matrix6xX<f64>, DynamicsError> {
    frame_check(model, frame)?;
    let fr = &model.frames[frame];
    if rf == ReferenceFrame::LocalWorldAligned {
        support_placements(model, data, q, fr.parent_joint)?;
    } else {
        support_kinematics(model, data, q, None, fr.parent_joint)?;
    }
    let o_m_f = super::frame_placement(model, data, frame)?;
    data.o_m_f[frame] = o_m_f;
    data.j.as_mut_slice().fill(0.0);
    for &k in &data.path {
        let col = match rf {
            // The column straight from the joint's axis and origin: one cross product, where
            // the world subspace and its shift to the frame take two.
            ReferenceFrame::LocalWorldAligned => {
                let joint = &model.joints[k];
                let o_m_k = &data.o_m_i[k];
                let axis = joint.world_axis(o_m_k);
                match joint.kind {
                    JointKind::Prismatic => Motion::new(axis, Vector3::zeros()),
                    _ => Motion::new(axis.cross(&(o_m_f.trans - o_m_k.trans)), axis),
                }
            }
            _ => express(&data.o_s[k], &o_m_f, rf),
        };
        data.j.column_mut(k).copy_from(&col.to_vector());
    }
    Ok(&data.j)
}

/// A world-origin twist `m` expressed in `rf` for a frame at `o_m_f`.
#[inline]
fn express(m: &Motion, o_m_f: &crate::spatial::Se3, rf: ReferenceFrame) -> Motion {
    match rf {
        ReferenceFrame::World => *m,
        ReferenceFrame::LocalWorldAligned => {
            Motion::new(m.linear + m.angular.cross(&o_m_f.trans), m.angular)
        }
        ReferenceFrame::Local => o_m_f.act_inv_motion(m),
    }
}

/// The time derivative of the frame Jacobian along `(q, v)`, stored in `data.jdot`; `data.j` holds
/// the Jacobian itself in the same reference frame. As for [`frame_jacobian`], only the joints
/// that move the frame are visited (their placements, `o_s`, `o_v` and `o_sdot` are updated).
pub fn frame_jacobian_time_variation<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    frame: usize,
    rf: ReferenceFrame,
) -> Result<&'d Matrix6xX<f64>, DynamicsError> {
    frame_check(model, frame)?;
    support_kinematics(model, data, q, Some(v), model.frames[frame].parent_joint)?;
    time_variation_columns(model, data, frame, rf)
}

/// [`frame_jacobian_time_variation`] at the placements, world subspaces and their derivatives
/// already in `data` for every joint (as [`crate::algorithms::mass_coriolis_gravity`] leaves
/// them at `(q, v)`): one forward kinematics fewer after the task's dynamics terms.
pub(crate) fn frame_jacobian_time_variation_at_velocities<'d>(
    model: &Model,
    data: &'d mut Data,
    frame: usize,
    rf: ReferenceFrame,
) -> Result<&'d Matrix6xX<f64>, DynamicsError> {
    frame_check(model, frame)?;
    collect_support(model, data, model.frames[frame].parent_joint);
    time_variation_columns(model, data, frame, rf)
}

/// The Jacobian and its derivative from the support's placements, `o_s`, `o_sdot` and `o_v`
/// (the support in `data.path`).
fn time_variation_columns<'d>(
    model: &Model,
    data: &'d mut Data,
    frame: usize,
    rf: ReferenceFrame,
) -> Result<&'d Matrix6xX<f64>, DynamicsError> {
    let fr = &model.frames[frame];
    let o_m_f = super::frame_placement(model, data, frame)?;
    data.o_m_f[frame] = o_m_f;
    let p = o_m_f.trans;
    // Frame twist at the world origin, and the velocity of its origin point.
    let vf = carrier_twist(data, fr.parent_joint);
    let pdot = vf.linear + vf.angular.cross(&p);
    data.j.as_mut_slice().fill(0.0);
    data.jdot.as_mut_slice().fill(0.0);
    for &k in &data.path {
        let s = data.o_s[k];
        let sd = data.o_sdot[k];
        let (col, dcol) = match rf {
            ReferenceFrame::World => (s, sd),
            ReferenceFrame::LocalWorldAligned => (
                Motion::new(s.linear + s.angular.cross(&p), s.angular),
                Motion::new(
                    sd.linear + sd.angular.cross(&p) + s.angular.cross(&pdot),
                    sd.angular,
                ),
            ),
            ReferenceFrame::Local => {
                // J_local = R^T J_lwa  =>  dJ_local = R^T (dJ_lwa - [w]x J_lwa), per 3-block.
                let lwa = Motion::new(s.linear + s.angular.cross(&p), s.angular);
                let dlwa = Motion::new(
                    sd.linear + sd.angular.cross(&p) + s.angular.cross(&pdot),
                    sd.angular,
                );
                let w = vf.angular;
                let rt = o_m_f.rot.transpose();
                (
                    Motion::new(rt * lwa.linear, rt * lwa.angular),
                    Motion::new(
                        rt * (dlwa.linear - w.cross(&lwa.linear)),
                        rt * (dlwa.angular - w.cross(&lwa.angular)),
                    ),
                )
            }
        };
        data.j.column_mut(k).copy_from(&col.to_vector());
        data.jdot.column_mut(k).copy_from(&dcol.to_vector());
    }
    Ok(&data.jdot)
}
