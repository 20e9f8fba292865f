//! Errors of every public operation. Each says what was expected and, for streams, where.

use std::path::PathBuf;

/// Result alias for hymesh operations.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong when reading, encoding or decoding.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// An input mesh or animation file is malformed.
    #[error("{path}: {message}")]
    BadInput { path: PathBuf, message: String },
    /// The animation handed to the encoder is inconsistent.
    #[error("invalid animation: {0}")]
    InvalidAnimation(String),
    /// The threshold is not a positive finite distance.
    #[error("invalid threshold: {0}")]
    InvalidThreshold(String),
    /// The threshold is finer than float32 can represent at the data's magnitude.
    #[error(
        "max error {max_error:e} is finer than float32 resolves at coordinates of magnitude {magnitude:e}; \
         use a max error of at least {min_max_error:e}"
    )]
    ThresholdTooFine { max_error: f64, magnitude: f64, min_max_error: f64 },
    /// The data moves too far for the lattice at this threshold.
    #[error("frame {frame}: coordinates span more than 2^28 lattice units (threshold {max_error:e}); use a coarser max error")]
    RangeTooLarge { frame: usize, max_error: f64 },
    /// A `.hym` stream is malformed, truncated or damaged.
    #[error("corrupt stream at byte {offset}{}: {message}", frame.map(|f| format!(" (frame {f})")).unwrap_or_default())]
    Corrupt { offset: u64, frame: Option<usize>, message: String },
    /// The stream is valid but of a version or feature this build does not know.
    #[error("unsupported stream: {0}")]
    Unsupported(String),
    /// The requested device is not available.
    #[error("device: {0}")]
    Device(String),
    /// A request outside what the stream holds.
    #[error("{0}")]
    OutOfRange(String),
    /// Decoding the stream would take more memory than the limit allows
    /// ([`crate::DecodeOptions::max_memory`]); a small forged file can claim millions of vertices.
    #[error(
        "decoding this stream needs about {} MiB ({what}), more than the limit of {} MiB; \
         raise the limit (--max-memory) if the stream is trusted",
        needed.div_ceil(1 << 20), limit >> 20
    )]
    MemoryLimit { needed: u64, limit: u64, what: String },
}

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    pub(crate) fn bad_input(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::BadInput { path: path.into(), message: message.into() }
    }
    pub(crate) fn corrupt(offset: u64, frame: Option<usize>, message: impl Into<String>) -> Self {
        Error::Corrupt { offset, frame, message: message.into() }
    }
}
