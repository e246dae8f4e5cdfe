//! The library's errors as Python exceptions, with the message the CLI prints.

use pyo3::PyErr;
use pyo3::exceptions::{PyOSError, PyValueError};

/// `OSError` when the root cause is an I/O error (a missing file, a
/// read-only folder), `ValueError` for everything else (bad input).
pub fn to_py(e: &(dyn std::error::Error + 'static)) -> PyErr {
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(c) = cause {
        if c.is::<std::io::Error>() {
            return PyOSError::new_err(tendon_ik::message::chain(e));
        }
        cause = c.source();
    }
    PyValueError::new_err(tendon_ik::message::chain(e))
}

/// `map_err` helper.
pub fn py_err<E: std::error::Error + 'static>(e: E) -> PyErr {
    to_py(&e)
}
