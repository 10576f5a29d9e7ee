//! Validation of array arguments coming from Python: shape, dtype `float64`, finite values, each error
//! naming the argument.

use nalgebra::SVector;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::parameter_error;

/// Reads a length-`N` vector of finite `float64` from a 1-D numpy array or a Python sequence of numbers.
///
/// A numpy array of another dtype is rejected (no silent casts of e.g. `float32` or `int` state vectors);
/// a list or tuple of Python numbers is accepted.
pub(crate) fn vector_arg<const N: usize>(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<SVector<f64, N>> {
    let mut out = SVector::<f64, N>::zeros();
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        if arr.len() != N {
            return Err(parameter_error(py, name, &format!("expected shape ({N},), got {:?}", arr.shape())));
        }
        // SAFETY: the slice lives only for this copy, with the GIL held and no Python code run meanwhile,
        // which is how numpy's own safe `to_vec` reads an array (`as_slice` then a copy); a non-contiguous
        // array is refused by `as_slice` and read element by element instead.
        #[allow(unsafe_code)]
        let values = unsafe { arr.as_slice() };
        match values {
            Ok(values) => out.as_mut_slice().copy_from_slice(values),
            Err(_) => out.iter_mut().zip(arr.to_owned_array()).for_each(|(o, x)| *o = x),
        }
    } else if let Ok(arr) = obj.cast::<PyArrayDyn<f64>>() {
        return Err(parameter_error(py, name, &format!("expected shape ({N},), got {:?}", arr.shape())));
    } else if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        let dtype = arr.dtype();
        return Err(parameter_error(py, name, &format!("expected a float64 array, got dtype {dtype}")));
    } else if let Ok(values) = obj.extract::<Vec<f64>>() {
        if values.len() != N {
            return Err(parameter_error(py, name, &format!("expected {N} values, got {}", values.len())));
        }
        for (o, x) in out.iter_mut().zip(values) {
            *o = x;
        }
    } else {
        return Err(parameter_error(
            py,
            name,
            &format!("expected a sequence of {N} numbers or a float64 array of shape ({N},)"),
        ));
    }
    if let Some(i) = out.iter().position(|x| !x.is_finite()) {
        return Err(parameter_error(py, name, &format!("element {i} is not finite")));
    }
    Ok(out)
}

/// Reads an `(n, 3)` array of finite waypoints (local NED metres) from a numpy array or nested sequence.
pub(crate) fn waypoints_arg(py: Python<'_>, name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let rows: Vec<[f64; 3]> = if let Ok(arr) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        let view = arr.as_array();
        if view.ndim() != 2 || view.shape().get(1) != Some(&3) {
            return Err(parameter_error(py, name, &format!("expected shape (n, 3), got {:?}", view.shape())));
        }
        view.rows()
            .into_iter()
            .map(|r| {
                let mut w = [0.0; 3];
                for (o, x) in w.iter_mut().zip(r.iter()) {
                    *o = *x;
                }
                w
            })
            .collect()
    } else if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        let dtype = arr.dtype();
        return Err(parameter_error(py, name, &format!("expected a float64 array, got dtype {dtype}")));
    } else if let Ok(rows) = obj.extract::<Vec<[f64; 3]>>() {
        rows
    } else {
        return Err(parameter_error(py, name, "expected an (n, 3) array of waypoints [north, east, down]"));
    };
    for (i, w) in rows.iter().enumerate() {
        if w.iter().any(|x| !x.is_finite()) {
            return Err(crate::errors::blucy_error(
                py,
                "MissionError",
                "waypoint has a non-finite coordinate",
                Some(name),
                Some(i),
            ));
        }
    }
    Ok(rows)
}

/// Reads an `(n, N)` array of finite `float64` rows (C or Fortran order) from a numpy array; a 1-D array of
/// length `N` is one row, repeated `n` times when `n` is given (`broadcast`).
pub(crate) fn rows_arg<const N: usize>(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    broadcast: Option<usize>,
) -> PyResult<Vec<SVector<f64, N>>> {
    let Ok(arr) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() else {
        if let Ok(arr) = obj.cast::<PyUntypedArray>() {
            let dtype = arr.dtype();
            return Err(parameter_error(py, name, &format!("expected a float64 array, got dtype {dtype}")));
        }
        return Err(parameter_error(py, name, &format!("expected a float64 array of shape (n, {N})")));
    };
    let view = arr.as_array();
    let rows: Vec<SVector<f64, N>> = match (view.ndim(), view.shape()) {
        (2, &[_, w]) if w == N => view
            .rows()
            .into_iter()
            .map(|r| {
                let mut v = SVector::<f64, N>::zeros();
                v.iter_mut().zip(r.iter()).for_each(|(o, x)| *o = *x);
                v
            })
            .collect(),
        (1, &[w]) if w == N && broadcast.is_some() => {
            let mut v = SVector::<f64, N>::zeros();
            v.iter_mut().zip(view.iter()).for_each(|(o, x)| *o = *x);
            vec![v; broadcast.unwrap_or(0)]
        }
        (_, shape) => {
            let want = if broadcast.is_some() { format!("(n, {N}) or ({N},)") } else { format!("(n, {N})") };
            return Err(parameter_error(py, name, &format!("expected shape {want}, got {shape:?}")));
        }
    };
    if let Some(n) = broadcast {
        if rows.len() != n {
            return Err(parameter_error(py, name, &format!("expected {n} rows, got {}", rows.len())));
        }
    }
    if let Some(i) = rows.iter().position(|r| r.iter().any(|x| !x.is_finite())) {
        return Err(parameter_error(py, name, &format!("row {i} has a non-finite value")));
    }
    Ok(rows)
}
