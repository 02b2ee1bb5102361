//! iivs: Immersion-and-Invariance adaptive visual servoing of URDF manipulators with uncertain
//! dynamics.
//!
//! Layers, each knowing only the one below it:
//! - [`spatial`]: 6-D spatial algebra (SE3, motions, forces, inertias);
//! - [`multibody`]: the URDF-built [`multibody::Model`] and its scratch [`multibody::Data`];
//! - [`algorithms`]: kinematics, Jacobians and their derivative, RNEA, CRBA, Coriolis, ABA.

pub mod algorithms;
pub mod bench;
pub mod error;
pub mod multibody;
pub mod spatial;

pub use error::{DynamicsError, ModelError};
pub use multibody::{Data, Model};
