//! The `iivs` Python module: PyO3 bindings over the iivs library's existing API.
//!
//! Nothing here re-implements the library: every call converts its arguments, calls the Rust
//! function and converts the result. Errors become Python exceptions carrying the Rust message
//! (see [`errors`]); bad shapes are checked here before any index could panic.

use pyo3::prelude::*;

mod arrays;
mod control;
mod dynamics;
mod errors;
mod redundant;
mod simulate;
mod task;

/// Immersion-and-Invariance adaptive visual servoing of URDF manipulators (Rust, via PyO3).
///
/// Rigid-body dynamics in Pinocchio's names (rnea, crba, aba, ...), the planar task space of
/// the paper's (25), the uncalibrated camera of (1), the controller objects, and the simulator.
#[pymodule]
fn iivs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    dynamics::register(m)?;
    task::register(m)?;
    control::register(m)?;
    redundant::register(m)?;
    simulate::register(m)?;
    Ok(())
}
