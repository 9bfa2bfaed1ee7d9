//! The crate's error type.

/// What can go wrong when drawing a figure.
///
/// Messages are lowercase and name the figure file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Drawing or writing a figure failed, or its data cannot be drawn (a point outside the grid, a value
    /// that is not finite).
    #[error("figure {file}: {msg}")]
    Plot {
        /// The figure file.
        file: String,
        /// What went wrong.
        msg: String,
    },
    /// Reading back or rewriting a written figure failed.
    #[error("{file}: {source}")]
    Io {
        /// The file name.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}
