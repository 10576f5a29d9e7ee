//! The one place where `blucy_core::Error` becomes a Python exception.
//!
//! The exception classes are defined in Python (`blucy/errors.py`), so that they can derive from two bases
//! (`ParameterError(BlucyError, ValueError)`, ...) and so that the pure-Python modules raise the very same
//! classes. The mapping (in the spirit of polars' `crates/polars-python/src/exceptions.rs`):
//!
//! | `blucy_core::Error`   | Python                         |
//! |-----------------------|--------------------------------|
//! | `InvalidParameter`    | `blucy.ParameterError` (field, index) |
//! | `Dimension`           | `blucy.ParameterError` (field) |
//! | `InvalidPath`         | `blucy.MissionError` (field `waypoints`, index) |
//! | `Parse`               | `blucy.ConfigError`            |
//! | anything newer        | `blucy.BlucyError`             |

use blucy_core::Error;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Python module that holds the exception classes.
const ERRORS_MODULE: &str = "blucy.errors";

/// Builds an instance of `blucy.errors.<class>` with `message` and the keyword arguments in `kwargs`.
///
/// If the class cannot be imported (a broken installation), the import error itself is returned, so that
/// nothing is hidden.
pub(crate) fn blucy_error(
    py: Python<'_>,
    class: &str,
    message: &str,
    field: Option<&str>,
    index: Option<usize>,
) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let cls = py.import(ERRORS_MODULE)?.getattr(class)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("field", field)?;
        kwargs.set_item("index", index)?;
        let value = cls.call((message,), Some(&kwargs))?;
        Ok(PyErr::from_value(value))
    };
    build().unwrap_or_else(|e| e)
}

/// Maps a core error onto the Python exception tree (see the module table).
pub(crate) fn to_pyerr(py: Python<'_>, err: &Error) -> PyErr {
    match err {
        Error::InvalidParameter { field, index, reason } => {
            blucy_error(py, "ParameterError", reason, Some(field), *index)
        }
        Error::Dimension { field, .. } => blucy_error(py, "ParameterError", &err.to_string(), Some(field), None),
        Error::InvalidPath { index, reason } => {
            blucy_error(py, "MissionError", reason, Some("waypoints"), Some(*index))
        }
        Error::Parse { message } => blucy_error(py, "ConfigError", message, None, None),
        _ => blucy_error(py, "BlucyError", &err.to_string(), err.field(), None),
    }
}

/// Converts a core `Result` into a `PyResult`, mapping the error with [`to_pyerr`].
pub(crate) trait CoreResultExt<T> {
    /// The `PyResult` with the error mapped.
    fn py_err(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> CoreResultExt<T> for blucy_core::Result<T> {
    fn py_err(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_pyerr(py, &e))
    }
}

/// A `blucy.ParameterError` about the argument `field`.
pub(crate) fn parameter_error(py: Python<'_>, field: &str, message: &str) -> PyErr {
    blucy_error(py, "ParameterError", message, Some(field), None)
}
