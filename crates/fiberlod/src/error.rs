//! The one error type of the core. Every variant names the file, field or
//! texel at fault, so the CLI can print it as a single line.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file exists but is not in a format (or layout) we can read.
    #[error("{path}: {msg}")]
    Format { path: PathBuf, msg: String },
    /// One texel of a tangent map is unusable.
    #[error("{path}: texel ({x}, {y}): {msg}")]
    Texel { path: PathBuf, x: u32, y: u32, msg: String },
    /// A parameter given by the caller is out of range.
    #[error("{name}: {msg}")]
    Param { name: String, msg: String },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    pub fn format(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Format { path: path.into(), msg: msg.into() }
    }
    pub fn param(name: impl Into<String>, msg: impl Into<String>) -> Self {
        Error::Param { name: name.into(), msg: msg.into() }
    }
}
