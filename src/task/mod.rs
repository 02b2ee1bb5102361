//! The planar task space of (25): an arm whose end effector two of its joints drive in a plane,
//! the other joints locked.
//!
//! - [`PlanarTask`]: built from any [`crate::Model`] and a [`PlanarTaskSpec`]; checks that the arm
//!   is planar-projectable, owns the reduced two-joint model, and evaluates (into a
//!   [`TaskWorkspace`], without allocating) the in-plane position `y`, the 2 x 2 Jacobian `J`, its
//!   derivative, and the Cartesian model `H = J^-T M J^-1`, `D = J^-T (C - M J^-1 dJ/dt) J^-1`,
//!   `W = J^-T G`, with `F = J^-T tau`.
//! - [`RedundantTask`]: a planar task of k >= 2 active joints about parallel axes (redundant
//!   for the two-dimensional image task when k > 2), with Khatib's dynamically consistent task
//!   model `Lambda = (J M^-1 J^T)^-1`, `Jbar = M^-1 J^T Lambda`, the null-space projector
//!   `N = I - Jbar J` (torques `N^T tau_0`), the task forces `mu`, `p`; for k = 2 it is (25).
//! - [`uncertainty`]: the bound rho of (31)-(32) in the paper's form (70), from norm bounds, and
//!   from bounds derived by sampling the URDF model ([`DerivedBounds`]).

// Checks are written `!(x <= tol)` on purpose: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod arm;
mod derived_bounds;
mod ik;
mod pairs;
mod parallel_axes;
mod planar;
mod redundant;
mod redundant_ik;
mod redundant_links;
pub mod uncertainty;

pub use arm::PlanarArm;
pub use derived_bounds::{
    derive_bounds, derive_redundant_bounds, sample_count, with_cancel, BoundsSampling,
    DerivedBounds, DerivedBoundsOptions,
};
pub use pairs::{planar_pair_candidates, planar_pair_candidates_at};
pub use parallel_axes::ParallelAxes;
#[cfg(feature = "scenario")]
pub(crate) use planar::check_finite;
pub use planar::{
    valid_lock_angle, PlanarTask, PlanarTaskSpec, PlanarTolerances, SingularityMeasure, TaskPlane,
    TaskState, TaskWorkspace,
};
pub use redundant::{RedundantState, RedundantTask, RedundantTaskSpec, RedundantWorkspace};
pub use redundant_links::{LinkTerm, LinkTerms};
pub use uncertainty::{
    inertia_ratio, inertia_ratio_bound, FrictionBound, NominalLaw, NormBounds, Rho, RhoInputs,
};

use crate::error::DynamicsError;

/// "V below the threshold T", with as many digits (three at least) as it takes for V and T to
/// read differently: 9.9996e-4 against 1e-3 reads "9.9996e-4", not "1.000e-3 below 1.0e-3".
pub(crate) fn below(value: f64, threshold: f64) -> String {
    let digits = (3..=16)
        .find(|&p| format!("{value:.p$e}") != format!("{threshold:.p$e}"))
        .unwrap_or(16);
    format!("{value:.digits$e} below the threshold {threshold:.digits$e}")
}

/// Why a planar task cannot be built or evaluated. Each variant carries the numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    #[error("no link named '{0}' in the model")]
    UnknownLink(String),
    #[error("no joint named '{0}' in the model")]
    UnknownJoint(String),
    #[error("the two active joints must differ (both are '{0}')")]
    SameJoint(String),
    /// Active joints given leaf first: q would be read in the other order than the user's.
    #[error("the active joints must be listed root first (the order of q): ['{}', '{}'], not ['{}', '{}']", .0[1], .0[0], .0[0], .0[1])]
    ActiveOrder([String; 2]),
    #[error("joint '{0}' is both active and locked")]
    LockedActive(String),
    #[error("joint '{joint}' is locked at {angle}{}, outside its limits [{lower}, {upper}]: lock it inside them", if *listed { "" } else { " (not listed: every joint neither active nor locked is locked at 0)" })]
    LockedOutsideLimits {
        joint: String,
        angle: f64,
        lower: f64,
        upper: f64,
        /// Whether the angle was given (`PlanarTaskSpec::lock`) or is the implicit 0.
        listed: bool,
    },
    #[error("joint '{joint}' does not move the end link '{end_link}'")]
    NotMovedBy { joint: String, end_link: String },
    #[error("not planar-projectable: the axes of '{first}' and '{second}' are {angle:.6e} rad from parallel at q = {q:?} (tolerance {tolerance:.1e})")]
    AxesNotParallel {
        first: String,
        second: String,
        angle: f64,
        q: [f64; 2],
        tolerance: f64,
    },
    #[error("not planar-projectable: prismatic joint '{joint}' moves {angle:.6e} rad out of the plane (tolerance {tolerance:.1e})")]
    PrismaticNotInPlane {
        joint: String,
        angle: f64,
        tolerance: f64,
    },
    #[error("not planar-projectable: the prismatic axes of '{first}' and '{second}' are {angle:.6e} rad from parallel: they span no plane")]
    PrismaticAxesParallel {
        first: String,
        second: String,
        angle: f64,
    },
    #[error(
        "task plane axes are not orthonormal: |e1| = {e1_norm}, |e2| = {e2_norm}, e1.e2 = {dot}"
    )]
    InvalidPlane {
        e1_norm: f64,
        e2_norm: f64,
        dot: f64,
    },
    #[error("not planar-projectable: the task plane's normal is {angle:.6e} rad from the joints' plane normal (tolerance {tolerance:.1e})")]
    PlaneNotNormalToAxes { angle: f64, tolerance: f64 },
    #[error("not planar-projectable: at q = {q:?} the end effector is {distance:.6e} m out of its plane (tolerance {tolerance:.1e})")]
    LeavesPlane {
        q: [f64; 2],
        distance: f64,
        tolerance: f64,
    },
    #[error("the Jacobian is singular over the whole sampled range (largest smallest singular value {max_sigma_min:.3e}, threshold {threshold:.1e}){}", still.as_ref().map_or(String::new(), |j| format!(": joint '{j}' never moves the end link (its column of J stays below the threshold: the controlled point, the link's origin or its marker, lies on its axis; robot.marker moves it off), so no pair with it is a planar task")))]
    DegenerateJacobian {
        max_sigma_min: f64,
        threshold: f64,
        /// The active joint whose column of J stays below the threshold everywhere, if one does.
        still: Option<String>,
    },
    /// [`derive_bounds`] stopped by its cancel flag ([`derived_bounds::with_cancel`]; Ctrl-C).
    #[error("interrupted while deriving the bounds, after {samples} of {total} samples")]
    Interrupted { samples: usize, total: usize },
    #[error("singular Jacobian at q = {q:?}: {measure:?} = {}", below(*value, *threshold))]
    Singular {
        q: [f64; 2],
        measure: SingularityMeasure,
        value: f64,
        threshold: f64,
    },
    #[error("{0} contains a non-finite number")]
    NonFinite(&'static str),
    #[error("joint '{joint}' has no finite range to sample (limits {lower}..{upper}, width {})", upper - lower)]
    UnboundedRange {
        joint: String,
        lower: f64,
        upper: f64,
    },
    #[error("{quantity} is not finite at q = {q:?} (the model's numbers overflow double precision there): no bound can be derived")]
    NonFiniteSample { quantity: &'static str, q: Vec<f64> },
    #[error("a planar task of several joints needs at least two active joints, got {}: {:?}", .0.len(), .0)]
    TooFewActive(Vec<String>),
    /// Active joints of a k-joint task not listed root first.
    #[error("the active joints must be listed root first (the order of q), not {0:?}")]
    ActiveOrderOfMany(Vec<String>),
    #[error("not planar-projectable: the axes of '{first}' and '{second}' are {angle:.6e} rad from parallel at q = {q:?} (tolerance {tolerance:.1e}); every pair of active joints must turn about parallel axes")]
    AxesNotParallelOfMany {
        first: String,
        second: String,
        angle: f64,
        q: Vec<f64>,
        tolerance: f64,
    },
    #[error("not planar-projectable: at q = {q:?} the end effector is {distance:.6e} m out of its plane (tolerance {tolerance:.1e})")]
    LeavesPlaneOfMany {
        q: Vec<f64>,
        distance: f64,
        tolerance: f64,
    },
    #[error("singular Jacobian at q = {q:?}: smallest singular value {}", below(*value, *threshold))]
    SingularOfMany {
        q: Vec<f64>,
        value: f64,
        threshold: f64,
    },
    #[error("{what} has {got} entries, the task has {expected} active joints")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("the joint-space mass matrix M(q) is not positive definite: M^-1 and the task model (Lambda, Jbar) are undefined")]
    MassNotPositiveDefinite,
    #[error("invalid option: {0}")]
    InvalidOption(String),
    #[error(
        "inverse kinematics failed for target {target:?}: {reason} (residual {residual:.3e} m)"
    )]
    IkFailed {
        target: [f64; 2],
        residual: f64,
        reason: String,
    },
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

#[cfg(test)]
mod tests {
    #[test]
    fn below_shows_the_digits_that_tell_value_and_threshold_apart() {
        assert_eq!(
            super::below(9.9996e-4, 1e-3),
            "9.9996e-4 below the threshold 1.0000e-3"
        );
        assert_eq!(
            super::below(4.2e-5, 1e-3),
            "4.200e-5 below the threshold 1.000e-3"
        );
    }
}
