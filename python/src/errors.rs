//! Rust errors as Python exceptions. Each keeps the Rust message (`Display`) as its text.
//!
//! - a file that cannot be read: `FileNotFoundError` / `OSError`;
//! - a URDF that cannot become a model: `iivs.UrdfError` (a `ValueError`);
//! - bad arguments to a dynamics call (lengths, frame names or indices): `ValueError`;
//! - a planar task that cannot be built or evaluated: `iivs.TaskError` (a `ValueError`);
//! - a controller that cannot produce a command: `iivs.ControllerError` (a `RuntimeError`);
//! - a scenario that cannot be used: `iivs.ScenarioError` (a `ValueError`).

use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use iivs::control::ControllerError as RustControllerError;
use iivs::sim::ScenarioError as RustScenarioError;
use iivs::task::TaskError as RustTaskError;
use iivs::vision::VisionError;
use iivs::{DynamicsError, ModelError};

create_exception!(
    iivs,
    UrdfError,
    PyValueError,
    "A URDF that cannot become an iivs model (the message names the element)."
);
create_exception!(
    iivs,
    TaskError,
    PyValueError,
    "A planar task that cannot be built or evaluated (not planar-projectable, singular, ...)."
);
create_exception!(
    iivs,
    ControllerError,
    PyRuntimeError,
    "A controller that cannot produce a command (not reset, time reversed, singular, ...)."
);
create_exception!(
    iivs,
    ScenarioError,
    PyValueError,
    "A scenario that cannot be used (the message names the key)."
);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("UrdfError", py.get_type::<UrdfError>())?;
    m.add("TaskError", py.get_type::<TaskError>())?;
    m.add("ControllerError", py.get_type::<ControllerError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    Ok(())
}

fn io_error(e: &std::io::Error, message: String) -> PyErr {
    if e.kind() == std::io::ErrorKind::NotFound {
        PyFileNotFoundError::new_err(message)
    } else {
        PyOSError::new_err(message)
    }
}

/// The `std::io::Error` at the bottom of a model error, if it is a read failure.
fn model_io(e: &ModelError) -> Option<&std::io::Error> {
    match e {
        ModelError::Io { source, .. } => Some(source),
        ModelError::InFile { source, .. } => model_io(source),
        _ => None,
    }
}

pub fn model(e: ModelError) -> PyErr {
    match model_io(&e) {
        Some(io) => io_error(io, e.to_string()),
        None => UrdfError::new_err(e.to_string()),
    }
}

pub fn dynamics(e: DynamicsError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub fn task(e: RustTaskError) -> PyErr {
    match e {
        RustTaskError::Dynamics(d) => dynamics(d),
        e => TaskError::new_err(e.to_string()),
    }
}

pub fn vision(e: VisionError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub fn controller(e: RustControllerError) -> PyErr {
    ControllerError::new_err(e.to_string())
}

pub fn scenario(e: RustScenarioError) -> PyErr {
    match &e {
        RustScenarioError::Io { source, .. } | RustScenarioError::UrdfIo { source, .. } => {
            io_error(source, e.to_string())
        }
        RustScenarioError::UrdfNotFound { .. } => PyFileNotFoundError::new_err(e.to_string()),
        _ => ScenarioError::new_err(e.to_string()),
    }
}

/// Any error as a `ValueError` carrying its message.
pub fn value_of(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub fn value(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}
