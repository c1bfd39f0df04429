//! The one error type of the library. Every variant names the file, field
//! or texel at fault, so that a command-line tool can print it as a single
//! line.

use std::path::PathBuf;

/// What went wrong, with the file, field or texel at fault.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file exists but is not in a format (or layout) we can read.
    #[error("{path}: {msg}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// One texel of a tangent map is unusable.
    #[error("{path}: texel ({x}, {y}): {msg}")]
    Texel {
        /// The map's file (`<memory>` for a map built in memory).
        path: PathBuf,
        /// The texel's column.
        x: u32,
        /// The texel's row.
        y: u32,
        /// What is wrong with it.
        msg: String,
    },
    /// A parameter given by the caller is out of range.
    #[error("{name}: {msg}")]
    Param {
        /// The parameter.
        name: String,
        /// What is wrong with it.
        msg: String,
    },
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }

    /// A format error in `path`.
    pub fn format(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Format { path: path.into(), msg: msg.into() }
    }

    /// A parameter error naming `name`.
    pub fn param(name: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Param { name: name.into(), msg: msg.into() }
    }
}
