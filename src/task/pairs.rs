//! Which two joints can drive a link in a plane: the axis conditions of [`super::PlanarTask::new`]
//! on their own, cheap enough to test every pair of a long chain before building any task.

use nalgebra::Vector3;

use crate::algorithms::collect_support;
use crate::algorithms::forward_kinematics;
use crate::multibody::{Data, JointKind, Model};

/// Angle between two lines (directions up to sign), in [0, pi/2].
pub(super) fn line_angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let c = a.cross(b).norm();
    let d = a.dot(b).abs();
    c.atan2(d)
}

/// Why two joints' axes span no plane of motion (angles in rad).
pub(super) enum AxesFault {
    /// Two rotational axes that are not parallel.
    NotParallel(f64),
    /// A prismatic axis (`joint`: 0 or 1) out of the rotational one's plane.
    PrismaticOutOfPlane { joint: usize, angle: f64 },
    /// Two prismatic axes along one line.
    PrismaticParallel(f64),
}

/// The normal of the plane two joints move a point in, from their world axes (`rotational`:
/// revolute or continuous, else prismatic), and whether it is a rotational axis; or why there
/// is none, within `tol` rad. The test depends only on the two axes' directions, which the
/// active joints' own values do not change (the second axis turns about the first, or is
/// carried along it), so any configuration of the two gives the same answer.
pub(super) fn axes_plane(
    axes: [Vector3<f64>; 2],
    rotational: [bool; 2],
    tol: f64,
) -> Result<(Vector3<f64>, bool), AxesFault> {
    let [a0, a1] = axes;
    match rotational {
        [true, true] => {
            let angle = line_angle(&a0, &a1);
            if !(angle <= tol) {
                return Err(AxesFault::NotParallel(angle));
            }
            Ok((a0, true))
        }
        [r0, _] if rotational[0] != rotational[1] => {
            let (n, p, joint) = if r0 { (a0, a1, 1) } else { (a1, a0, 0) };
            let angle = std::f64::consts::FRAC_PI_2 - line_angle(&n, &p);
            if !(angle <= tol) {
                return Err(AxesFault::PrismaticOutOfPlane { joint, angle });
            }
            Ok((n, true))
        }
        _ => {
            let angle = line_angle(&a0, &a1);
            if !(angle > tol) {
                return Err(AxesFault::PrismaticParallel(angle));
            }
            Ok((a0.cross(&a1).normalize(), false))
        }
    }
}

/// The joint pairs `[a, b]` (indices, `a` the ancestor) that pass the axis conditions of
/// [`super::PlanarTask::new`] for the link of frame `end_frame`, every other joint at 0: `a`
/// is on `b`'s path to the base, `b` on the frame's, and their axes span a plane within `tol`
/// rad ([`super::PlanarTolerances::angle`]). A necessary condition only: the task also checks
/// the motion over the joints' ranges and the Jacobian's rank. One forward kinematics, then
/// a few dozen operations per pair.
pub fn planar_pair_candidates(model: &Model, end_frame: usize, tol: f64) -> Vec<[usize; 2]> {
    planar_pair_candidates_at(model, end_frame, tol, &vec![0.0; model.nv()])
}

/// [`planar_pair_candidates`] with the joints at `q` (one angle per joint of the model)
/// instead of 0: the axes are compared where the arm actually is, e.g. with every joint
/// within its limits ([`super::valid_lock_angle`]).
pub fn planar_pair_candidates_at(
    model: &Model,
    end_frame: usize,
    tol: f64,
    q: &[f64],
) -> Vec<[usize; 2]> {
    let mut data = Data::new(model);
    if q.len() != model.nv() || forward_kinematics(model, &mut data, q).is_err() {
        return Vec::new();
    }
    // The frame's support, base first: a pair must lie on it, in this order.
    collect_support(
        model,
        &mut data,
        model.frames.get(end_frame).and_then(|f| f.parent_joint),
    );
    let support = std::mem::take(&mut data.path);
    let world_axis = |i: usize| model.joints[i].world_axis(&data.o_m_i[i]);
    let rotational = |i: usize| model.joints[i].kind != JointKind::Prismatic;
    let mut pairs = Vec::new();
    for (n, &a) in support.iter().enumerate() {
        for &b in &support[n + 1..] {
            let axes = [world_axis(a), world_axis(b)];
            if axes_plane(axes, [rotational(a), rotational(b)], tol).is_ok() {
                pairs.push([a, b]);
            }
        }
    }
    pairs
}
