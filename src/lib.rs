//! iivs: Immersion-and-Invariance adaptive visual servoing of URDF manipulators with uncertain
//! dynamics.
//!
//! Layers, in order; each uses only the ones listed before it:
//! - [`ode`]: the ODE methods (RODAS4, Rosenbrock 2(3), Dormand-Prince 5(4), RK4) behind one
//!   [`ode::Integrator`] interface, for the controllers' own states and the simulator alike;
//! - [`spatial`]: 6-D spatial algebra (SE3, motions, forces, inertias);
//! - [`multibody`]: the URDF-built [`multibody::Model`] and its scratch [`multibody::Data`];
//! - [`algorithms`]: kinematics, Jacobians and their derivative, RNEA, CRBA, Coriolis, ABA, and
//!   the `iivs dynamics` report over them;
//! - [`task`]: the planar task space of (25) (H, D, W, J) and the uncertainty bound rho;
//! - [`vision`]: the uncalibrated camera y_c = K_p y + y_c0 of (1);
//! - [`control`]: the controller objects ([`control::CascadeController`],
//!   [`control::KinematicController`]: measurements in, commands out), the I&I adaptive visual
//!   servo (Section II-A, (41)-(46)), the sliding-mode law (Section IV) and its implicit
//!   discretisation, and the stability certificate;
//! - [`plots`]: PNG figures of the paper (Figs. 1-5) and generic time-series plots, from a
//!   [`plots::Records`] table (font embedded, no system dependencies), and the animated GIF of
//!   a run ([`plots::animation`]);
//! - [`sim`]: TOML scenarios, parsed, built into parts (plant, camera sensor, controller) and
//!   driven (continuous, sampled, Section VI), with CSV/JSON/PNG output;
//! - [`sweep`]: many runs of a scenario in parallel with keys varied over grids or seeded draws,
//!   sharded for batch schedulers, one row per run.
//!
//! # Quick start
//!
//! Load a URDF, take the planar task of two of its joints, and ask for the task-space model
//! H, D, W of (25) at a state; then run the paper's Section V scenario:
//!
//! ```
//! use iivs::task::{PlanarTask, PlanarTaskSpec};
//! use nalgebra::Vector2;
//!
//! let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link_planar.urdf");
//! let model = iivs::Model::from_urdf_file(urdf).unwrap();
//! let task = PlanarTask::new(&model, &PlanarTaskSpec::new("ee", ["joint1", "joint2"])).unwrap();
//! let mut ws = task.workspace();
//! let st = task.evaluate(&mut ws, &Vector2::new(0.19, 1.67), &Vector2::new(0.1, 0.0)).unwrap();
//! assert!(st.h.symmetric_eigenvalues().min() > 0.0); // H of (25) is positive definite
//!
//! let mut s = iivs::sim::Scenario::default_scenario(); // Section V
//! s.sim.duration = 1.0;
//! let out = iivs::sim::simulate(&s, &iivs::sim::RunControl::default()).unwrap();
//! assert_eq!(out.summary.status, iivs::sim::Status::Completed);
//! ```
//!
//! A controller for your own robot loop: [`control::CascadeController`] (see its module's
//! example, and `examples/robot_loop.rs`).
//!
//! With the cargo feature `k`, the module `k_chain` converts a model or a planar task to the
//! `k` crate's chains.
//!
//! # Features
//!
//! `default-features = false` is the lean library: [`spatial`], [`multibody`], [`algorithms`], [`ode`],
//! [`task`], [`vision`] and [`control`], on nalgebra, urdf-rs, serde and thiserror. The rest is
//! on by default: `scenario` (the [`sim`] module: TOML scenarios, runs, CSV/JSON output),
//! `figures` (the `plots` module's PNGs), `animation` (the GIF of a run), `sweep` (the `sweep`
//! module, parallel runs) and `cli` (the `iivs` binary, which needs all of them).

pub mod algorithms;
pub mod control;
pub mod error;
pub mod files;
#[cfg(feature = "k")]
pub mod k_chain;
pub mod multibody;
// Index loops there read like the methods' formulas; checks are written `!(x > tol)` on
// purpose (a NaN fails them).
#[allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
pub mod ode;
#[cfg(feature = "figures")]
pub mod plots;
pub mod records;
#[cfg(feature = "scenario")]
pub mod sim;
pub mod spatial;
#[cfg(feature = "sweep")]
pub mod sweep;
pub mod task;
pub mod vision;

/// The nalgebra of this crate's API (0.35) and the urdf-rs that [`Model::from_urdf_robot`] takes
/// (0.10), for callers that want exactly these versions.
pub use nalgebra;
pub use urdf_rs;

pub use error::{DynamicsError, ModelError, MAX_MODEL_SCALE};
pub use multibody::{Data, Model};

/// The README's Rust snippets, compiled and run as doc tests by `cargo test` (so that they run
/// as written).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
