//! The paper's controllers, independent of any robot model.
//!
//! - [`reference`](mod@reference): the external reference r(t) of (67)-(68) and the desired image trajectory (66);
//! - [`ii_servo`]: the I&I adaptive visual servo, kinematic (Section II-A, (4)-(24)) and cascade
//!   ((41)-(46)) forms, optionally with two bias columns;
//! - [`lyapunov`]: V of (19) and (50), M of (21);
//! - [`certificate`]: condition (15) and the stability certificate of Section IV-B, (55)-(62);
//! - [`sliding_mode`]: the reference model (26), the sliding variable (28), the robust law (31)/(69);
//!   rho of (32)/(70) is computed by [`crate::task::Rho`], in the task layer.
//!
//!
//! The controller objects a user instantiates and steps with measurements only:
//! - [`CascadeController`] (Section IV: torques) and [`KinematicController`] (Section II-A, VI:
//!   joint velocities), both behind the [`Controller`] interface: `reset`, a discrete `update`
//!   for a loop at a sampling period, and the continuous-time `derivatives` / `output` for a
//!   simulator, from one implementation of the laws;
//! - [`Measurement`] (time, q, qdot, a [`Frame`] when one arrived) in, [`Command`] out;
//! - [`VelocityLoop`]: a kinematic law's set-points through a PD velocity loop on a
//!   torque-driven robot (the kinematic-only and IBVS baselines);
//! - [`image_velocity`]: dy_c/dt estimated from what the controller has;
//! - [`implicit`]: the implicit discretisation of the switching term for the digital loop;
//! - [`null_space`]: the cascade on a redundant arm (k > 2 joints in the plane): Khatib's task
//!   model, `tau = J^T F + N^T tau_0` with a null-space [`PostureLaw`].
//!
//! The laws themselves ([`IiServo`], [`RobustLaw`], ...) are continuous-time building blocks
//! with a state, `derivatives` and `output`; the controller objects compose them.
//!
//! # Quick start
//!
//! The cascade of Section V on the two-link arm, stepped as a real loop would step it: the
//! encoders every millisecond, a camera frame when one arrives, torques out. The controller is
//! built from the nominal model and the desired image trajectory only; the camera it never sees.
//!
//! ```
//! use iivs::control::{CascadeController, CascadeOptions, Controller, DesiredTrajectory, Measurement};
//! use iivs::control::{PaperReference, RobustLaw, Smoothing};
//! use iivs::task::{PlanarTask, PlanarTaskSpec};
//! use nalgebra::Vector2;
//!
//! let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
//! let model = iivs::Model::from_urdf_file(urdf).unwrap();
//! let task = PlanarTask::new(&model, &PlanarTaskSpec::new("ee", ["joint1", "joint2"])).unwrap();
//! let options = CascadeOptions {
//!     // The implicit switching law of the digital loop, at its period.
//!     law: RobustLaw::new(Vector2::new(5.0, 5.0), 0.01, Smoothing::Implicit).unwrap(),
//!     period: Some(1e-3),
//!     ..CascadeOptions::paper_section_v()
//! };
//! let desired = DesiredTrajectory::new(PaperReference::paper_section_v()).boxed();
//! let mut ctrl = CascadeController::from_task(task, desired, options).unwrap();
//!
//! let (q, qd) = (Vector2::new(0.19, 1.67), Vector2::zeros()); // read from the encoders
//! let y_c = Vector2::new(0.61, 0.52); // the image point of the frame that just arrived
//! let m = Measurement::joints(0.0, q, qd).with_frame(y_c, 0.0);
//! ctrl.reset(&m).unwrap();
//! let tau = ctrl.update(&m).unwrap().value(); // send these torques for the next period
//! assert!(tau.iter().all(|t| t.is_finite()));
//! ```
//!
//! `examples/robot_loop.rs` is the whole loop on any URDF arm.

// Checks are written `!(x > tol)` on purpose: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod adaptive_law;
pub mod cascade;
pub mod certificate;
pub mod controller;
mod error;
pub mod ii_servo;
pub mod image_velocity;
pub mod implicit;
pub mod inner_law;
pub mod kinematic;
pub mod lyapunov;
pub mod measurement;
pub mod null_space;
pub mod reference;
pub mod signals;
pub mod sliding_mode;
pub mod velocity_loop;
pub mod watchdog;

pub use cascade::{CascadeController, CascadeOptions};
pub use certificate::{
    b_matrix, condition15_min_eig, condition15_worst_over_grid, eta, stability_certificate,
    BWeights, Certificate, CertificateError, CertificateOptions, CrossTerm, GridWorst,
};
pub use controller::{
    check_signal_count, check_state_length, update_substeps, BoxedController, Controller,
    ControllerError, Desired, Diagnostics, SignalInfo, SlidingCoordinates, VisualState,
    MAX_UPDATE_SUBSTEPS,
};
pub use error::ControlError;
pub use ii_servo::{
    ideal_parameters, Form, IiOptions, IiServo, IiState, Params, Regressor, ServoInput,
    ServoInputRates,
};
pub use image_velocity::{camera_estimate, ImageVelocity};
pub use implicit::{implicit_force, implicit_switching, ImplicitFailure, ImplicitStep};
pub use inner_law::{InnerForce, InnerLaw, SlidingModeLaw, TaskTerms};
pub use kinematic::{KinematicController, KinematicOptions};
pub use lyapunov::{m_matrix, v19, v19_rate, v50_filter_part};
pub use measurement::{clip, Command, Frame, Measurement};
pub use null_space::{
    damped_motion, PostureLaw, RedundantBounds, RedundantCascade, RedundantDiagnostics,
    RedundantKinematic, RedundantOptions, RedundantRho, RhoTerms,
};
pub use reference::{
    DesiredSample, DesiredTrajectory, Ellipse, PaperReference, ReferenceAt, ReferenceSignal,
};
pub use sliding_mode::{ReferenceModel, RobustLaw, SlidingVariables, Smoothing};
pub use velocity_loop::VelocityLoop;
pub use watchdog::{FrameEvent, FrameOptions};
