//! The paper's controllers, independent of any robot model.
//!
//! - [`reference`](mod@reference): the external reference r(t) of (67)-(68) and the desired image trajectory (66);
//! - [`ii_servo`]: the I&I adaptive visual servo, kinematic (Section II-A, (4)-(24)) and cascade
//!   ((41)-(46)) forms, optionally with two bias columns;
//! - [`lyapunov`]: V of (19) and (50), M of (21);
//! - [`certificate`]: condition (15) and the stability certificate of Section IV-B, (55)-(62);
//! - [`sliding_mode`]: the reference model (26), the sliding variable (28), the robust law (31)/(69)
//!   with rho of (32)/(70) computed by [`crate::task::Rho`].
//!
//!
//! The controller objects a user instantiates and steps with measurements only:
//! - [`CascadeController`] (Section IV: torques) and [`KinematicController`] (Section II-A, VI:
//!   joint velocities), both behind the [`Controller`] interface: `reset`, a discrete `update`
//!   for a loop at a sampling period, and the continuous-time `derivatives` / `output` for a
//!   simulator, from one implementation of the laws;
//! - [`Measurement`] (time, q, qdot, a [`Frame`] when one arrived) in, [`Command`] out;
//! - [`image_velocity`]: dy_c/dt estimated from what the controller has;
//! - [`implicit`]: the implicit discretisation of the switching term for the digital loop.
//!
//! The laws themselves ([`IiServo`], [`RobustLaw`], ...) are continuous-time building blocks
//! with a state, `derivatives` and `output`; the controller objects compose them.

// Checks are written `!(x > tol)` on purpose: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cascade;
pub mod certificate;
pub mod controller;
mod error;
pub mod ii_servo;
pub mod image_velocity;
pub mod implicit;
pub mod kinematic;
pub mod lyapunov;
pub mod measurement;
pub mod reference;
pub mod sliding_mode;

pub use cascade::{CascadeController, CascadeOptions};
pub use certificate::{
    b_matrix, condition15_min_eig, condition15_worst_over_grid, eta, stability_certificate,
    BWeights, Certificate, CertificateError, CertificateOptions, CrossTerm, GridWorst,
};
pub use controller::{Controller, ControllerError, ControllerState, Desired, Diagnostics};
pub use error::ControlError;
pub use ii_servo::{
    ideal_parameters, Form, IiOptions, IiServo, IiState, Params, Regressor, ServoInput,
    ServoInputRates,
};
pub use image_velocity::{camera_estimate, ImageVelocity};
pub use implicit::implicit_switching;
pub use kinematic::{KinematicController, KinematicOptions};
pub use lyapunov::{m_matrix, v19, v19_rate, v50_filter_part};
pub use measurement::{clip, Command, Frame, Measurement};
pub use reference::{DesiredSample, DesiredTrajectory, Ellipse, PaperReference, ReferenceSignal};
pub use sliding_mode::{ReferenceModel, RobustLaw, SlidingVariables, Smoothing};
