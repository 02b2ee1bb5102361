//! The arm of an animation: the URDF's link tree as bones between link frames, posed by forward
//! kinematics of the planar task's model and projected onto its task plane.

use nalgebra::Vector2;

use crate::algorithms::{forward_kinematics, frame_placement};
use crate::task::PlanarArm;
use crate::Data;

/// What a URDF joint is in the drawing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointRole {
    /// An active joint of the task: entry `i` of `q`.
    Active(usize),
    /// A moving joint held at its locked angle.
    Locked,
    /// A fixed joint (drawn as a link only).
    Fixed,
}

/// One URDF joint: the frames (indices in the task model's frames) of its parent and child
/// links.
#[derive(Clone, Debug, PartialEq)]
pub struct Bone {
    /// The URDF joint's name.
    pub joint: String,
    /// Frame of the parent link.
    pub parent: usize,
    /// Frame of the child link (its origin is the joint's).
    pub child: usize,
    /// Active, locked or fixed.
    pub role: JointRole,
    /// A fixed joint between links fixed to the root (where the arm is mounted; not drawn).
    pub mount: bool,
}

/// The link tree of a URDF, over the frames of a planar task's model (which keeps every link
/// as a frame, with its index).
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// One per URDF joint, in file order.
    pub bones: Vec<Bone>,
    /// The root link's frame.
    pub root: usize,
    /// The frames where moving or locked joints meet the links fixed to the root (drawn as the
    /// base).
    pub base: Vec<usize>,
    /// The task's end link's frame (the controlled point).
    pub end: usize,
}

impl Skeleton {
    /// The skeleton of `robot` (the URDF the task's model was built from). Fails naming a link
    /// the task's model does not have (a URDF that is not the task's).
    pub fn from_urdf(robot: &urdf_rs::Robot, task: &dyn PlanarArm) -> Result<Skeleton, String> {
        let model = task.arm_model();
        let frame = |link: &str| {
            model
                .frame_id(link)
                .ok_or_else(|| format!("link '{link}' is not in the model of the task"))
        };
        let mut bones = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            let role = match task.arm_joints().iter().position(|a| *a == j.name) {
                Some(i) => JointRole::Active(i),
                None if matches!(j.joint_type, urdf_rs::JointType::Fixed) => JointRole::Fixed,
                None => JointRole::Locked,
            };
            bones.push(Bone {
                joint: j.name.clone(),
                parent: frame(&j.parent.link)?,
                child: frame(&j.child.link)?,
                role,
                mount: false,
            });
        }
        let root = frame(&model.root_link)?;
        // The links fixed to the root: reached from it through fixed joints only.
        let mut fixed = vec![root];
        let mut grew = true;
        while grew {
            grew = false;
            for b in &mut bones {
                if b.role == JointRole::Fixed && !b.mount && fixed.contains(&b.parent) {
                    b.mount = true;
                    fixed.push(b.child);
                    grew = true;
                }
            }
        }
        let mut base: Vec<usize> = bones
            .iter()
            .filter(|b| b.role != JointRole::Fixed && fixed.contains(&b.parent))
            .map(|b| b.parent)
            .collect();
        base.sort_unstable();
        base.dedup();
        Ok(Skeleton {
            bones,
            root,
            base,
            end: frame(task.arm_end_link())?,
        })
    }
}

/// Poses an arm: every frame's position in the task plane at given active joint angles.
pub(crate) struct Poser<'a> {
    task: &'a dyn PlanarArm,
    data: Data,
}

impl<'a> Poser<'a> {
    pub(crate) fn new(task: &'a dyn PlanarArm) -> Self {
        Self {
            task,
            data: Data::new(task.arm_model()),
        }
    }

    /// In-plane positions of every frame of the task's model at `q` (the active joints, root
    /// first); `None` for a `q` that is not finite or not one angle per joint.
    pub(crate) fn pose(&mut self, q: &[f64]) -> Option<Vec<Vector2<f64>>> {
        let model = self.task.arm_model();
        if q.len() != self.task.arm_joints().len() || !q.iter().all(|v| v.is_finite()) {
            return None;
        }
        forward_kinematics(model, &mut self.data, q).ok()?;
        (0..model.frames.len())
            .map(|f| {
                frame_placement(model, &self.data, f)
                    .ok()
                    .map(|p| self.task.arm_project(&p.trans))
            })
            .collect()
    }

    /// Whether active joint `i` at angle `q` lies outside its URDF position limits.
    pub(crate) fn outside_limits(&self, i: usize, q: f64) -> bool {
        let lim = self.task.arm_model().joints[i].limits;
        q < lim.lower || q > lim.upper
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::{PlanarTask, PlanarTaskSpec};

    fn two_link() -> (String, PlanarTask) {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
        let text = std::fs::read_to_string(urdf).unwrap();
        let model = crate::Model::from_urdf_str(&text).unwrap();
        let spec = PlanarTaskSpec::new("ee", ["joint1", "joint2"]);
        (text, PlanarTask::new(&model, &spec).unwrap())
    }

    #[test]
    fn the_two_link_arm_is_mounted_at_its_base_and_posed_by_its_links() {
        let (text, task) = two_link();
        let robot = urdf_rs::read_from_string(&text).unwrap();
        let sk = Skeleton::from_urdf(&robot, &task).unwrap();
        let names: Vec<&str> = sk.bones.iter().map(|b| b.joint.as_str()).collect();
        assert_eq!(names, ["base_joint", "joint1", "joint2", "ee_joint"]);
        let roles: Vec<JointRole> = sk.bones.iter().map(|b| b.role).collect();
        use JointRole::*;
        assert_eq!(roles, [Fixed, Active(0), Active(1), Fixed]);
        assert!(sk.bones[0].mount && !sk.bones[3].mount);
        let frame = |n: &str| task.model().frame_id(n).unwrap();
        assert_eq!(sk.base, vec![frame("base_link")]);
        assert_eq!((sk.root, sk.end), (frame("world"), frame("ee")));
        // L1 = 0.25, L2 = 0.16 from the base at (-0.2, -0.2).
        let (q1, q2) = (0.3, 1.2);
        let pose = Poser::new(&task).pose(&[q1, q2]).unwrap();
        let elbow = Vector2::new(-0.2 + 0.25 * q1.cos(), -0.2 + 0.25 * q1.sin());
        let ee = elbow + 0.16 * Vector2::new((q1 + q2).cos(), (q1 + q2).sin());
        assert!((pose[frame("link2")] - elbow).norm() < 1e-12);
        assert!((pose[frame("ee")] - ee).norm() < 1e-12);
        assert!(Poser::new(&task).pose(&[f64::NAN, 0.0]).is_none());
        assert!(Poser::new(&task).pose(&[0.1, 0.2, 0.3]).is_none());
    }
}
