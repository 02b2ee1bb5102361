//! NumPy arrays in and out: float64, anything `numpy.asarray` accepts on the way in, with the
//! shape checked here (a wrong shape is a `ValueError` naming the argument, never a panic).

use std::borrow::Cow;

use iivs::nalgebra::{Dim, Matrix, RawStorage, Vector2};
use numpy::ndarray::{Array2, ArrayD, IxDyn};
use numpy::prelude::*;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayDyn, PyArrayLikeDyn, PyUntypedArray};
use pyo3::prelude::*;

use crate::errors;

/// An argument converted to a float64 array of any shape (no copy if it already is one).
pub struct Arg<'py> {
    array: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    what: &'static str,
}

impl<'py> Arg<'py> {
    pub fn new(x: &Bound<'py, PyAny>, what: &'static str) -> PyResult<Self> {
        // numpy would cast complex to float, dropping the imaginary part (with a warning only).
        if let Ok(a) = x.cast::<PyUntypedArray>() {
            if a.dtype().kind() == b'c' {
                return Err(errors::value(format!(
                    "{what} must be real: got a complex array"
                )));
            }
        }
        let array = x.extract().map_err(|e: PyErr| {
            errors::value(format!(
                "{what} must be an array of numbers (float64): {}",
                e.value(x.py())
            ))
        })?;
        Ok(Self { array, what })
    }

    pub fn shape(&self) -> Vec<usize> {
        self.array.as_array().shape().to_vec()
    }

    /// The numbers in C order: borrowed when the array is contiguous, else copied.
    pub fn data(&self) -> Cow<'_, [f64]> {
        match self.array.as_slice() {
            Ok(s) => Cow::Borrowed(s),
            Err(_) => Cow::Owned(self.array.as_array().iter().copied().collect()),
        }
    }

    /// A 1-D array (any length: the library checks it against the model and says so).
    pub fn vector(&self) -> PyResult<Cow<'_, [f64]>> {
        let shape = self.shape();
        if shape.len() != 1 {
            return Err(errors::value(format!(
                "{} must be a 1-D array, got shape {}",
                self.what,
                shape_text(&shape)
            )));
        }
        Ok(self.data())
    }

    /// A 1-D array of exactly `n` numbers.
    pub fn vector_of(&self, n: usize) -> PyResult<Cow<'_, [f64]>> {
        let v = self.vector()?;
        if v.len() != n {
            return Err(errors::value(format!(
                "{} has length {}, expected {n}",
                self.what,
                v.len()
            )));
        }
        Ok(v)
    }

    /// A batch: an (N, n) array, copied (C order) so that it can be read with the GIL released.
    pub fn rows_of(&self, n: usize) -> PyResult<(usize, Vec<f64>)> {
        let shape = self.shape();
        if shape.len() != 2 || shape[1] != n {
            return Err(errors::value(format!(
                "{} must be an (N, {n}) array (one state per row), got shape {}",
                self.what,
                shape_text(&shape)
            )));
        }
        Ok((shape[0], self.data().into_owned()))
    }

    /// An (r, c) matrix, row-major.
    pub fn matrix_of(&self, r: usize, c: usize) -> PyResult<Vec<f64>> {
        let shape = self.shape();
        if shape != [r, c] {
            return Err(errors::value(format!(
                "{} must be a ({r}, {c}) array, got shape {}",
                self.what,
                shape_text(&shape)
            )));
        }
        Ok(self.data().into_owned())
    }
}

pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A 2-vector argument (q, qd, y, ... of the planar task and the controllers).
pub fn vec2(x: &Bound<'_, PyAny>, what: &'static str) -> PyResult<Vector2<f64>> {
    let a = Arg::new(x, what)?;
    let v = a.vector_of(2)?;
    Ok(Vector2::new(v[0], v[1]))
}

pub fn vector_out<'py>(py: Python<'py>, x: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, x)
}

/// A nalgebra matrix (column-major) as a C-ordered NumPy array.
pub fn matrix_out<'py, R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    py: Python<'py>,
    m: &Matrix<f64, R, C, S>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A flat row-major buffer as an array of the given shape.
pub fn array_out<'py>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| errors::value(format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py))
}
