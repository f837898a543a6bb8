//! The library's error type: every failure names the file (or parameter) and what is wrong.

use std::path::{Path, PathBuf};

/// Everything that can go wrong in gabornorm, each variant carrying enough context to print
/// one self-explanatory line.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A mesh file is malformed or uses a feature gabornorm does not support.
    #[error("{}: {reason}", path.display())]
    Mesh { path: PathBuf, reason: String },
    /// An image (PSD, LUT strip, PNG output) could not be decoded, encoded or used.
    #[error("{}: {reason}", path.display())]
    Image { path: PathBuf, reason: String },
    /// A parameter is out of its valid range or inconsistent with the others.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// No usable GPU adapter, a missing capability, or a failed GPU operation.
    #[error("GPU: {0}")]
    Gpu(String),
}

impl Error {
    /// A mesh error for `path` with a human-readable `reason`.
    pub fn mesh(path: &Path, reason: impl Into<String>) -> Self {
        Error::Mesh {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// An image error for `path` with a human-readable `reason`.
    pub fn image(path: &Path, reason: impl Into<String>) -> Self {
        Error::Image {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// An invalid-parameter error.
    pub fn param(reason: impl Into<String>) -> Self {
        Error::InvalidParameter(reason.into())
    }
}

/// Result alias used across the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
