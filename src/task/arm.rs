//! [`PlanarArm`]: what drawing an arm in its task plane reads of a planar task, of two joints
//! ([`PlanarTask`]) or of k ([`RedundantTask`]).

use nalgebra::{Vector2, Vector3};

use super::{PlanarTask, RedundantTask};
use crate::Model;

/// A planar task as a drawing sees it: the reduced model whose configuration is the active
/// joints' angles (root first; every URDF link kept as a frame), their names, the end link and
/// the projection onto the task plane.
pub trait PlanarArm {
    /// The reduced model (its `q` is the active joints').
    fn arm_model(&self) -> &Model;
    /// The active joints, in the order of `q`.
    fn arm_joints(&self) -> &[String];
    /// The link whose origin is the controlled point.
    fn arm_end_link(&self) -> &str;
    /// In-plane coordinates of a world point.
    fn arm_project(&self, p: &Vector3<f64>) -> Vector2<f64>;
    /// The URDF's robot name.
    fn arm_name(&self) -> &str;
}

impl PlanarArm for PlanarTask {
    fn arm_model(&self) -> &Model {
        self.model()
    }
    fn arm_joints(&self) -> &[String] {
        self.active_joints()
    }
    fn arm_end_link(&self) -> &str {
        self.end_link()
    }
    fn arm_project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        self.project(p)
    }
    fn arm_name(&self) -> &str {
        self.robot_name()
    }
}

impl PlanarArm for RedundantTask {
    fn arm_model(&self) -> &Model {
        self.model()
    }
    fn arm_joints(&self) -> &[String] {
        self.active_joints()
    }
    fn arm_end_link(&self) -> &str {
        self.end_link()
    }
    fn arm_project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        self.project(p)
    }
    fn arm_name(&self) -> &str {
        &self.model().name
    }
}
