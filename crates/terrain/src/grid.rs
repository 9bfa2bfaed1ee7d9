//! Raster grids: the ESRI ASCII reader and writer, windows, and resampling.

use std::fmt::Write as _;
use std::path::Path;

use crate::{Cell, Error, GridError, Rect};

/// A raster of values over a regular grid, row-major with row 0 the northern edge (the ESRI ASCII layout).
///
/// Cells without data (`NODATA_value` in the file) are `None`; in a world they are obstacles, not states.
///
/// # Invariants
/// `values.len() == nrows * ncols`, both sizes positive, cell sizes positive and finite (checked by
/// [`Grid::new`] and the reader; the fields are private, so every grid keeps them).
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Number of rows (north to south).
    nrows: usize,
    /// Number of columns (west to east).
    ncols: usize,
    /// Cell width (east-west), in map units: metres for projected grids, degrees for geographic ones.
    cellsize: f64,
    /// Cell height (north-south), in map units. Equal to `cellsize` for files with one `cellsize`; differs
    /// after [`Grid::resample`] to a new aspect ratio (written as the `dx` / `dy` header extension).
    cellsize_y: f64,
    /// X coordinate of the lower-left (south-west) corner of the grid.
    xll: f64,
    /// Y coordinate of the lower-left (south-west) corner of the grid.
    yll: f64,
    /// The values, row-major: `values[row * ncols + col]`, row 0 north.
    values: Vec<Option<f64>>,
    /// The coordinate reference system, when the file names it (GeoTIFF); ESRI ASCII grids carry none.
    crs: Crs,
}

/// The coordinate reference system of a grid's coordinates, as far as the planner needs it: whether they are
/// degrees or a length, and the EPSG code to write into outputs.
///
/// GeoTIFF maps carry it in their GeoKeys ([`crate::geotiff`]); ESRI ASCII grids do not, and
/// [`Grid::is_geographic`] guesses from the numbers.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[non_exhaustive]
pub enum Crs {
    /// Not stated by the file.
    #[default]
    Unknown,
    /// Longitude and latitude in degrees (GeoTIFF model type 2); `epsg` is the GeographicTypeGeoKey when it is
    /// an EPSG code (4326 for WGS 84, 4269 for NAD83).
    Geographic {
        /// The EPSG code of the geographic CRS, if the file gives one.
        epsg: Option<u16>,
    },
    /// Easting and northing in a projection (GeoTIFF model type 1), in units of `metres_per_unit` metres.
    Projected {
        /// The EPSG code of the projected CRS, if the file gives one (32617 for UTM zone 17N).
        epsg: Option<u16>,
        /// The length of one map unit in metres (1 for metres, 0.3048 for feet).
        metres_per_unit: f64,
    },
}

/// Header keys of an ESRI ASCII grid, as they are matched (case-insensitively).
const HEADER_KEYS: &str = "ncols, nrows, xllcorner, xllcenter, yllcorner, yllcenter, cellsize, dx, dy, nodata_value";

impl Grid {
    /// The largest `.asc` file [`Grid::read_asc`] reads: 2 GiB. Larger files are refused before reading.
    pub const MAX_ASC_BYTES: u64 = 2 << 30;

    /// The most cells (`nrows * ncols`) an `.asc` header may declare: 25,000,000, the planner's limit on grid
    /// sizes (`MAX_GRID_CELLS`) too. Larger headers are refused before any allocation.
    pub const MAX_ASC_CELLS: usize = 25_000_000;

    /// A grid with square cells of `cellsize` and its lower-left corner at the origin.
    ///
    /// # Errors
    /// [`Error::Grid`] if a size is zero, `values` does not have `nrows * ncols` entries, or `cellsize` is not
    /// a positive finite number.
    pub fn new(nrows: usize, ncols: usize, cellsize: f64, values: Vec<Option<f64>>) -> Result<Self, Error> {
        if nrows == 0 || ncols == 0 {
            return Err(GridError::Empty { nrows, ncols }.into());
        }
        if values.len() != nrows * ncols {
            return Err(GridError::ValueCount { nrows, ncols, expected: nrows * ncols, found: values.len() }.into());
        }
        if !(cellsize.is_finite() && cellsize > 0.0) {
            return Err(GridError::CellSize { cellsize }.into());
        }
        Ok(Grid { nrows, ncols, cellsize, cellsize_y: cellsize, xll: 0.0, yll: 0.0, values, crs: Crs::Unknown })
    }

    /// A grid from rows of values (`None` = no data), for tests and small examples.
    ///
    /// # Errors
    /// [`Error::Grid`] if the rows are empty or ragged, or `cellsize` is not positive.
    pub fn from_rows(rows: &[Vec<Option<f64>>], cellsize: f64) -> Result<Self, Error> {
        let ncols = rows.first().map_or(0, Vec::len);
        if let Some(r) = rows.iter().position(|r| r.len() != ncols) {
            return Err(GridError::RaggedRow { row: r, found: rows[r].len(), expected: ncols }.into());
        }
        Grid::new(rows.len(), ncols, cellsize, rows.concat())
    }

    /// Number of rows (north to south).
    #[inline]
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns (west to east).
    #[inline]
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Cell width (east-west), in map units: metres for projected grids, degrees for geographic ones.
    #[inline]
    pub fn cellsize(&self) -> f64 {
        self.cellsize
    }

    /// Cell height (north-south), in map units. Equal to [`Grid::cellsize`] for files with one `cellsize`;
    /// differs after [`Grid::resample`] to a new aspect ratio (written as the `dx` / `dy` header extension).
    #[inline]
    pub fn cellsize_y(&self) -> f64 {
        self.cellsize_y
    }

    /// X coordinate of the lower-left (south-west) corner of the grid.
    #[inline]
    pub fn xll(&self) -> f64 {
        self.xll
    }

    /// Y coordinate of the lower-left (south-west) corner of the grid.
    #[inline]
    pub fn yll(&self) -> f64 {
        self.yll
    }

    /// The same grid with its lower-left (south-west) corner at (`xll`, `yll`) (the georeference of a grid
    /// made with [`Grid::new`], which puts it at the origin).
    pub fn with_corner(mut self, xll: f64, yll: f64) -> Self {
        self.xll = xll;
        self.yll = yll;
        self
    }

    /// The same grid with rows `cellsize_y` map units high (cells `cellsize` wide), for rasters whose cells are
    /// not square.
    ///
    /// # Errors
    /// [`Error::Grid`] if `cellsize_y` is not a positive finite number.
    pub fn with_cell_height(mut self, cellsize_y: f64) -> Result<Self, Error> {
        if !(cellsize_y.is_finite() && cellsize_y > 0.0) {
            return Err(GridError::CellSize { cellsize: cellsize_y }.into());
        }
        self.cellsize_y = cellsize_y;
        Ok(self)
    }

    /// The grid's extent in map coordinates: `[west, east, south, north]`.
    pub fn extent(&self) -> [f64; 4] {
        [
            self.xll,
            self.xll + self.ncols as f64 * self.cellsize,
            self.yll,
            self.yll + self.nrows as f64 * self.cellsize_y,
        ]
    }

    /// The cell that contains the point (`x`, `y`) of the map's coordinates, `None` outside the grid. A point on
    /// the edge between two cells is in the one to its east or south (cells are closed on their western and
    /// northern edges); the grid's eastern and southern edges belong to the last column and row.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<Cell> {
        let [w, e, s, n] = self.extent();
        if !(x >= w && x <= e && y >= s && y <= n) {
            return None;
        }
        let col = (((x - self.xll) / self.cellsize).floor() as usize).min(self.ncols - 1);
        let row = (((n - y) / self.cellsize_y).floor() as usize).min(self.nrows - 1);
        Some(Cell::new(row, col))
    }

    /// The rectangle of cells whose centres lie in `x[0] <= x <= x[1]`, `y[0] <= y <= y[1]` (map coordinates),
    /// `None` if no centre does.
    pub fn cells_within(&self, x: [f64; 2], y: [f64; 2]) -> Option<Rect> {
        let cols: Vec<usize> = (0..self.ncols)
            .filter(|&c| (x[0]..=x[1]).contains(&(self.xll + (c as f64 + 0.5) * self.cellsize)))
            .collect();
        let rows: Vec<usize> = (0..self.nrows)
            .filter(|&r| (y[0]..=y[1]).contains(&(self.yll + (self.nrows as f64 - (r as f64 + 0.5)) * self.cellsize_y)))
            .collect();
        match (cols.first(), cols.last(), rows.first(), rows.last()) {
            (Some(&c0), Some(&c1), Some(&r0), Some(&r1)) => Some(Rect::new(r0..r1 + 1, c0..c1 + 1)),
            _ => None,
        }
    }

    /// The coordinate reference system the file states ([`Crs::Unknown`] for ESRI ASCII grids).
    #[inline]
    pub fn crs(&self) -> Crs {
        self.crs
    }

    /// The same grid with its coordinate reference system set.
    pub fn with_crs(mut self, crs: Crs) -> Self {
        self.crs = crs;
        self
    }

    /// Reads an elevation map, GeoTIFF or ESRI ASCII grid, told apart by the file's first bytes (a TIFF
    /// header, `II*\0` or `MM\0*`, or text).
    ///
    /// # Errors
    /// As [`Grid::read_asc`] or [`crate::geotiff::read`].
    pub fn read(path: &Path) -> Result<Self, Error> {
        let mut head = [0u8; 4];
        let n = lcmdp::files::open_bounded(path, u64::MAX)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .map_err(|source| Error::Io { file: path.display().to_string(), source })?;
        if n == 4 && crate::geotiff::is_tiff(&head) { crate::geotiff::read(path) } else { Grid::read_asc(path) }
    }

    /// The values, row-major: `values()[row * ncols + col]` (see [`Grid::index`]), row 0 north; `None` for no
    /// data.
    #[inline]
    pub fn values(&self) -> &[Option<f64>] {
        &self.values
    }

    /// The values, mutable (the size stays fixed, so the grid keeps its invariants).
    #[inline]
    pub fn values_mut(&mut self) -> &mut [Option<f64>] {
        &mut self.values
    }

    /// The index of cell (`row`, `col`) in [`Grid::values`].
    #[inline]
    pub fn index(&self, row: usize, col: usize) -> usize {
        row * self.ncols + col
    }

    /// The value of cell (`row`, `col`); `None` for no data or a cell outside the grid.
    #[inline]
    pub fn get(&self, row: usize, col: usize) -> Option<f64> {
        if row < self.nrows && col < self.ncols { self.values[self.index(row, col)] } else { None }
    }

    /// The smallest and largest value, or `None` if every cell is no-data.
    pub fn min_max(&self) -> Option<(f64, f64)> {
        self.values.iter().flatten().fold(None, |acc, &v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
    }

    /// Whether the coordinates are geographic (degrees): what the file's [`Crs`] says, and for grids without
    /// one (ESRI ASCII) a guess: cells smaller than half a degree and a corner within longitude -180..360 and
    /// latitude -90..90. Worlds can override the cell size in metres.
    pub fn is_geographic(&self) -> bool {
        match self.crs {
            Crs::Geographic { .. } => return true,
            Crs::Projected { .. } => return false,
            Crs::Unknown => {}
        }
        let top = self.yll + self.nrows as f64 * self.cellsize_y;
        self.cellsize < 0.5
            && self.cellsize_y < 0.5
            && (-180.0..=360.0).contains(&self.xll)
            && (-90.0..=90.0).contains(&self.yll)
            && top <= 90.0
    }

    /// The size of a cell on the ground in metres, as (east-west, north-south).
    ///
    /// For geographic grids ([`Grid::is_geographic`]) degrees are converted at the latitude of the grid's
    /// centre with the WGS84 series `111132.92 - 559.82 cos 2φ + 1.175 cos 4φ` metres per degree of latitude
    /// and `111412.84 cos φ - 93.5 cos 3φ` per degree of longitude; the shipped Jacksboro map (3 arc-seconds at
    /// 36.6° N) gets about 74.6 m x 92.5 m. A projected [`Crs`] converts its units to metres; otherwise the
    /// map units are taken to be metres.
    pub fn cell_metres(&self) -> (f64, f64) {
        if let Crs::Projected { metres_per_unit, .. } = self.crs {
            (self.cellsize * metres_per_unit, self.cellsize_y * metres_per_unit)
        } else if self.is_geographic() {
            let phi = (self.yll + 0.5 * self.nrows as f64 * self.cellsize_y).to_radians();
            let per_deg_lat = 111_132.92 - 559.82 * (2.0 * phi).cos() + 1.175 * (4.0 * phi).cos();
            let per_deg_lon = 111_412.84 * phi.cos() - 93.5 * (3.0 * phi).cos();
            (self.cellsize * per_deg_lon, self.cellsize_y * per_deg_lat)
        } else {
            (self.cellsize, self.cellsize_y)
        }
    }

    /// Reads an ESRI ASCII grid (`.asc`) file. See [`Grid::parse_asc`] for the format.
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be read, is not a regular file (a directory, a device, a fifo), is
    /// larger than [`Grid::MAX_ASC_BYTES`] (all refused before reading) or is not UTF-8; [`Error::Asc`] (with file and line) if it is malformed.
    pub fn read_asc(path: &Path) -> Result<Self, Error> {
        let file = path.display().to_string();
        let io_err = |source| Error::Io { file: file.clone(), source };
        let bytes = lcmdp::files::read_bounded(path, Self::MAX_ASC_BYTES).map_err(io_err)?;
        let text = String::from_utf8(bytes)
            .map_err(|_| io_err(std::io::Error::new(std::io::ErrorKind::InvalidData, "the file is not valid UTF-8")))?;
        Grid::parse_asc(&text, &file)
    }

    /// Parses the text of an ESRI ASCII grid; `file` names it in error messages.
    ///
    /// The header is a block of `key value` lines in any order, keys case-insensitive: `ncols`, `nrows`,
    /// `xllcorner` or `xllcenter`, `yllcorner` or `yllcenter`, `cellsize` (or the `dx` and `dy` extension for
    /// rectangular cells), and optionally `NODATA_value`. Then `nrows * ncols` whitespace-separated numbers,
    /// row 0 north, in any number of lines. Values equal to `NODATA_value` become `None`.
    ///
    /// # Errors
    /// [`Error::Asc`] naming the line: an unknown, repeated or missing header key, a bad header value, a value
    /// that is not a finite number, too few or too many values; a header declaring more than
    /// [`Grid::MAX_ASC_CELLS`] cells, or more cells than the text can hold (at least two bytes per value), is
    /// refused at the later of its `ncols` / `nrows` lines before anything of the declared size is allocated.
    pub fn parse_asc(text: &str, file: &str) -> Result<Self, Error> {
        let err = |line: usize, msg: String| Error::Asc { file: file.to_string(), line, msg };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l)).peekable();
        let (mut ncols, mut nrows, mut nodata) = (None, None, None);
        let (mut x, mut y, mut cellsize, mut dx, mut dy) = (None, None, None, None, None);
        let mut last_header_line = 0;
        // The line of the later of `ncols` / `nrows`, named by size errors.
        let mut size_line = 0;
        // Header: lines whose first token is not a number.
        while let Some(&(no, line)) = lines.peek() {
            let mut tokens = line.split_ascii_whitespace();
            let Some(key) = tokens.next() else {
                lines.next();
                continue;
            };
            if key.parse::<f64>().is_ok() {
                break;
            }
            lines.next();
            last_header_line = no;
            let value = tokens.next().ok_or_else(|| err(no, format!("header key '{key}' has no value")))?;
            if let Some(extra) = tokens.next() {
                return Err(err(no, format!("expected 'key value' in the header, found an extra '{extra}'")));
            }
            let number = |what: &str| -> Result<f64, Error> {
                value
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(no, format!("{what}: expected a number, found '{value}'")))
            };
            let positive_int = || -> Result<usize, Error> {
                value
                    .parse::<usize>()
                    .ok()
                    .filter(|&v| v > 0)
                    .ok_or_else(|| err(no, format!("{key}: expected a positive integer, found '{value}'")))
            };
            let positive = |what: &str| -> Result<f64, Error> {
                let v = number(what)?;
                if v > 0.0 {
                    Ok(v)
                } else {
                    Err(err(no, format!("{what}: expected a positive number, found '{value}'")))
                }
            };
            let lower = key.to_ascii_lowercase();
            let slot_filled = match lower.as_str() {
                "ncols" | "nrows" => {
                    size_line = size_line.max(no);
                    let slot = if lower == "ncols" { &mut ncols } else { &mut nrows };
                    slot.replace(positive_int()?).is_some()
                }
                "xllcorner" | "xllcenter" => x.replace((number(key)?, lower == "xllcenter")).is_some(),
                "yllcorner" | "yllcenter" => y.replace((number(key)?, lower == "yllcenter")).is_some(),
                "cellsize" => cellsize.replace(positive(key)?).is_some(),
                "dx" => dx.replace(positive(key)?).is_some(),
                "dy" => dy.replace(positive(key)?).is_some(),
                "nodata_value" => nodata.replace(number(key)?).is_some(),
                _ => return Err(err(no, format!("unknown header key '{key}', expected one of {HEADER_KEYS}"))),
            };
            if slot_filled {
                return Err(err(no, format!("header key '{key}' is given twice")));
            }
        }
        let data_line = lines.peek().map_or(last_header_line + 1, |&(no, _)| no);
        let missing = |k: &str| err(data_line, format!("the header has no '{k}' line (the data starts here)"));
        let ncols = ncols.ok_or_else(|| missing("ncols"))?;
        let nrows = nrows.ok_or_else(|| missing("nrows"))?;
        let (x, x_centre) = x.ok_or_else(|| missing("xllcorner' or 'xllcenter"))?;
        let (y, y_centre) = y.ok_or_else(|| missing("yllcorner' or 'yllcenter"))?;
        let (cw, ch) = match (cellsize, dx, dy) {
            (Some(c), None, None) => (c, c),
            (None, Some(a), Some(b)) => (a, b),
            (None, None, None) => return Err(missing("cellsize")),
            _ => return Err(err(data_line, "give either 'cellsize' or both 'dx' and 'dy', not a mix".into())),
        };
        let xll = if x_centre { x - 0.5 * cw } else { x };
        let yll = if y_centre { y - 0.5 * ch } else { y };

        let cells = (ncols as u128) * (nrows as u128);
        if cells > Self::MAX_ASC_CELLS as u128 {
            return Err(err(
                size_line,
                format!(
                    "ncols x nrows = {ncols} x {nrows} = {cells} cells is more than the limit of {}",
                    Self::MAX_ASC_CELLS
                ),
            ));
        }
        let expected = cells as usize;
        // Each value takes at least two bytes of text (a digit and a separator): a header declaring more cells
        // than that is refused, with the number of values the file does have, before the allocation.
        if expected > text.len() / 2 + 1 {
            let found: usize = lines.clone().map(|(_, l)| l.split_ascii_whitespace().count()).sum();
            return Err(err(
                size_line,
                format!(
                    "the header declares {expected} cells ({nrows} rows x {ncols} columns) but the file has only \
                     {found} values"
                ),
            ));
        }
        let mut values = Vec::with_capacity(expected);
        let mut last_line = data_line;
        for (no, line) in lines {
            last_line = no;
            for token in line.split_ascii_whitespace() {
                let v = token
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(no, format!("expected a number, found '{token}'")))?;
                if values.len() == expected {
                    return Err(err(
                        no,
                        format!("too many values: expected {expected} ({nrows} rows x {ncols} columns), found more"),
                    ));
                }
                values.push(if nodata == Some(v) { None } else { Some(v) });
            }
        }
        if values.len() < expected {
            return Err(err(
                last_line,
                format!("too few values: expected {expected} ({nrows} rows x {ncols} columns), found {}", values.len()),
            ));
        }
        Ok(Grid { nrows, ncols, cellsize: cw, cellsize_y: ch, xll, yll, values, crs: Crs::Unknown })
    }

    /// The grid as ESRI ASCII text: the header (`cellsize`, or `dx` / `dy` if cells are not square), a
    /// `NODATA_value` (-9999, or a value below every datum if -9999 occurs), then one line per row.
    pub fn to_asc_string(&self) -> String {
        let mut nodata = -9999.0;
        if self.values.iter().flatten().any(|&v| v == nodata) {
            nodata = self.min_max().map_or(-9999.0, |(lo, _)| lo.floor() - 1.0);
        }
        let mut s = String::with_capacity(self.values.len() * 6 + 200);
        let _ =
            writeln!(s, "ncols {}\nnrows {}\nxllcorner {}\nyllcorner {}", self.ncols, self.nrows, self.xll, self.yll);
        if self.cellsize == self.cellsize_y {
            let _ = writeln!(s, "cellsize {}", self.cellsize);
        } else {
            let _ = writeln!(s, "dx {}\ndy {}", self.cellsize, self.cellsize_y);
        }
        let _ = writeln!(s, "NODATA_value {nodata}");
        for row in self.values.chunks(self.ncols) {
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    s.push(' ');
                }
                let _ = write!(s, "{}", v.unwrap_or(nodata));
            }
            s.push('\n');
        }
        s
    }

    /// Writes the grid as an ESRI ASCII file (see [`Grid::to_asc_string`]).
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be written.
    pub fn write_asc(&self, path: &Path) -> Result<(), Error> {
        std::fs::write(path, self.to_asc_string())
            .map_err(|source| Error::Io { file: path.display().to_string(), source })
    }

    /// The sub-grid of `nrows x ncols` cells whose north-west cell is (`row0`, `col0`), georeferenced.
    ///
    /// # Errors
    /// [`Error::Grid`] if the window is empty or does not fit in the grid.
    pub fn window(&self, row0: usize, col0: usize, nrows: usize, ncols: usize) -> Result<Grid, Error> {
        if nrows == 0 || ncols == 0 || row0 + nrows > self.nrows || col0 + ncols > self.ncols {
            return Err(
                GridError::Window { row0, col0, nrows, ncols, grid_nrows: self.nrows, grid_ncols: self.ncols }.into()
            );
        }
        let mut values = Vec::with_capacity(nrows * ncols);
        for r in row0..row0 + nrows {
            values.extend_from_slice(&self.values[self.index(r, col0)..self.index(r, col0 + ncols)]);
        }
        Ok(Grid {
            nrows,
            ncols,
            cellsize: self.cellsize,
            cellsize_y: self.cellsize_y,
            xll: self.xll + col0 as f64 * self.cellsize,
            yll: self.yll + (self.nrows - row0 - nrows) as f64 * self.cellsize_y,
            values,
            crs: self.crs,
        })
    }

    /// The same extent at `nrows x ncols` cells: the cell sizes change so the grid covers the same ground.
    ///
    /// Along an axis that shrinks (or keeps its size), a new cell is the area-weighted mean of the old cells it
    /// overlaps (block means for integer factors); along an axis that grows, values are interpolated linearly
    /// between old cell centres (bilinear when both grow; new centres beyond the outermost old centres take
    /// the edge value). No-data: when both axes shrink the mean is over the valid cells only and a new cell is
    /// no-data only if all its cells are; when an axis grows, a new cell is no-data if any cell contributing
    /// to it with positive weight is.
    ///
    /// # Errors
    /// [`Error::Grid`] if a size is zero.
    pub fn resample(&self, nrows: usize, ncols: usize) -> Result<Grid, Error> {
        if nrows == 0 || ncols == 0 {
            return Err(GridError::Resample { nrows, ncols }.into());
        }
        let rows = axis_taps(self.nrows, nrows);
        let cols = axis_taps(self.ncols, ncols);
        let poison = nrows > self.nrows || ncols > self.ncols;
        let mut values = Vec::with_capacity(nrows * ncols);
        for rt in &rows {
            for ct in &cols {
                let (mut sum, mut weight, mut bad) = (0.0, 0.0, false);
                for &(r, wr) in rt {
                    for &(c, wc) in ct {
                        match self.values[r * self.ncols + c] {
                            Some(v) => {
                                sum += wr * wc * v;
                                weight += wr * wc;
                            }
                            None => bad = true,
                        }
                    }
                }
                values.push(if (bad && poison) || weight == 0.0 { None } else { Some(sum / weight) });
            }
        }
        Ok(self.rescaled(nrows, ncols, values))
    }

    /// The same extent at `nrows x ncols` cells by nearest-neighbour sampling (each new cell takes the value of
    /// the old cell under its centre): for rasters of codes, such as region labels, that must not be averaged.
    ///
    /// # Errors
    /// [`Error::Grid`] if a size is zero.
    pub fn resample_nearest(&self, nrows: usize, ncols: usize) -> Result<Grid, Error> {
        if nrows == 0 || ncols == 0 {
            return Err(GridError::Resample { nrows, ncols }.into());
        }
        let mut values = Vec::with_capacity(nrows * ncols);
        for r in 0..nrows {
            let sr = nearest(r, nrows, self.nrows);
            values.extend((0..ncols).map(|c| self.values[sr * self.ncols + nearest(c, ncols, self.ncols)]));
        }
        Ok(self.rescaled(nrows, ncols, values))
    }

    /// The same extent as `self` divided into `nrows x ncols` cells holding `values` (cell sizes rescaled,
    /// corner kept).
    fn rescaled(&self, nrows: usize, ncols: usize, values: Vec<Option<f64>>) -> Grid {
        Grid {
            nrows,
            ncols,
            cellsize: self.cellsize * self.ncols as f64 / ncols as f64,
            cellsize_y: self.cellsize_y * self.nrows as f64 / nrows as f64,
            xll: self.xll,
            yll: self.yll,
            values,
            crs: self.crs,
        }
    }
}

/// The old index under the centre of new cell `i` of `new` cells, on an axis of `old` cells.
fn nearest(i: usize, new: usize, old: usize) -> usize {
    (((i as f64 + 0.5) * old as f64 / new as f64) as usize).min(old - 1)
}

/// For each new cell along an axis of `old` cells resampled to `new`, the old cells and their weights (only
/// positive weights). Shrinking: the overlap lengths of the new cell's span with each old cell. Growing: linear
/// interpolation between the two old centres around the new centre (clamped at the edges).
fn axis_taps(old: usize, new: usize) -> Vec<Vec<(usize, f64)>> {
    let f = old as f64 / new as f64;
    (0..new)
        .map(|j| {
            if new <= old {
                let (a, b) = (j as f64 * f, (j + 1) as f64 * f);
                let first = a.floor() as usize;
                let last = (b.ceil() as usize).min(old);
                (first..last)
                    .map(|i| (i, (b.min((i + 1) as f64) - a.max(i as f64)).max(0.0)))
                    .filter(|&(_, w)| w > 1e-12)
                    .collect()
            } else {
                let x = ((j as f64 + 0.5) * f - 0.5).clamp(0.0, (old - 1) as f64);
                let i = (x.floor() as usize).min(old - 1);
                let t = x - i as f64;
                let mut taps = vec![(i, 1.0 - t)];
                if t > 1e-12 && i + 1 < old {
                    taps.push((i + 1, t));
                }
                taps.retain(|&(_, w)| w > 1e-12);
                taps
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const GOOD: &str = "NCOLS 3\nnrows 2\nxllcenter 10.5\nYLLCORNER 20\ncellsize 1\nnodata_value -1\n\
                        1 2 -1\n4\n5 6\n";

    fn asc_err(text: &str) -> String {
        Grid::parse_asc(text, "map.asc").unwrap_err().to_string()
    }

    /// A 3 x 4 grid of 10 x 5 cells with its south-west corner at (100, 200): columns span x 100-110, ...,
    /// 130-140 and rows y 215-210 (row 0), 210-205, 205-200; centres at x 105, 115, 125, 135 and y 212.5,
    /// 207.5, 202.5.
    #[test]
    fn points_and_ranges_in_map_coordinates() {
        let g = Grid::new(3, 4, 10.0, vec![Some(0.0); 12])
            .unwrap()
            .with_cell_height(5.0)
            .unwrap()
            .with_corner(100.0, 200.0);
        assert_eq!(g.extent(), [100.0, 140.0, 200.0, 215.0]);
        assert_eq!(g.cell_at(105.0, 212.0), Some(Cell::new(0, 0)));
        assert_eq!(g.cell_at(139.9, 200.1), Some(Cell::new(2, 3)));
        // Edges: a cell holds its western and northern edges; the grid's east and south edges are in.
        assert_eq!(g.cell_at(110.0, 210.0), Some(Cell::new(1, 1)));
        assert_eq!(g.cell_at(140.0, 200.0), Some(Cell::new(2, 3)));
        assert_eq!(g.cell_at(99.9, 205.0), None);
        assert_eq!(g.cell_at(120.0, 215.1), None);
        assert_eq!(g.cells_within([115.0, 125.0], [200.0, 210.0]), Some(Rect::new(1..3, 1..3)));
        assert_eq!(g.cells_within([0.0, 1000.0], [0.0, 1000.0]), Some(Rect::new(0..3, 0..4)));
        assert_eq!(g.cells_within([106.0, 114.0], [200.0, 215.0]), None);
    }

    #[test]
    fn reads_a_good_file_with_mixed_case_keys_and_wrapped_rows() {
        let g = Grid::parse_asc(GOOD, "map.asc").unwrap();
        assert_eq!((g.nrows, g.ncols, g.cellsize, g.cellsize_y), (2, 3, 1.0, 1.0));
        // xllcenter 10.5 with cellsize 1: the corner is half a cell west, at 10.
        assert_eq!((g.xll, g.yll), (10.0, 20.0));
        assert_eq!(g.values, vec![Some(1.0), Some(2.0), None, Some(4.0), Some(5.0), Some(6.0)]);
        assert_eq!(g.get(1, 2), Some(6.0));
        assert_eq!(g.get(0, 2), None);
        assert_eq!(g.get(5, 0), None);
    }

    #[test]
    fn header_keys_in_any_order_and_nodata_optional() {
        let g = Grid::parse_asc("cellsize 2\nyllcorner 0\nxllcorner 0\nnrows 1\nncols 2\n7 8", "m").unwrap();
        assert_eq!((g.nrows, g.ncols, g.cellsize), (1, 2, 2.0));
        assert_eq!(g.values, vec![Some(7.0), Some(8.0)]);
    }

    #[test]
    fn each_bad_file_names_its_line() {
        let head = "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n";
        // The brief's example: a non-number on line 9 (header lines 1-5; data: line 6 "1 2", 7 empty, 8 "3",
        // 9 "3 x1").
        assert_eq!(asc_err(&format!("{head}1 2\n\n3\n3 x1\n")), "map.asc:9: expected a number, found 'x1'");
        assert_eq!(
            asc_err(&format!("{head}1 2\n3\n")),
            "map.asc:7: too few values: expected 4 (2 rows x 2 columns), found 3"
        );
        assert_eq!(
            asc_err(&format!("{head}1 2\n3 4\n5\n")),
            "map.asc:8: too many values: expected 4 (2 rows x 2 columns), found more"
        );
        assert_eq!(asc_err(&format!("{head}1 2\nnan 4\n")), "map.asc:7: expected a number, found 'nan'");
        assert_eq!(asc_err("ncols 2\nnrows two\n"), "map.asc:2: nrows: expected a positive integer, found 'two'");
        assert_eq!(asc_err("ncols 0\n"), "map.asc:1: ncols: expected a positive integer, found '0'");
        assert!(asc_err("ncols 2\ncolour 3\n").starts_with("map.asc:2: unknown header key 'colour', expected one of"));
        assert_eq!(asc_err("ncols 2\nNCOLS 2\n"), "map.asc:2: header key 'NCOLS' is given twice");
        assert_eq!(asc_err("ncols 2\nnrows\n"), "map.asc:2: header key 'nrows' has no value");
        assert_eq!(asc_err("ncols 2 3\n"), "map.asc:1: expected 'key value' in the header, found an extra '3'");
        assert_eq!(
            asc_err("ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize -1\n1 2"),
            "map.asc:5: cellsize: expected a positive number, found '-1'"
        );
        assert_eq!(
            asc_err("ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\n1 2\n"),
            "map.asc:5: the header has no 'cellsize' line (the data starts here)"
        );
        assert_eq!(
            asc_err("ncols 2\nnrows 1\nyllcorner 0\ncellsize 1\n1 2\n"),
            "map.asc:5: the header has no 'xllcorner' or 'xllcenter' line (the data starts here)"
        );
        assert_eq!(
            asc_err("ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\ndx 1\n1 2\n"),
            "map.asc:7: give either 'cellsize' or both 'dx' and 'dy', not a mix"
        );
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let e = Grid::read_asc(Path::new("/nonexistent/map.asc")).unwrap_err().to_string();
        assert!(e.starts_with("/nonexistent/map.asc: "), "{e}");
    }

    #[test]
    fn writer_round_trips_including_nodata_and_rectangular_cells() {
        let mut g = Grid::parse_asc(GOOD, "m").unwrap();
        assert_eq!(Grid::parse_asc(&g.to_asc_string(), "m").unwrap(), g);
        // A datum equal to -9999 forces another NODATA value.
        g.values[0] = Some(-9999.0);
        g.cellsize_y = 2.5;
        let text = g.to_asc_string();
        assert!(text.contains("NODATA_value -10000\n") && text.contains("dy 2.5\n"), "{text}");
        let path = std::env::temp_dir().join(format!("terrain-grid-{}.asc", std::process::id()));
        g.write_asc(&path).unwrap();
        assert_eq!(Grid::read_asc(&path).unwrap(), g);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn window_cuts_and_georeferences() {
        let g = Grid::from_rows(&[vec![Some(1.0), Some(2.0), Some(3.0)], vec![Some(4.0), Some(5.0), Some(6.0)]], 10.0)
            .unwrap();
        let w = g.window(1, 1, 1, 2).unwrap();
        assert_eq!(w.values, vec![Some(5.0), Some(6.0)]);
        // One column east of the corner, and the window's south edge is the grid's south edge.
        assert_eq!((w.xll, w.yll), (10.0, 0.0));
        let w = g.window(0, 0, 1, 1).unwrap();
        assert_eq!((w.xll, w.yll, w.values[0]), (0.0, 10.0, Some(1.0)));
        assert!(g.window(1, 0, 2, 1).is_err());
        assert!(g.window(0, 0, 0, 1).is_err());
    }

    #[test]
    fn shrink_4x4_to_2x2_block_means() {
        // Values 1..16 row-major; each 2x2 block mean by hand: (1+2+5+6)/4 = 3.5, (3+4+7+8)/4 = 5.5,
        // (9+10+13+14)/4 = 11.5, (11+12+15+16)/4 = 13.5.
        let g = Grid::new(4, 4, 90.0, (1..=16).map(|v| Some(v as f64)).collect()).unwrap();
        let s = g.resample(2, 2).unwrap();
        assert_eq!(s.values, vec![Some(3.5), Some(5.5), Some(11.5), Some(13.5)]);
        assert_eq!((s.cellsize, s.cellsize_y), (180.0, 180.0));
        // With NODATA: a block with one hole averages the other three, (2+5+6)/3; an all-hole block stays hole.
        let mut h = g.clone();
        h.values[0] = None;
        for i in [10, 11, 14, 15] {
            h.values[i] = None;
        }
        let s = h.resample(2, 2).unwrap();
        assert_eq!(s.values, vec![Some(13.0 / 3.0), Some(5.5), Some(11.5), None]);
    }

    #[test]
    fn shrink_by_a_non_integer_factor_uses_overlap_weights() {
        // 3 cells [0, 3, 6] to 2: new cell 0 spans old [0, 1.5): (1*0 + 0.5*3)/1.5 = 1; cell 1: (0.5*3 + 6)/1.5 = 5.
        let g = Grid::new(1, 3, 1.0, vec![Some(0.0), Some(3.0), Some(6.0)]).unwrap();
        let s = g.resample(1, 2).unwrap();
        assert_eq!(s.values, vec![Some(1.0), Some(5.0)]);
        assert_eq!(s.cellsize, 1.5);
    }

    #[test]
    fn grow_2x2_to_3x3_bilinear() {
        // New centres at old coordinates -1/6, 1/2, 7/6 on each axis: clamped to the edges, the middle halfway.
        // [[a,b],[c,d]] = [[0,10],[20,40]]: corners stay, edge midpoints are means of two, the centre is the
        // mean of all four, (0+10+20+40)/4 = 17.5.
        let g = Grid::from_rows(&[vec![Some(0.0), Some(10.0)], vec![Some(20.0), Some(40.0)]], 3.0).unwrap();
        let s = g.resample(3, 3).unwrap();
        let v: Vec<f64> = s.values.iter().map(|v| v.unwrap()).collect();
        assert_eq!(v, vec![0.0, 5.0, 10.0, 10.0, 17.5, 25.0, 20.0, 30.0, 40.0]);
        assert_eq!(s.cellsize, 2.0);
        // A hole at a poisons the four new cells whose taps include a (top-left 2x2 block of the 3x3).
        let mut h = g.clone();
        h.values[0] = None;
        let s = h.resample(3, 3).unwrap();
        let holes: Vec<bool> = s.values.iter().map(Option::is_none).collect();
        assert_eq!(holes, vec![true, true, false, true, true, false, false, false, false]);
    }

    #[test]
    fn nearest_resampling_keeps_codes() {
        let g = Grid::from_rows(&[vec![Some(1.0), Some(2.0)], vec![Some(3.0), None]], 1.0).unwrap();
        let s = g.resample_nearest(4, 4).unwrap();
        assert_eq!(s.get(0, 0), Some(1.0));
        assert_eq!(s.get(1, 3), Some(2.0));
        assert_eq!(s.get(3, 0), Some(3.0));
        assert_eq!(s.get(3, 3), None);
        assert_eq!(s.resample_nearest(2, 2).unwrap(), Grid { cellsize: 1.0, cellsize_y: 1.0, ..g });
    }

    #[test]
    fn geographic_cell_size_in_metres() {
        // The shipped map's header: 3 arc-seconds at 36.45..36.73 N. At the centre latitude (36.59 deg) the
        // WGS84 series give about 110971 m per degree of latitude and 89485 m per degree of longitude, so
        // 0.000833.. deg is about 74.57 m east-west and 92.48 m north-south.
        let mut g = Grid::new(344, 403, 0.000_833_333_333_333_3, vec![Some(0.0); 344 * 403]).unwrap();
        g.xll = -84.41375;
        g.yll = 36.44625;
        assert!(g.is_geographic());
        let (dx, dy) = g.cell_metres();
        assert!((dx - 74.57).abs() < 0.05 && (dy - 92.48).abs() < 0.05, "{dx} {dy}");
        g.xll = 500_000.0;
        assert!(!g.is_geographic());
        assert_eq!(g.cell_metres(), (g.cellsize, g.cellsize));
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 20), ..ProptestConfig::default() })]
        /// Shrinking preserves the mean of a hole-free grid when the factors divide exactly, and never leaves
        /// the old range; growing stays within the old range too.
        #[test]
        fn resampling_stays_in_range(r in 1usize..7, c in 1usize..7, fr in 1usize..4, fc in 1usize..4,
                                     seed in proptest::collection::vec(0.0f64..100.0, 49..50)) {
            let (nr, nc) = (r * fr, c * fc);
            let g = Grid::new(nr, nc, 1.0, (0..nr * nc).map(|i| Some(seed[i % 49])).collect()).unwrap();
            let (lo, hi) = g.min_max().unwrap();
            let s = g.resample(r, c).unwrap();
            let mean = |g: &Grid| g.values.iter().flatten().sum::<f64>() / g.values.len() as f64;
            prop_assert!((mean(&s) - mean(&g)).abs() < 1e-9);
            let up = g.resample(nr + 3, nc + 2).unwrap();
            for v in s.values.iter().chain(&up.values).flatten() {
                prop_assert!(*v >= lo - 1e-9 && *v <= hi + 1e-9);
            }
        }
    }
}
