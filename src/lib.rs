//! iivs: Immersion-and-Invariance adaptive visual servoing of URDF manipulators.

pub mod control;
pub mod vision;
