//! iivs: Immersion-and-Invariance adaptive visual servoing of URDF manipulators.
