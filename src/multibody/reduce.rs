//! Locking joints: the reduced model of Pinocchio's `buildReducedModel`.

use super::model::{BodyPart, Frame, Joint, Model};
use crate::error::DynamicsError;
use crate::spatial::{Inertia, Se3};

impl Model {
    /// The model with each joint of `locked` (index, angle) frozen at its angle and made fixed.
    ///
    /// A locked joint's body (with every [`BodyPart`] merged into it) is moved into its nearest
    /// moving ancestor's body, placed by the locked joint's `placement_at(angle)` composed along
    /// the way; bodies with no moving ancestor become part of the base (`base_mass`). The moving
    /// children of a locked joint get the composed placement, frames carried by it are
    /// re-attached, and the remaining joints keep their relative order, so `parent < child`
    /// still holds. Joint limits, names and axes are unchanged.
    ///
    /// With `q_full` the full configuration with the locked joints at their angles and `q` its
    /// restriction to the moving joints, every algorithm on the reduced model at `(q, v, a)`
    /// equals the full model's at `(q_full, v_full, a_full)` with zero locked velocities and
    /// accelerations, restricted to the moving joints (tested against M, C, G, RNEA, frame
    /// placements and Jacobians).
    pub fn locked(&self, locked: &[(usize, f64)]) -> Result<Model, DynamicsError> {
        let n = self.nv();
        let mut angle: Vec<Option<f64>> = vec![None; n];
        for &(j, q) in locked {
            if j >= n {
                return Err(DynamicsError::JointIndex(j));
            }
            if !q.is_finite() {
                return Err(DynamicsError::NonFinite("locked joint angle"));
            }
            if angle[j].replace(q).is_some() {
                return Err(DynamicsError::DuplicateJoint(self.joints[j].name.clone()));
            }
        }
        // anchor[j]: the reduced joint carrying joint j's frame, and the frame's placement there.
        let mut anchor: Vec<(Option<usize>, Se3)> = Vec::with_capacity(n);
        let mut joints: Vec<Joint> = Vec::new();
        for (j, joint) in self.joints.iter().enumerate() {
            let (carrier, x) = match joint.parent {
                Some(p) => anchor[p],
                None => (None, Se3::identity()),
            };
            match angle[j] {
                Some(q) => anchor.push((carrier, x.compose(&joint.placement_at(q)))),
                None => {
                    let mut moved = joint.clone();
                    moved.parent = carrier;
                    moved.placement = x.compose(&joint.placement);
                    anchor.push((Some(joints.len()), Se3::identity()));
                    joints.push(moved);
                }
            }
        }
        let m = joints.len();
        let mut inertias = vec![Inertia::zero(); m];
        let mut body_parts: Vec<Vec<BodyPart>> = vec![Vec::new(); m];
        let mut base_mass = self.base_mass;
        for (j, (inertia, parts)) in self.inertias.iter().zip(&self.body_parts).enumerate() {
            let (carrier, x) = anchor[j];
            match carrier {
                Some(c) => {
                    inertias[c] = inertias[c].combined(&inertia.transformed(&x));
                    body_parts[c].extend(parts.iter().map(|p| BodyPart {
                        link: p.link.clone(),
                        inertia: p.inertia.transformed(&x),
                    }));
                }
                None => base_mass += inertia.mass,
            }
        }
        let frames = self
            .frames
            .iter()
            .map(|f| match f.parent_joint {
                Some(j) => Frame {
                    name: f.name.clone(),
                    parent_joint: anchor[j].0,
                    placement: anchor[j].1.compose(&f.placement),
                },
                None => f.clone(),
            })
            .collect();
        Ok(Model {
            name: self.name.clone(),
            joints,
            inertias,
            body_parts,
            frames,
            gravity: self.gravity,
            root_link: self.root_link.clone(),
            warnings: self.warnings.clone(),
            base_mass,
        })
    }
}
