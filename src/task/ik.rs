//! Inverse kinematics of a [`PlanarTask`] with the `k` crate.
//!
//! The reduced model's two joints and the end link become a `k::SerialChain` (same placements,
//! axes and limits). k's Jacobian solver matches two world coordinates of the end link: the two
//! world axes farthest from the plane normal, which pin a point of the plane. A few Newton steps
//! on our own kinematics then bring the residual to rounding level.

use k::nalgebra as kna;
use k::InverseKinematicsSolver;
use nalgebra::{Matrix2, Vector2};

use super::planar::PlanarTask;
use super::TaskError;
use crate::multibody::{JointKind, Model};
use crate::spatial::Se3;

fn isometry(x: &Se3) -> kna::Isometry3<f64> {
    let rot = kna::Rotation3::from_matrix_unchecked(x.rot);
    kna::Isometry3::from_parts(
        kna::Translation3::from(x.trans),
        kna::UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// The reduced model's chain root -> joint 0 -> joint 1 -> end link as a k serial chain.
pub(crate) fn k_chain(model: &Model, end_frame: usize) -> k::SerialChain<f64> {
    // k links a child to its parent weakly: every node must stay alive until the chain holds it.
    let mut nodes: Vec<k::Node<f64>> = Vec::new();
    for joint in &model.joints[..2] {
        let axis = joint.axis;
        let joint_type = match joint.kind {
            JointKind::Prismatic => k::JointType::Linear { axis },
            _ => k::JointType::Rotational { axis },
        };
        let (lo, hi) = (joint.limits.lower, joint.limits.upper);
        let limits = (lo.is_finite() && hi.is_finite()).then(|| k::joint::Range::new(lo, hi));
        let node = k::NodeBuilder::new()
            .name(&joint.name)
            .joint_type(joint_type)
            .origin(isometry(&joint.placement))
            .limits(limits)
            .into_node();
        if let Some(p) = nodes.last() {
            node.set_parent(p);
        }
        nodes.push(node);
    }
    let frame = &model.frames[end_frame];
    let end = k::NodeBuilder::new()
        .name(&frame.name)
        .joint_type(k::JointType::Fixed)
        .origin(isometry(&frame.placement))
        .into_node();
    if let Some(p) = nodes.last() {
        end.set_parent(p);
    }
    let chain = k::SerialChain::from_end(&end);
    drop(nodes);
    chain
}

impl PlanarTask {
    /// Joint angles that put the end link at in-plane coordinates `target_y`, starting from
    /// `seed`.
    ///
    /// k's Jacobian IK solver (full Newton steps, within the joint limits) solves on the chain
    /// of the two active joints; then Newton steps on this task's own kinematics polish the
    /// result (if k does not converge, they start from the seed). The result reproduces the
    /// target to 1e-9 m or the call fails with [`TaskError::IkFailed`] (unreachable target,
    /// singular path, or a solution outside the limits).
    pub fn inverse_kinematics(
        &self,
        target_y: &Vector2<f64>,
        seed: &Vector2<f64>,
    ) -> Result<Vector2<f64>, TaskError> {
        if !target_y.iter().all(|x| x.is_finite()) {
            return Err(TaskError::NonFinite("target"));
        }
        if !seed.iter().all(|x| x.is_finite()) {
            return Err(TaskError::NonFinite("seed"));
        }
        let world = self.lift(target_y);
        let chain = &self.chain;
        chain.set_joint_positions_clamped(&[seed[0], seed[1]]);
        let solver = k::JacobianIkSolver::new(1e-12, f64::INFINITY, 1.0, 100);
        let mut constraints = k::Constraints {
            position_x: false,
            position_y: false,
            position_z: false,
            rotation_x: false,
            rotation_y: false,
            rotation_z: false,
            ignored_joint_names: Vec::new(),
        };
        for &a in &self.ik_axes {
            match a {
                0 => constraints.position_x = true,
                1 => constraints.position_y = true,
                _ => constraints.position_z = true,
            }
        }
        let pose = kna::Isometry3::translation(world[0], world[1], world[2]);
        let mut q = match solver.solve_with_constraints(chain, &pose, &constraints) {
            Ok(()) => {
                let p = chain.joint_positions();
                Vector2::new(p[0], p[1])
            }
            Err(_) => *seed,
        };
        let mut ws = self.workspace();
        let mut residual = f64::INFINITY;
        for _ in 0..50 {
            self.kinematics(&mut ws, &q, &Vector2::zeros())?;
            let err = target_y - ws.state.y;
            residual = err.norm();
            if residual <= 1e-12 {
                break;
            }
            let j: Matrix2<f64> = ws.state.j;
            let step = match j.try_inverse() {
                Some(inv) if ws.state.sigma_min > 1e-12 => inv * err,
                _ => {
                    return Err(TaskError::IkFailed {
                        target: [target_y[0], target_y[1]],
                        residual,
                        reason: format!("singular Jacobian at q = [{}, {}]", q[0], q[1]),
                    })
                }
            };
            // Damp long steps so a far seed does not jump across the workspace.
            let s = step.norm();
            q += if s > 0.5 { step * (0.5 / s) } else { step };
        }
        if !(residual <= 1e-9) {
            return Err(TaskError::IkFailed {
                target: [target_y[0], target_y[1]],
                residual,
                reason: "no convergence (target out of reach?)".into(),
            });
        }
        for (i, joint) in self.model.joints[..2].iter().enumerate() {
            let (lo, hi) = (joint.limits.lower, joint.limits.upper);
            if q[i] < lo - 1e-9 || q[i] > hi + 1e-9 {
                return Err(TaskError::IkFailed {
                    target: [target_y[0], target_y[1]],
                    residual,
                    reason: format!(
                        "the solution {} = {} is outside its limits {lo}..{hi}",
                        joint.name, q[i]
                    ),
                });
            }
        }
        Ok(q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::PlanarTaskSpec;

    #[test]
    fn k_chain_reproduces_the_reduced_kinematics_and_k_solves_alone() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf");
        let model = Model::from_urdf_file(path).unwrap();
        let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
        let task = PlanarTask::new(&model, &spec).unwrap();
        assert_eq!(task.chain.dof(), 2);
        let mut ws = task.workspace();
        let q = Vector2::new(-0.9, 1.3);
        task.chain.set_joint_positions(&[q[0], q[1]]).unwrap();
        let pk = task.chain.end_transform().translation.vector;
        let y = task.position(&mut ws, &q).unwrap();
        assert!((task.project(&pk) - y).norm() < 1e-14);
        // k's solver by itself reaches a target 0.1 rad away.
        let target = task.lift(&task.position(&mut ws, &Vector2::new(-1.0, 1.4)).unwrap());
        let solver = k::JacobianIkSolver::new(1e-12, f64::INFINITY, 1.0, 100);
        let constraints = k::Constraints {
            position_y: false,
            rotation_x: false,
            rotation_y: false,
            rotation_z: false,
            ..Default::default()
        };
        assert_eq!(task.ik_axes, [0, 2]);
        let pose = kna::Isometry3::translation(target[0], target[1], target[2]);
        solver
            .solve_with_constraints(&task.chain, &pose, &constraints)
            .unwrap();
        let p = task.chain.end_transform().translation.vector;
        assert!((p - target).norm() < 1e-11);
    }
}
