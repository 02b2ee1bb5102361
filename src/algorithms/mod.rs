//! Rigid-body algorithms, free functions over `(&Model, &mut Data)` in Pinocchio's style, and
//! the `iivs dynamics` report built on them ([`evaluate_samples`]).
//!
//! Inputs are joint-space slices of length `model.nv()` (one coordinate per joint); a wrong length
//! is a [`DynamicsError::Dimension`], never a panic.

mod aba;
mod coriolis;
mod crba;
mod jacobian;
mod kinematics;
mod regressor;
mod report;
mod rnea;

pub use aba::aba;
pub use coriolis::{coriolis_matrix, mass_coriolis_gravity, MassCoriolisGravity};
pub use crba::{crba, crba_and_nonlinear_effects};
pub(crate) use jacobian::frame_jacobian_time_variation_at_velocities;
pub use jacobian::{
    compute_joint_jacobians, frame_jacobian, frame_jacobian_time_variation, ReferenceFrame,
};
pub(crate) use kinematics::collect_support;
pub use kinematics::{
    forward_kinematics, forward_kinematics_velocity, frame_placement, update_frame_placements,
};
pub use regressor::{
    base_parameters, dynamic_parameters, joint_torque_regressor, slotine_li_regressor,
    BaseParameters, Regressor, PARAMETER_NAMES, PARAMS_PER_BODY,
};
pub use report::{evaluate_samples, SampleError, SampleReport, SampleRequest, SampleResult};
pub use rnea::{generalized_gravity, nonlinear_effects, rnea};

use crate::error::DynamicsError;
use crate::multibody::Model;

#[inline]
pub(crate) fn check_len(model: &Model, what: &'static str, x: &[f64]) -> Result<(), DynamicsError> {
    if x.len() == model.nv() {
        Ok(())
    } else {
        Err(DynamicsError::Dimension {
            what,
            expected: model.nv(),
            got: x.len(),
        })
    }
}
