//! NumPy arrays in and out: float64, anything `numpy.asarray` accepts on the way in, with the
//! shape checked here (a wrong shape is a `ValueError` naming the argument, never a panic).
//!
//! Every array is read in its logical (C, row-major) order whatever its memory layout: C- or
//! Fortran-ordered, strided, negative strides, byte-swapped (NumPy converts a non-native byte
//! order to float64 on the way in) or unaligned (copied by NumPy first). A buffer is borrowed
//! only when it is C-contiguous: a Fortran-ordered buffer is contiguous too, but its memory
//! holds the transpose.
//!
//! Every buffer sized by the caller (a batch's copied inputs, its output) is at most
//! [`MAX_ARRAY_BYTES`]; beyond that a `ValueError` names the limit, and a buffer within it
//! that the allocator cannot give is a `MemoryError`, never an abort of the interpreter.

use std::borrow::Cow;

use iivs::nalgebra::{DVector, Dim, Matrix, RawStorage, Vector2};
use numpy::ndarray::{Array2, ArrayD, IxDyn};
use numpy::prelude::*;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayDyn, PyArrayLikeDyn, PyUntypedArray};
use pyo3::prelude::*;

use crate::errors;

/// The largest buffer of float64 one call allocates for its caller (1 GiB): a batch's copied
/// input or its output. Split larger batches.
pub const MAX_ARRAY_BYTES: usize = 1 << 30;

/// A zeroed buffer of `n` float64 for `what`, refused above [`MAX_ARRAY_BYTES`]
/// (`ValueError`) or when the allocator fails (`MemoryError`).
pub fn buffer(n: usize, what: &str) -> PyResult<Vec<f64>> {
    let mut v = reserve(n, what)?;
    v.resize(n, 0.0);
    Ok(v)
}

/// An empty buffer with room for `n` float64, with the limits of [`buffer`].
fn reserve(n: usize, what: &str) -> PyResult<Vec<f64>> {
    let bytes = n.checked_mul(std::mem::size_of::<f64>());
    if bytes.is_none_or(|b| b > MAX_ARRAY_BYTES) {
        return Err(errors::value(format!(
            "{what} needs {n} float64 ({}), above iivs's limit of {} bytes (1 GiB) for one \
             array: split the batch",
            bytes.map_or("more than usize::MAX bytes".to_string(), |b| format!(
                "{b} bytes"
            )),
            MAX_ARRAY_BYTES
        )));
    }
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|e| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "{what}: cannot allocate {n} float64: {e}"
        ))
    })?;
    Ok(v)
}

/// The number of elements of `shape`, or `None` if it overflows `usize`.
pub fn elements(shape: &[usize]) -> Option<usize> {
    shape.iter().try_fold(1usize, |a, &b| a.checked_mul(b))
}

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
        // A conversion to float64 by NumPy would allocate the whole array first.
        if let Ok(a) = x.cast::<PyUntypedArray>() {
            let n = elements(a.shape()).unwrap_or(usize::MAX);
            if n.checked_mul(8).is_none_or(|b| b > MAX_ARRAY_BYTES) {
                return Err(errors::value(format!(
                    "{what} has {n} elements, above iivs's limit of {MAX_ARRAY_BYTES} bytes \
                     (1 GiB) of float64 for one array: split the batch"
                )));
            }
        }
        // rust-numpy refuses to view an unaligned buffer (it panics): copy it first.
        let copied;
        let x = match x.cast::<PyUntypedArray>() {
            Ok(a) if !a.getattr("flags")?.getattr("aligned")?.extract::<bool>()? => {
                let numpy = x.py().import("numpy")?;
                copied = numpy.call_method1("array", (x, "float64"))?;
                &copied
            }
            _ => x,
        };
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

    /// The numbers in logical C order: borrowed when the buffer is C-contiguous, else copied
    /// (Fortran order, strides of any sign), within [`MAX_ARRAY_BYTES`].
    pub fn data(&self) -> PyResult<Cow<'_, [f64]>> {
        if self.array.is_c_contiguous() {
            if let Ok(s) = self.array.as_slice() {
                return Ok(Cow::Borrowed(s));
            }
        }
        Ok(Cow::Owned(self.owned()?))
    }

    /// The numbers in logical C order, always copied (see [`Arg::data`]).
    fn owned(&self) -> PyResult<Vec<f64>> {
        let view = self.array.as_array();
        let mut v = reserve(view.len(), self.what)?;
        v.extend(view.iter().copied());
        Ok(v)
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
        self.data()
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
        let rows = self.rows_shape(n)?;
        Ok((rows, self.owned()?))
    }

    /// N of an (N, n) array, nothing copied.
    pub fn rows_shape(&self, n: usize) -> PyResult<usize> {
        let shape = self.shape();
        if shape.len() != 2 || shape[1] != n {
            return Err(errors::value(format!(
                "{} must be an (N, {n}) array (one state per row), got shape {}",
                self.what,
                shape_text(&shape)
            )));
        }
        Ok(shape[0])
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
        self.owned()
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

/// A vector of exactly `n` numbers (q, qd, tau of a k-joint task).
pub fn dvec(x: &Bound<'_, PyAny>, what: &'static str, n: usize) -> PyResult<DVector<f64>> {
    let a = Arg::new(x, what)?;
    let v = a.vector_of(n)?;
    Ok(DVector::from_row_slice(&v))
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
