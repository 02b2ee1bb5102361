use nalgebra::{Matrix3, Unit, Vector3};

use crate::error::ModelError;
use crate::spatial::{Inertia, Motion, Se3};

/// The kind of a moving joint. Each has one degree of freedom and one angle/position coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis, no limits (one angle coordinate, unlike Pinocchio's cos/sin pair).
    Continuous,
    /// Translation along the axis.
    Prismatic,
}

impl JointKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }

    pub fn is_rotational(&self) -> bool {
        !matches!(self, JointKind::Prismatic)
    }
}

/// Position, effort and velocity limits of a joint (infinite where the URDF gives none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

impl JointLimits {
    /// No limit of any kind.
    pub const UNLIMITED: JointLimits = JointLimits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        effort: f64::INFINITY,
        velocity: f64::INFINITY,
    };
}

/// A moving joint of the tree. Its frame is the body frame of the link it carries.
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Unit axis in the joint frame (read with [`Joint::axis`]; private so that the
    /// classification below, which every algorithm reads per joint and call, cannot go stale).
    axis: Unit<Vector3<f64>>,
    /// `Some((k, sign))` when `axis` is `sign * e_k` (see [`Joint::aligned_axis`]).
    aligned: Option<(usize, f64)>,
    /// The parent joint (`None`: the fixed base).
    pub parent: Option<usize>,
    /// Placement of this joint's frame in its parent joint's frame at q = 0.
    pub placement: Se3,
    pub limits: JointLimits,
    /// The URDF link this joint moves (fixed descendants are merged into it).
    pub child_link: String,
    /// Name of the joint this one mimics in the URDF (loaded as an independent joint).
    pub mimic: Option<String>,
}

impl Joint {
    /// A joint of `kind` about (or along) `axis`, normalised here, with no limits, no child link
    /// name and no mimic (set those fields after). `axis` must be finite and non-zero: the URDF
    /// loader refuses any other before it builds a joint, and a zero axis here gives NaN.
    pub fn new(
        name: impl Into<String>,
        kind: JointKind,
        axis: Vector3<f64>,
        parent: Option<usize>,
        placement: Se3,
    ) -> Self {
        let axis = Unit::new_normalize(axis);
        Self {
            name: name.into(),
            kind,
            aligned: classify_axis(&axis),
            axis,
            parent,
            placement,
            limits: JointLimits::UNLIMITED,
            child_link: String::new(),
            mimic: None,
        }
    }

    /// The unit axis in the joint frame.
    #[inline]
    pub fn axis(&self) -> &Unit<Vector3<f64>> {
        &self.axis
    }

    /// The motion subspace S (a unit twist in the joint frame).
    #[inline]
    pub fn subspace(&self) -> Motion {
        match self.kind {
            JointKind::Prismatic => Motion::new(self.axis.into_inner(), Vector3::zeros()),
            _ => Motion::new(Vector3::zeros(), self.axis.into_inner()),
        }
    }

    /// `Some((k, sign))` when the axis is `sign * e_k`, a coordinate axis of the joint frame (most
    /// URDF axes are), which the algorithms exploit: a rotation about it mixes two columns of the
    /// placement's rotation, and its world direction is a column of the joint's world rotation.
    // Cached at construction: testing the components on every call cost about 30 instructions
    // per joint in each algorithm (two calls per joint in CRBA).
    #[inline]
    pub fn aligned_axis(&self) -> Option<(usize, f64)> {
        self.aligned
    }

    /// The joint's own motion at coordinate `q`.
    #[inline]
    pub fn transform(&self, q: f64) -> Se3 {
        match self.kind {
            JointKind::Prismatic => Se3::translation(self.axis.into_inner() * q),
            _ => Se3::rotation(&self.axis, q),
        }
    }

    /// Placement of the joint frame in the parent joint frame at coordinate `q`:
    /// `placement * transform(q)`, computed without the general product where the structure
    /// allows (a rotation about `sign * e_k` turns two columns of the placement's rotation, and
    /// leaves its translation alone; a translation only moves the translation).
    // Always inlined: the Jacobians' support kinematics called it out of line once
    // placement_step was inlined there.
    #[inline(always)]
    pub fn placement_at(&self, q: f64) -> Se3 {
        let p = &self.placement;
        match (self.kind, self.aligned_axis()) {
            (JointKind::Prismatic, _) => Se3 {
                rot: p.rot,
                trans: p.trans + p.rot * (self.axis.into_inner() * q),
            },
            (_, Some((k, sign))) => {
                let (s, c) = crate::spatial::trig::sin_cos(sign * q);
                // R_k(q) maps e_i to c e_i + s e_j and e_j to -s e_i + c e_j ((k, i, j) cyclic).
                // Each arm builds the matrix by value from constant columns: written through
                // `set_column(i, ..)`, the three arms were merged into one with computed offsets
                // and the rotation made a round trip through the stack.
                let r = &p.rot;
                let (p0, p1, p2) = (r.column(0), r.column(1), r.column(2));
                let rot = match k {
                    0 => Matrix3::from_columns(&[p0.into(), p1 * c + p2 * s, p2 * c - p1 * s]),
                    1 => Matrix3::from_columns(&[p0 * c - p2 * s, p1.into(), p2 * c + p0 * s]),
                    _ => Matrix3::from_columns(&[p0 * c + p1 * s, p1 * c - p0 * s, p2.into()]),
                };
                Se3 {
                    rot,
                    trans: p.trans,
                }
            }
            _ => p.compose(&self.transform(q)),
        }
    }

    /// The joint's unit axis in world coordinates for the joint frame placed at `o_m_i` (a
    /// column of its rotation when the axis is a coordinate axis).
    #[inline(always)]
    pub fn world_axis(&self, o_m_i: &Se3) -> Vector3<f64> {
        match self.aligned_axis() {
            Some((k, sign)) => o_m_i.rot.column(k) * sign,
            None => o_m_i.rot * self.axis.as_ref(),
        }
    }

    /// The motion subspace in world coordinates (a twist at the world origin) for the joint frame
    /// placed at `o_m_i`: `o_m_i.act_motion(&self.subspace())`, with the structure exploited.
    // Always inlined: with nalgebra 0.35 the compiler otherwise calls it out of line in ABA
    // (measured: aba 8919 -> 8135 instructions per call on UR5).
    #[inline(always)]
    pub fn world_subspace(&self, o_m_i: &Se3) -> Motion {
        let axis = self.world_axis(o_m_i);
        match self.kind {
            JointKind::Prismatic => Motion::new(axis, Vector3::zeros()),
            _ => Motion::new(o_m_i.trans.cross(&axis), axis),
        }
    }
}

/// `Some((k, sign))` when the unit axis `a` is exactly `sign * e_k`.
fn classify_axis(a: &Unit<Vector3<f64>>) -> Option<(usize, f64)> {
    let (x, y, z) = (a.x, a.y, a.z);
    let k = if y == 0.0 && z == 0.0 {
        0
    } else if x == 0.0 && z == 0.0 {
        1
    } else if x == 0.0 && y == 0.0 {
        2
    } else {
        return None;
    };
    (a[k].abs() == 1.0).then_some((k, a[k]))
}

/// One URDF link's share of a joint body: its name and its inertia in the joint frame.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyPart {
    pub link: String,
    pub inertia: Inertia,
}

/// A named frame (every URDF link is one), rigidly attached to a joint's body or to the base.
#[derive(Clone, Debug)]
pub struct Frame {
    pub name: String,
    /// The joint whose body carries the frame (`None`: the fixed base).
    pub parent_joint: Option<usize>,
    /// Placement in the parent joint's frame.
    pub placement: Se3,
}

/// An immutable kinematic tree. Joints are stored so that `parent < child`: forward passes run
/// over increasing index, backward passes over decreasing index.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub joints: Vec<Joint>,
    /// The spatial inertia of each joint's body, in the joint frame (fixed children merged in).
    pub inertias: Vec<Inertia>,
    /// Per joint body, the URDF links merged into it, each link's inertia in the joint frame
    /// (`inertias[j]` is their combination). Links with zero mass and inertia are left out.
    /// Kept so that per-link parameter uncertainty can be bounded (see [`crate::task`]).
    pub body_parts: Vec<Vec<BodyPart>>,
    pub frames: Vec<Frame>,
    /// Gravity in the world frame (default (0, 0, -9.81)).
    pub gravity: Vector3<f64>,
    /// The root link (the fixed base).
    pub root_link: String,
    /// Non-fatal findings of the loader (mimic joints, massless moving bodies, ...).
    pub warnings: Vec<String>,
    /// Mass attached to the fixed base (not part of the dynamics).
    pub base_mass: f64,
}

impl Model {
    /// Number of degrees of freedom (= number of coordinates: one per joint).
    #[inline]
    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    pub fn joint_id(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Every link's name (the frames, in their order).
    pub fn link_names(&self) -> Vec<&str> {
        self.frames.iter().map(|f| f.name.as_str()).collect()
    }

    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// Total mass of the moving bodies.
    pub fn moving_mass(&self) -> f64 {
        self.inertias.iter().map(|i| i.mass).sum()
    }

    /// Depth of a joint (1 for a joint on the base).
    pub fn depth(&self, joint: usize) -> usize {
        let mut d = 1;
        let mut j = joint;
        while let Some(p) = self.joints[j].parent {
            d += 1;
            j = p;
        }
        d
    }

    /// The default end-effector frame: the last link (in file order) carried by the deepest joint.
    pub fn default_end_frame(&self) -> usize {
        let deepest = (0..self.nv()).max_by_key(|&j| (self.depth(j), j));
        let mut best = 0;
        for (i, f) in self.frames.iter().enumerate() {
            if f.parent_joint == deepest {
                best = i;
            }
        }
        best
    }

    /// Whether joint `ancestor` is `joint` or on its path to the base.
    pub fn supports(&self, ancestor: usize, joint: usize) -> bool {
        let mut j = Some(joint);
        while let Some(k) = j {
            if k == ancestor {
                return true;
            }
            j = self.joints[k].parent;
        }
        false
    }

    /// A copy of the model with another gravity vector.
    pub fn with_gravity(mut self, g: Vector3<f64>) -> Self {
        self.gravity = g;
        self
    }

    /// A copy with every body's mass and rotational inertia scaled by `factor(joint index)`
    /// (used to build a plant that differs from the controller's nominal model).
    pub fn with_scaled_inertias(mut self, factor: impl Fn(usize) -> f64) -> Self {
        for (i, (inertia, parts)) in self
            .inertias
            .iter_mut()
            .zip(self.body_parts.iter_mut())
            .enumerate()
        {
            let k = factor(i);
            inertia.mass *= k;
            inertia.inertia *= k;
            for part in parts {
                part.inertia.mass *= k;
                part.inertia.inertia *= k;
            }
        }
        self
    }

    /// A copy with each URDF link's mass and rotational inertia (about its centre of mass, which
    /// stays where it is) scaled by `factor(link name)`: all ten inertial parameters of the link
    /// scale together. Joint bodies are recombined from their [`BodyPart`]s.
    ///
    /// A factor that is not a finite number > 0 is refused ([`ModelError::BadScale`]: 0, a
    /// negative factor or NaN made M singular or negative definite), and so is a scaled mass or
    /// rotational inertia beyond [`crate::error::MAX_MODEL_SCALE`], the URDF's own limit
    /// ([`ModelError::OutOfScale`]).
    pub fn with_scaled_links(mut self, factor: impl Fn(&str) -> f64) -> Result<Self, ModelError> {
        for (inertia, parts) in self.inertias.iter_mut().zip(self.body_parts.iter_mut()) {
            let mut total = Inertia::zero();
            for part in parts.iter_mut() {
                let k = factor(&part.link);
                check_scale(&part.link, k, &part.inertia)?;
                part.inertia.mass *= k;
                part.inertia.inertia *= k;
                total = total.combined(&part.inertia);
            }
            *inertia = total;
        }
        Ok(self)
    }
}

/// A link's scale factor for [`Model::with_scaled_links`]: finite, > 0, and keeping the link's
/// mass and rotational inertia within [`crate::error::MAX_MODEL_SCALE`].
fn check_scale(link: &str, k: f64, inertia: &Inertia) -> Result<(), ModelError> {
    if !(k.is_finite() && k > 0.0) {
        return Err(ModelError::BadScale {
            link: link.to_string(),
            factor: k,
        });
    }
    let scaled = [
        ("mass", inertia.mass * k),
        ("rotational inertia", inertia.inertia.abs().max() * k),
    ];
    match scaled
        .into_iter()
        .find(|(_, v)| v.is_nan() || *v > crate::error::MAX_MODEL_SCALE)
    {
        Some((what, value)) => Err(ModelError::OutOfScale {
            element: format!("link '{link}' scaled by {k:e}"),
            what: what.into(),
            value,
        }),
        None => Ok(()),
    }
}
