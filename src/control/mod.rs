//! The paper's controllers, independent of any robot model.
//!
//! - [`reference`](mod@reference): the external reference r(t) of (67)-(68) and the desired image trajectory (66);
//! - [`ii_servo`]: the I&I adaptive visual servo, kinematic (Section II-A, (4)-(24)) and cascade
//!   ((41)-(46)) forms, optionally with two bias columns;
//! - [`lyapunov`]: V of (19) and (50), M of (21);
//! - [`certificate`]: condition (15) and the stability certificate of Section IV-B, (55)-(62);
//! - [`sliding_mode`]: the reference model (26), the sliding variable (28), the robust law (31)/(69)
//!   and the bound rho of (70).
//!
//! Every controller is a continuous-time system in the sense of Drake: a state, a `derivatives`
//! function and an `output` function; integration is left to the caller.

pub mod certificate;
mod error;
pub mod ii_servo;
pub mod lyapunov;
pub mod reference;
pub mod sliding_mode;

pub use certificate::{
    b_matrix, condition15_min_eig, condition15_worst_over_grid, eta, stability_certificate,
    Certificate, CertificateError, CertificateOptions, CrossTerm, GridWorst,
};
pub use error::ControlError;
pub use ii_servo::{
    ideal_parameters, Form, IiOptions, IiServo, IiState, Measurement, MeasurementRates, Params,
    Regressor,
};
pub use lyapunov::{m_matrix, v19, v19_rate, v50_filter_part};
pub use reference::{DesiredSample, DesiredTrajectory, Ellipse, PaperReference, ReferenceSignal};
pub use sliding_mode::{ReferenceModel, RobustLaw, SlidingVariables, Smoothing};
