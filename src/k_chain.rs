//! Conversions to the [`k`] kinematics crate (cargo feature `k`): a [`Model`] as a `k::Chain`,
//! a [`PlanarTask`] as the `k::SerialChain` of its two active joints.
//!
//! k 0.32 is built on nalgebra 0.30 (re-exported here as `k::nalgebra`), not on the nalgebra of
//! this crate's API, so enabling the feature adds that second nalgebra to the build; poses and
//! vectors cross between the two through slices (`from_column_slice(x.as_slice())`).

pub use k;
use k::nalgebra as kna;

use crate::multibody::{Frame, Joint, JointKind, Model};
use crate::spatial::Se3;
use crate::task::PlanarTask;

fn isometry(x: &Se3) -> kna::Isometry3<f64> {
    let rot =
        kna::Rotation3::from_matrix_unchecked(kna::Matrix3::from_column_slice(x.rot.as_slice()));
    kna::Isometry3::from_parts(
        kna::Translation3::new(x.trans.x, x.trans.y, x.trans.z),
        kna::UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// A moving joint as a k node: same name, axis, placement in its parent and limits (none where
/// either is infinite, as for a continuous joint).
fn joint_node(joint: &Joint) -> k::Node<f64> {
    let axis = kna::Unit::new_normalize(kna::Vector3::from_column_slice(joint.axis().as_slice()));
    let joint_type = match joint.kind {
        JointKind::Prismatic => k::JointType::Linear { axis },
        _ => k::JointType::Rotational { axis },
    };
    let (lo, hi) = (joint.limits.lower, joint.limits.upper);
    let limits = (lo.is_finite() && hi.is_finite()).then(|| k::joint::Range::new(lo, hi));
    k::NodeBuilder::new()
        .name(&joint.name)
        .joint_type(joint_type)
        .origin(isometry(&joint.placement))
        .limits(limits)
        .into_node()
}

/// A frame as a fixed k node named after its link, carrying a k link of that name.
fn frame_node(frame: &Frame) -> k::Node<f64> {
    let node = k::NodeBuilder::new()
        .name(&frame.name)
        .joint_type(k::JointType::Fixed)
        .origin(isometry(&frame.placement))
        .into_node();
    node.set_link(Some(
        k::link::LinkBuilder::new().name(&frame.name).finalize(),
    ));
    node
}

impl Model {
    /// The model as a `k::Chain`: a fixed root node, a node per moving joint (same name, axis,
    /// placement and limits) and a fixed node per frame, named after its link (found by
    /// `Chain::find_link`). k orders the joints its own way: set positions by joint name.
    pub fn to_k_chain(&self) -> k::Chain<f64> {
        let root = k::NodeBuilder::new().name("root").into_node();
        let joints: Vec<k::Node<f64>> = self.joints.iter().map(joint_node).collect();
        for (joint, node) in self.joints.iter().zip(&joints) {
            node.set_parent(joint.parent.map_or(&root, |p| &joints[p]));
        }
        for frame in &self.frames {
            frame_node(frame).set_parent(frame.parent_joint.map_or(&root, |p| &joints[p]));
        }
        k::Chain::from_root(root)
    }
}

impl PlanarTask {
    /// The task's reduced chain as a `k::SerialChain`: its two active joints (root first, the
    /// locked joints folded into their placements) and the end link. Its joint positions are
    /// this task's `q`; the end link's world origin projects to `y` (see [`PlanarTask::project`]).
    pub fn to_k_chain(&self) -> k::SerialChain<f64> {
        let model = &self.model;
        let first = joint_node(&model.joints[0]);
        let second = joint_node(&model.joints[1]);
        second.set_parent(&first);
        let end = frame_node(&model.frames[self.end_frame]);
        end.set_parent(&second);
        k::SerialChain::from_end(&end)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Vector2, Vector3};

    use crate::task::PlanarTaskSpec;
    use crate::Model;

    fn robot(name: &str) -> String {
        format!("{}/robots/{name}.urdf", env!("CARGO_MANIFEST_DIR"))
    }

    #[test]
    fn a_model_chain_places_every_link_as_k_does_from_the_urdf() {
        for name in ["ur5", "panda", "zebra_zero", "mixed_joints"] {
            let model = Model::from_urdf_file(robot(name)).unwrap();
            let ours = model.to_k_chain();
            let theirs = k::Chain::<f64>::from_urdf_file(robot(name)).unwrap();
            assert_eq!(ours.dof(), model.nv());
            for (j, joint) in model.joints.iter().enumerate() {
                let q = 0.3 + 0.1 * j as f64;
                ours.find(&joint.name)
                    .unwrap()
                    .set_joint_position_clamped(q);
                theirs
                    .find(&joint.name)
                    .unwrap()
                    .set_joint_position_clamped(q);
            }
            ours.update_transforms();
            theirs.update_transforms();
            for frame in &model.frames {
                let a = ours
                    .find_link(&frame.name)
                    .unwrap()
                    .world_transform()
                    .unwrap();
                let b = theirs
                    .find_link(&frame.name)
                    .unwrap()
                    .world_transform()
                    .unwrap();
                let d = (a.translation.vector - b.translation.vector).amax();
                let r = (a.rotation.to_rotation_matrix().matrix()
                    - b.rotation.to_rotation_matrix().matrix())
                .amax();
                assert!(d < 1e-12 && r < 1e-12, "{name} {}: {d:e} {r:e}", frame.name);
            }
        }
    }

    #[test]
    fn a_task_chain_reproduces_the_task_position() {
        let model = Model::from_urdf_file(robot("ur5")).unwrap();
        let spec = PlanarTaskSpec::new("tool0", ["shoulder_lift_joint", "elbow_joint"]);
        let task = crate::task::PlanarTask::new(&model, &spec).unwrap();
        let chain = task.to_k_chain();
        assert_eq!(chain.dof(), 2);
        let mut ws = task.workspace();
        let q = Vector2::new(-0.9, 1.3);
        chain.set_joint_positions(&[q[0], q[1]]).unwrap();
        let p = chain.end_transform().translation.vector;
        let y = task.position(&mut ws, &q).unwrap();
        let yk = task.project(&Vector3::from_column_slice(p.as_slice()));
        assert!((yk - y).norm() < 1e-14);
    }
}
