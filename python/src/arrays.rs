//! numpy arrays (or any sequence of numbers) in, numpy arrays out.

use crate::errors::value_error;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// A vector from a 1-D numpy array of floats, else from any sequence of numbers.
pub(crate) fn vector(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(array) = value.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(array.as_slice().map_or_else(|_| array.as_array().to_vec(), <[f64]>::to_vec));
    }
    value.extract::<Vec<f64>>()
}

/// A matrix from a 2-D numpy array of floats, else from a sequence of rows.
pub(crate) fn matrix(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Array2<f64>> {
    if let Ok(array) = value.extract::<PyReadonlyArray2<'_, f64>>() {
        return Ok(array.as_array().to_owned());
    }
    let rows: Vec<Vec<f64>> = value.extract()?;
    let columns = rows.first().map_or(0, Vec::len);
    if rows.iter().any(|r| r.len() != columns) {
        return Err(value_error(format!("{what}: the rows have different lengths")));
    }
    Array2::from_shape_vec((rows.len(), columns), rows.concat()).map_err(|e| value_error(format!("{what}: {e}")))
}

/// Row-major values as a `rows x columns` array.
pub(crate) fn rows_of<'py>(py: Python<'py>, values: Vec<f64>, columns: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = values.len().checked_div(columns).unwrap_or(0);
    Ok(Array2::from_shape_vec((rows, columns), values).map_err(|e| value_error(e.to_string()))?.into_pyarray(py))
}
