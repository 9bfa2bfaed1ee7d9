//! The crate's one error type.

/// What can go wrong when reading a grid, building a world or drawing a figure.
///
/// Messages are lowercase, name the place (file and line, cell, config field) and say what was expected.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An ESRI ASCII grid could not be parsed.
    #[error("{file}:{line}: {msg}")]
    Asc {
        /// The file name (or the name given to [`crate::Grid::parse_asc`]).
        file: String,
        /// The 1-based line number.
        line: usize,
        /// What was wrong and what was expected.
        msg: String,
    },
    /// Reading or writing a file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file name.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A grid operation was given impossible arguments (a window outside the grid, a size of zero...).
    #[error("grid: {0}")]
    Grid(String),
    /// The world configuration is invalid (a start cell on an obstacle, a region outside the grid...).
    #[error("world config: {0}")]
    Config(String),
    /// The model built from the world failed validation (for example no goal reachable from the start).
    #[error("world model: {0}")]
    Model(#[from] lcmdp::Error),
    /// Drawing or writing a figure failed.
    #[error("figure {file}: {msg}")]
    Plot {
        /// The figure file.
        file: String,
        /// What went wrong.
        msg: String,
    },
}
