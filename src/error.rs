//! Typed errors of the dynamics core. Each names the element that was wrong.

use std::path::PathBuf;

/// A URDF that cannot become a [`crate::multibody::Model`].
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    InFile {
        path: PathBuf,
        source: Box<ModelError>,
    },
    #[error("malformed URDF: {0}")]
    Parse(String),
    #[error("URDF has no links")]
    Empty,
    #[error("duplicate {kind} name '{name}'")]
    DuplicateName { kind: &'static str, name: String },
    #[error("joint '{joint}': {role} link '{link}' does not exist")]
    MissingLink {
        joint: String,
        role: &'static str,
        link: String,
    },
    #[error("link '{link}' is the child of more than one joint ('{first}' and '{second}')")]
    SeveralParents {
        link: String,
        first: String,
        second: String,
    },
    #[error("URDF has more than one root link: {0:?}")]
    MultipleRoots(Vec<String>),
    #[error("URDF has no root link (every link is some joint's child): the joints form a cycle")]
    NoRoot,
    #[error("the joints form a cycle through link '{0}'")]
    Cycle(String),
    #[error("joint '{joint}' is of type '{kind}', which iivs does not support (fixed-base arms with revolute, continuous, prismatic and fixed joints only)")]
    UnsupportedJoint { joint: String, kind: String },
    #[error("joint '{0}' has a zero axis")]
    ZeroAxis(String),
    #[error("link '{link}' has negative mass {mass}")]
    NegativeMass { link: String, mass: f64 },
    #[error("link '{link}': inertia is not physical: {reason}")]
    InvalidInertia { link: String, reason: String },
    #[error("{element}: {field} is not a finite number ({value})")]
    NonFinite {
        element: String,
        field: &'static str,
        value: f64,
    },
    #[error("link '{link}': scale factor {factor:e} must be a finite number > 0 (a mass or inertia of zero or below is not physical)")]
    BadScale { link: String, factor: f64 },
    #[error("{element}: {what} = {value:.3e}, beyond the {MAX_MODEL_SCALE:.0e} the dynamics can take in double precision (products of two such numbers overflow)")]
    OutOfScale {
        element: String,
        what: String,
        value: f64,
    },
    #[error("a parameter vector of {got} numbers for a model of {bodies} bodies (10 each: {})", 10 * bodies)]
    ParameterCount { got: usize, bodies: usize },
    #[error("joint '{joint}': lower limit {lower} is above upper limit {upper}")]
    InvertedLimits {
        joint: String,
        lower: f64,
        upper: f64,
    },
}

/// The largest distance (m) from the base and the largest inertia (kg, kg m^2) a model may hold:
/// far beyond any robot, and small enough that the algorithms' products of two stay finite.
pub const MAX_MODEL_SCALE: f64 = 1e100;

/// Bad arguments to an algorithm.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DynamicsError {
    #[error("{what} has length {got}, the model needs {expected}")]
    Dimension {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("no frame named '{0}'")]
    UnknownFrame(String),
    #[error("frame index {0} is out of range")]
    FrameIndex(usize),
    #[error("{0} contains a non-finite number")]
    NonFinite(&'static str),
    #[error("joint index {0} is out of range")]
    JointIndex(usize),
    #[error("joint '{0}' is listed more than once")]
    DuplicateJoint(String),
}
