//! The crate's error types.

use std::fmt;

use crate::{Cell, Rect};

/// What can go wrong when reading a grid or building a world.
///
/// Messages are lowercase, name the place (file and line, cell, config field) and say what was expected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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
    /// A GeoJSON file of regions is malformed (the message names the feature and what was expected).
    #[error("{file}: {msg}")]
    GeoJson {
        /// The file name.
        file: String,
        /// What was wrong, where, and what was expected.
        msg: String,
    },
    /// A GeoTIFF map cannot be read: not a TIFF, an unsupported layout, no georeference, bad samples (the
    /// message says what and what was expected).
    #[error("{file}: {msg}")]
    GeoTiff {
        /// The file name.
        file: String,
        /// What was wrong and what was expected.
        msg: String,
    },
    /// A grid operation was given impossible arguments (a window outside the grid, a size of zero...).
    #[error("grid: {0}")]
    Grid(#[from] GridError),
    /// The world configuration is invalid (a start cell on an obstacle, a region outside the grid...).
    #[error("world config: {0}")]
    Config(#[from] ConfigError),
    /// The model built from the world failed validation (for example no goal reachable from the start).
    #[error("world model: {0}")]
    Model(#[from] lcmdp::Error),
}

/// Impossible arguments to a grid constructor or operation ([`Error::Grid`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// A grid with no row or no column.
    #[error("a grid needs at least one row and column, got {nrows} x {ncols}")]
    Empty {
        /// The rows asked for.
        nrows: usize,
        /// The columns asked for.
        ncols: usize,
    },
    /// The number of values is not `nrows * ncols`.
    #[error("{found} values for a {nrows} x {ncols} grid, expected {expected}")]
    ValueCount {
        /// Rows of the grid.
        nrows: usize,
        /// Columns of the grid.
        ncols: usize,
        /// `nrows * ncols`.
        expected: usize,
        /// The number of values given.
        found: usize,
    },
    /// A cell size that is not a positive finite number.
    #[error("cellsize is {cellsize}, expected a positive number")]
    CellSize {
        /// The cell size given.
        cellsize: f64,
    },
    /// A row of [`crate::Grid::from_rows`] whose length differs from the first row's.
    #[error("row {row} has {found} values, expected {expected}")]
    RaggedRow {
        /// The row (0-based).
        row: usize,
        /// Its number of values.
        found: usize,
        /// The first row's number of values.
        expected: usize,
    },
    /// A [`crate::Grid::window`] that is empty or does not fit in the grid.
    #[error(
        "window of {nrows} x {ncols} cells at row {row0}, column {col0} does not fit in the {grid_nrows} x \
         {grid_ncols} grid"
    )]
    Window {
        /// The window's first row.
        row0: usize,
        /// The window's first column.
        col0: usize,
        /// The window's rows.
        nrows: usize,
        /// The window's columns.
        ncols: usize,
        /// Rows of the grid.
        grid_nrows: usize,
        /// Columns of the grid.
        grid_ncols: usize,
    },
    /// Resampling to zero rows or columns.
    #[error("cannot resample to {nrows} x {ncols} cells")]
    Resample {
        /// The rows asked for.
        nrows: usize,
        /// The columns asked for.
        ncols: usize,
    },
}

/// Which letter of a region map an [`ConfigError::Letter`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LetterSource {
    /// [`crate::Regions::default_letter`].
    Default,
    /// The letter of a code of the [`crate::LabelRaster`].
    RasterCode(i64),
    /// The letter of the region rectangle with this index in [`crate::Regions::rects`].
    Region(usize),
    /// The letter of the polygon with this index in [`crate::Regions::polygons`].
    Polygon(usize),
}

impl fmt::Display for LetterSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LetterSource::Default => f.write_str("the default region letter"),
            LetterSource::RasterCode(code) => write!(f, "the letter of raster code {code}"),
            LetterSource::Region(k) => write!(f, "the letter of region rectangle {k}"),
            LetterSource::Polygon(k) => write!(f, "the letter of region polygon {k}"),
        }
    }
}

/// Which rectangle of a world config a [`ConfigError::Rect`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RectSource {
    /// [`crate::WorldConfig::goal`].
    Goal,
    /// A region rectangle of [`crate::Regions::rects`].
    Region {
        /// Its index in the list.
        index: usize,
        /// Its letter.
        letter: char,
    },
}

impl fmt::Display for RectSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RectSource::Goal => f.write_str("the goal rectangle"),
            RectSource::Region { index, letter } => write!(f, "region rectangle {index} ('{letter}')"),
        }
    }
}

/// An invalid world configuration ([`Error::Config`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A region letter that is not an ASCII letter.
    #[error("{what} is '{found}', expected an ASCII letter (A-Z, a-z)")]
    Letter {
        /// Which letter.
        what: LetterSource,
        /// The character given.
        found: char,
    },
    /// A rectangle that is empty or leaves the grid.
    #[error(
        "{what} covers rows {:?} and columns {:?}, expected a non-empty rectangle inside the {nrows} x {ncols} grid",
        .rect.rows, .rect.cols
    )]
    Rect {
        /// Which rectangle.
        what: RectSource,
        /// The rectangle given.
        rect: Rect,
        /// Rows of the grid.
        nrows: usize,
        /// Columns of the grid.
        ncols: usize,
    },
    /// A label raster whose size differs from the terrain's.
    #[error("the label raster has {} x {} cells, expected {} x {} like the terrain", .found.0, .found.1, .expected.0, .expected.1)]
    RasterSize {
        /// The raster's (rows, columns).
        found: (usize, usize),
        /// The terrain's (rows, columns).
        expected: (usize, usize),
    },
    /// A label raster cell holding a value that is not one of the codes.
    #[error("label raster cell (row {}, column {}) holds {value}, expected one of the codes {codes:?}", .cell.row, .cell.col)]
    RasterCode {
        /// The cell.
        cell: Cell,
        /// The value it holds.
        value: f64,
        /// The codes known.
        codes: Vec<i64>,
    },
    /// A region polygon that labels no cell: it lies outside the map, or between its cells' centres.
    #[error(
        "{origin} (region '{letter}') covers no cell centre of the {nrows} x {ncols} grid, which spans x {} to {} \
         and y {} to {}: a polygon must be in the map's coordinates and contain the centre of a cell",
        .extent[0], .extent[1], .extent[2], .extent[3]
    )]
    PolygonEmpty {
        /// The polygon: file and feature.
        origin: String,
        /// Its letter.
        letter: char,
        /// Rows of the grid.
        nrows: usize,
        /// Columns of the grid.
        ncols: usize,
        /// The grid's extent: x from, x to, y from, y to (boxed: the error stays small).
        extent: Box<[f64; 4]>,
    },
    /// Region polygons given for a grid without its georeference ([`crate::Regions::assign`]).
    #[error("region polygons need the map's coordinates: assign them on the grid (Regions::assign_on)")]
    PolygonsWithoutMap,
    /// A parameter of the [`crate::RiskModel`] out of range.
    #[error("risk model: {field} is {}, expected {expected}", short(*.value))]
    RiskModel {
        /// The parameter's name (`p_min`, `p_max`, `gain`, `risk_scale`).
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range expected.
        expected: &'static str,
    },
    /// A cell size in metres that is not positive and finite.
    #[error("cell size is {dx} m x {dy} m, expected positive numbers")]
    CellSize {
        /// East-west size.
        dx: f64,
        /// North-south size.
        dy: f64,
    },
    /// The start cell is outside the grid.
    #[error("start cell (row {}, column {}) is outside the {nrows} x {ncols} grid", .start.row, .start.col)]
    StartOutside {
        /// The start cell.
        start: Cell,
        /// Rows of the grid.
        nrows: usize,
        /// Columns of the grid.
        ncols: usize,
    },
    /// The start cell has no data.
    #[error("start cell (row {}, column {}) is an obstacle (no data)", .start.row, .start.col)]
    StartObstacle {
        /// The start cell.
        start: Cell,
    },
    /// The start cell has no usable 4-neighbour.
    #[error("start cell (row {}, column {}) is isolated (no usable 4-neighbour)", .start.row, .start.col)]
    StartIsolated {
        /// The start cell.
        start: Cell,
    },
    /// Every cell of the goal rectangle is an obstacle.
    #[error(
        "the goal rectangle (rows {:?}, columns {:?}) has no usable cell: all are obstacles",
        .goal.rows, .goal.cols
    )]
    GoalUnusable {
        /// The goal rectangle.
        goal: Rect,
    },
    /// No goal cell can be reached from the start.
    #[error(
        "no goal cell is reachable from the start cell (row {}, column {}): obstacles cut it off",
        .start.row, .start.col
    )]
    GoalUnreachable {
        /// The start cell.
        start: Cell,
    },
}

/// A number as a person reads it: in full when moderate, in scientific notation when huge or tiny (`1e308`,
/// not its 309 digits).
fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e15).contains(&v.abs()) { format!("{v:e}") } else { format!("{v}") }
}
