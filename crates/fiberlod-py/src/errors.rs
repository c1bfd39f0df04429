//! The library's errors as Python exceptions, worded as `fiberlod` (the
//! command-line tool) prints them, with the command line's flag replaced by
//! the Python argument's name: `-k: K = 0 …` there is `k: K = 0 …` here.
//!
//! - [`fiberlod::Error::Io`] (a file that cannot be read or written)
//!   becomes an `OSError`, or its subclass for the error's kind
//!   (`FileNotFoundError`, `PermissionError`, `IsADirectoryError`, …), with
//!   `errno` set and the CLI's message `"<path>: <reason>"`.
//! - Every other error (a bad argument, a file whose contents are wrong, a
//!   bad texel) becomes a `ValueError`.

use std::path::Path;

use pyo3::exceptions::{
    PyFileExistsError, PyFileNotFoundError, PyIsADirectoryError, PyNotADirectoryError, PyOSError, PyPermissionError,
    PyValueError,
};
use pyo3::prelude::*;

/// A `ValueError` with `msg`.
pub fn value_err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// The `OSError` of an I/O failure on `path`, its message the library's
/// [`fiberlod::Error::Io`] display (`"<path>: <reason>"`, what the CLI
/// prints after `error: `).
pub fn os_err(path: &Path, source: &std::io::Error) -> PyErr {
    use std::io::ErrorKind as K;
    let msg = format!("{}: {source}", path.display());
    let err = match source.kind() {
        K::NotFound => PyFileNotFoundError::new_err(msg),
        K::PermissionDenied => PyPermissionError::new_err(msg),
        K::IsADirectory => PyIsADirectoryError::new_err(msg),
        K::NotADirectory => PyNotADirectoryError::new_err(msg),
        K::AlreadyExists => PyFileExistsError::new_err(msg),
        _ => PyOSError::new_err(msg),
    };
    // Only `errno`: with `filename` or `strerror` set too, OSError's str()
    // would become "[Errno 2] …: 'path'" instead of the command line's message.
    if let Some(code) = source.raw_os_error() {
        Python::attach(|py| {
            // A failure here loses the errno, never the message.
            let _ = err.value(py).setattr("errno", code);
        });
    }
    err
}

/// A library error as a Python exception (module docs). `names` renames the
/// library's parameter names to the Python arguments that set them, as
/// `fiberlod-cli`'s `commands::common::err_opt` renames them to flags.
pub fn to_py(e: fiberlod::Error, names: &[(&str, &str)]) -> PyErr {
    match e {
        fiberlod::Error::Io { path, source } => os_err(&path, &source),
        fiberlod::Error::Param { name, msg } => {
            let name = names.iter().find(|(n, _)| *n == name).map_or(name.as_str(), |(_, arg)| arg);
            value_err(format!("{name}: {msg}"))
        }
        other => value_err(other.to_string()),
    }
}

/// `fiberlod::Result` into `PyResult` through [`to_py`].
pub trait OrPy<T> {
    /// With the library's parameter names as they are.
    fn py(self) -> PyResult<T>;
    /// With parameter names renamed by `names` ([`to_py`]).
    fn py_named(self, names: &[(&str, &str)]) -> PyResult<T>;
}

impl<T> OrPy<T> for fiberlod::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(|e| to_py(e, &[]))
    }

    fn py_named(self, names: &[(&str, &str)]) -> PyResult<T> {
        self.map_err(|e| to_py(e, names))
    }
}
