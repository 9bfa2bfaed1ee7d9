//! Region labels: which letter (A, B, C, D, ...) each cell carries.

use std::ops::Range;

use crate::geojson::{Georef, PolygonRegion};
use crate::{ConfigError, Error, Grid, LetterSource, RectSource};

/// A cell of a grid: row 0 is north, column 0 west.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cell {
    /// Row, from the north edge.
    pub row: usize,
    /// Column, from the west edge.
    pub col: usize,
}

impl Cell {
    /// The cell at (`row`, `col`).
    pub const fn new(row: usize, col: usize) -> Self {
        Cell { row, col }
    }

    /// The corresponding cell of the same terrain resampled from `from` = (rows, cols) to `to`: the new cell
    /// under this cell's centre.
    pub fn rescale(self, from: (usize, usize), to: (usize, usize)) -> Cell {
        let map = |i: usize, a: usize, b: usize| (((i as f64 + 0.5) * b as f64 / a as f64) as usize).min(b - 1);
        Cell { row: map(self.row, from.0, to.0), col: map(self.col, from.1, to.1) }
    }
}

/// A rectangle of cells: rows `rows.start..rows.end` and columns `cols.start..cols.end` (half-open).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Rect {
    /// The rows covered, half-open.
    pub rows: Range<usize>,
    /// The columns covered, half-open.
    pub cols: Range<usize>,
}

impl Rect {
    /// The rectangle of rows `rows` and columns `cols`.
    pub const fn new(rows: Range<usize>, cols: Range<usize>) -> Self {
        Rect { rows, cols }
    }

    /// The rectangle of the single cell `c`.
    pub const fn cell(c: Cell) -> Self {
        Rect { rows: c.row..c.row + 1, cols: c.col..c.col + 1 }
    }

    /// Whether cell (`row`, `col`) is inside.
    #[inline]
    pub fn contains(&self, row: usize, col: usize) -> bool {
        self.rows.contains(&row) && self.cols.contains(&col)
    }

    /// The number of cells covered.
    pub fn len(&self) -> usize {
        self.rows.len() * self.cols.len()
    }

    /// Whether the rectangle covers no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The same part of the terrain after resampling from `from` = (rows, cols) to `to`: edges are scaled and
    /// rounded, and a non-empty rectangle stays at least one cell wide and tall.
    pub fn rescale(&self, from: (usize, usize), to: (usize, usize)) -> Rect {
        let axis = |r: &Range<usize>, a: usize, b: usize| {
            let s = |i: usize| ((i as f64 * b as f64 / a as f64).round() as usize).min(b);
            let (lo, hi) = (s(r.start), s(r.end));
            let lo = if r.is_empty() { lo } else { lo.min(b - 1) };
            lo..if r.is_empty() { lo } else { hi.max(lo + 1) }
        };
        Rect { rows: axis(&self.rows, from.0, to.0), cols: axis(&self.cols, from.1, to.1) }
    }

    /// Checks that the rectangle is non-empty and inside a `nrows x ncols` grid; `what` names it in the error.
    pub(crate) fn check(&self, nrows: usize, ncols: usize, what: RectSource) -> Result<(), Error> {
        if self.is_empty() || self.rows.end > nrows || self.cols.end > ncols {
            return Err(ConfigError::Rect { what, rect: self.clone(), nrows, ncols }.into());
        }
        Ok(())
    }
}

/// A rectangle that labels its cells with a region letter.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// The region's letter (an ASCII letter: it becomes the atomic proposition of the same name).
    pub letter: char,
    /// The cells it covers.
    pub rect: Rect,
}

/// A raster of integer codes (an `.asc` grid the size of the world) and the letter of each code.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelRaster {
    /// The codes; no-data cells get the default letter.
    pub grid: Grid,
    /// The letter of each code, e.g. `[(1, 'A'), (2, 'B')]`.
    pub codes: Vec<(i64, char)>,
}

/// The region map: a default letter, optionally a label raster on top of it, then rectangles on top of that.
///
/// Precedence, lowest first: the default letter, the raster's letter (where it has data), then the
/// rectangles in list order: **when rectangles overlap, the later one wins**.
#[derive(Clone, Debug, PartialEq)]
pub struct Regions {
    /// The letter of cells in no region. Default `'A'`.
    pub default_letter: char,
    /// A raster of codes covering the whole grid, if any.
    pub raster: Option<LabelRaster>,
    /// Polygons in the map's coordinates ([`crate::geojson::read_regions`]), later ones on top, each
    /// labelling the cells whose centres it contains; above the raster, below the rectangles.
    pub polygons: Vec<PolygonRegion>,
    /// Rectangles, later ones on top.
    pub rects: Vec<Region>,
}

impl Default for Regions {
    fn default() -> Self {
        Regions { default_letter: 'A', raster: None, polygons: Vec::new(), rects: Vec::new() }
    }
}

fn check_letter(c: char, what: LetterSource) -> Result<u8, Error> {
    if c.is_ascii_alphabetic() { Ok(c as u8) } else { Err(ConfigError::Letter { what, found: c }.into()) }
}

impl Regions {
    /// The letter (an ASCII byte) of every cell of a `nrows x ncols` grid, row-major.
    ///
    /// # Errors
    /// [`Error::Config`] if a letter is not an ASCII letter, a rectangle is empty or leaves the grid, the
    /// raster has another size, or a raster cell holds a code that is not an integer or not in `codes`.
    pub fn assign(&self, nrows: usize, ncols: usize) -> Result<Vec<u8>, Error> {
        if !self.polygons.is_empty() {
            return Err(ConfigError::PolygonsWithoutMap.into());
        }
        self.assign_impl(nrows, ncols, None)
    }

    /// The letter of every cell of `grid` (row-major), the polygons placed by the grid's georeference.
    ///
    /// # Errors
    /// As [`Regions::assign`]; a polygon that contains no cell's centre.
    pub fn assign_on(&self, grid: &Grid) -> Result<Vec<u8>, Error> {
        self.assign_impl(grid.nrows(), grid.ncols(), Some(grid))
    }

    fn assign_impl(&self, nrows: usize, ncols: usize, grid: Option<&Grid>) -> Result<Vec<u8>, Error> {
        let default = check_letter(self.default_letter, LetterSource::Default)?;
        let mut letters = vec![default; nrows * ncols];
        if let Some(raster) = &self.raster {
            let g = &raster.grid;
            if (g.nrows(), g.ncols()) != (nrows, ncols) {
                return Err(ConfigError::RasterSize { found: (g.nrows(), g.ncols()), expected: (nrows, ncols) }.into());
            }
            let mut table: Vec<(i64, u8)> = Vec::with_capacity(raster.codes.len());
            for &(code, letter) in &raster.codes {
                table.push((code, check_letter(letter, LetterSource::RasterCode(code))?));
            }
            for (i, v) in g.values().iter().enumerate() {
                let Some(v) = *v else { continue };
                let (row, col) = (i / ncols, i % ncols);
                let letter = (v.fract() == 0.0)
                    .then(|| table.iter().find(|&&(c, _)| c as f64 == v))
                    .flatten()
                    .ok_or_else(|| {
                        let codes: Vec<i64> = table.iter().map(|&(c, _)| c).collect();
                        Error::from(ConfigError::RasterCode { cell: Cell::new(row, col), value: v, codes })
                    })?;
                letters[i] = letter.1;
            }
        }
        if let Some(grid) = grid {
            let g = Georef::of(grid);
            for (k, p) in self.polygons.iter().enumerate() {
                let letter = check_letter(p.letter, LetterSource::Polygon(k))?;
                if p.fill(letter, &g, &mut letters) == 0 {
                    let (x0, y0) = (grid.xll(), grid.yll());
                    let (x1, y1) = (x0 + ncols as f64 * grid.cellsize(), y0 + nrows as f64 * grid.cellsize_y());
                    return Err(ConfigError::PolygonEmpty {
                        origin: p.source.clone(),
                        letter: p.letter,
                        nrows,
                        ncols,
                        extent: Box::new([x0, x1, y0, y1]),
                    }
                    .into());
                }
            }
        }
        for (k, region) in self.rects.iter().enumerate() {
            let letter = check_letter(region.letter, LetterSource::Region(k))?;
            region.rect.check(nrows, ncols, RectSource::Region { index: k, letter: region.letter })?;
            for r in region.rect.rows.clone() {
                letters[r * ncols + region.rect.cols.start..r * ncols + region.rect.cols.end].fill(letter);
            }
        }
        Ok(letters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(letter: char, rows: Range<usize>, cols: Range<usize>) -> Region {
        Region { letter, rect: Rect::new(rows, cols) }
    }

    #[test]
    fn default_then_rectangles_later_wins() {
        // 3 x 4 grid, default C; B covers rows 0-1 x cols 0-1, D covers row 1 x cols 1-3 and wins on (1, 1).
        let regions = Regions {
            default_letter: 'C',
            raster: None,
            polygons: Vec::new(),
            rects: vec![region('B', 0..2, 0..2), region('D', 1..2, 1..4)],
        };
        let got = String::from_utf8(regions.assign(3, 4).unwrap()).unwrap();
        assert_eq!(got, "BBCC\nBDDD\nCCCC".replace('\n', ""));
    }

    #[test]
    fn raster_codes_under_rectangles() {
        // Raster 2 x 2 with codes 1 2 / no-data 2; rectangle A on (1, 1) overrides the raster.
        let grid = Grid::from_rows(&[vec![Some(1.0), Some(2.0)], vec![None, Some(2.0)]], 1.0).unwrap();
        let regions = Regions {
            default_letter: 'D',
            raster: Some(LabelRaster { grid, codes: vec![(1, 'B'), (2, 'C')] }),
            polygons: Vec::new(),
            rects: vec![region('A', 1..2, 1..2)],
        };
        assert_eq!(regions.assign(2, 2).unwrap(), b"BCDA".to_vec());
    }

    #[test]
    fn bad_regions_are_named() {
        let grid = Grid::from_rows(&[vec![Some(1.0), Some(7.0)]], 1.0).unwrap();
        let r = Regions { raster: Some(LabelRaster { grid, codes: vec![(1, 'B')] }), ..Default::default() };
        assert_eq!(
            r.assign(1, 2).unwrap_err().to_string(),
            "world config: label raster cell (row 0, column 1) holds 7, expected one of the codes [1]"
        );
        assert!(r.assign(2, 2).unwrap_err().to_string().contains("has 1 x 2 cells, expected 2 x 2"));
        let r = Regions { rects: vec![region('B', 0..3, 0..1)], ..Default::default() };
        assert_eq!(
            r.assign(2, 2).unwrap_err().to_string(),
            "world config: region rectangle 0 ('B') covers rows 0..3 and columns 0..1, expected a non-empty \
             rectangle inside the 2 x 2 grid"
        );
        let r = Regions { rects: vec![region('1', 0..1, 0..1)], ..Default::default() };
        assert!(r.assign(2, 2).unwrap_err().to_string().contains("rectangle 0 is '1', expected an ASCII letter"));
        let r = Regions { default_letter: 'é', ..Default::default() };
        assert!(r.assign(1, 1).is_err());
    }

    #[test]
    fn rescaling_cells_and_rects() {
        // 50 x 51 to 100 x 102: everything doubles; the centre of (49, 0) maps to (99, 1), inside cell (99, 1).
        assert_eq!(Cell::new(49, 0).rescale((50, 51), (100, 102)), Cell::new(99, 1));
        assert_eq!(Cell::new(3, 4).rescale((10, 10), (5, 5)), Cell::new(1, 2));
        let r = Rect::new(10..20, 0..51);
        assert_eq!(r.rescale((50, 51), (100, 102)), Rect::new(20..40, 0..102));
        // A one-cell rectangle shrunk a lot stays one cell.
        assert_eq!(Rect::cell(Cell::new(49, 50)).rescale((50, 51), (5, 5)), Rect::new(4..5, 4..5));
        assert_eq!(Rect::new(0..2, 0..3).len(), 6);
    }
}
