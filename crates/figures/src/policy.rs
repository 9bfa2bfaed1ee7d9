//! The policy map: per cell the most likely move as an arrow, the cell shaded by its expected visits.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use terrain::Layout;

use crate::Error;
use crate::maps::{Layer, MapFigure, hillshade};
use crate::panel::ARROW;
use crate::style::{DrawError, FAMILY, render, with_ext};

/// Occupation colours of [`plot_policy`], few to many expected visits (light yellow to blue, light enough
/// everywhere for the dark arrows to stand out).
pub(crate) const OCCUPATION_STOPS: [(f64, [u8; 3]); 4] =
    [(0.0, [255, 250, 190]), (0.35, [190, 230, 150]), (0.7, [95, 195, 200]), (1.0, [60, 130, 200])];

/// Cells with fewer expected visits than this fraction of the largest are drawn as unvisited (no shading,
/// no arrow): the exact occupation is positive almost everywhere a slip can lead.
pub const POLICY_VISIT_FLOOR: f64 = 1e-3;

/// At most this many arrows along each side of a [`plot_policy`] figure: larger grids get one arrow per
/// block of cells.
pub const MAX_ARROWS_PER_SIDE: usize = 60;

/// What [`plot_policy`] draws over the map.
pub(crate) struct PolicyLayer {
    /// Per cell (row-major): expected visits, NaN for a cell without a policy entry.
    pub(crate) visits: Vec<f64>,
    /// The largest and the smallest shaded number of visits (`max * POLICY_VISIT_FLOOR`).
    pub(crate) max: f64,
    pub(crate) floor: f64,
    /// Cells per arrow along each side.
    pub(crate) stride: usize,
    /// Arrows: centre (column, -row) in map coordinates, the move (index into [`terrain::MOVES`]).
    pub(crate) arrows: Vec<(f64, f64, usize)>,
}

impl PolicyLayer {
    /// The position of cell `i` on the log colour scale, `None` if it is below the floor.
    pub(crate) fn shade_t(&self, i: usize) -> Option<f64> {
        let v = self.visits[i];
        (v >= self.floor).then(|| {
            let (lo, hi) = (self.floor.log10(), self.max.log10());
            if hi > lo { (v.log10() - lo) / (hi - lo) } else { 1.0 }
        })
    }
}

/// Darkens the pixels of `buf` (`pw x ph`, columns of the pixels `cols`) where the region letter changes to
/// the right or below, between cells that have a state.
pub(crate) fn region_borders(buf: &mut [u8], (pw, ph): (u32, u32), cols: &[usize], w: &Layout) {
    let (nr, nc) = (w.nrows(), w.ncols());
    let rows: Vec<usize> = (0..ph).map(|y| (((y as f64 + 0.5) * nr as f64 / ph as f64) as usize).min(nr - 1)).collect();
    let (letters, states) = (w.letters(), w.state_of_cell());
    let differs = |a: usize, b: usize| a != b && states[a].is_some() && states[b].is_some() && letters[a] != letters[b];
    for y in 0..ph as usize {
        for x in 0..pw as usize {
            let i = rows[y] * nc + cols[x];
            let right = x + 1 < pw as usize && differs(i, rows[y] * nc + cols[x + 1]);
            let below = y + 1 < ph as usize && differs(i, rows[y + 1] * nc + cols[x]);
            if right || below {
                let o = (y * pw as usize + x) * 3;
                buf[o..o + 3].copy_from_slice(&[70, 70, 70]);
            }
        }
    }
}

/// One letter per connected region (4-neighbours, same letter) of at least 4 cells, at its cell nearest to
/// its centroid, on a white patch.
pub(crate) fn draw_region_letters<DB: DrawingBackend>(
    chart: &ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    w: &Layout,
) -> Result<(), DrawError> {
    let (nr, nc) = (w.nrows(), w.ncols());
    let (letters, states) = (w.letters(), w.state_of_cell());
    let mut seen = vec![false; nr * nc];
    let mut stack = Vec::new();
    let font = TextStyle::from((FAMILY, 22).into_font()).pos(Pos::new(HPos::Center, VPos::Center)).color(&BLACK);
    for start in 0..nr * nc {
        if seen[start] || states[start].is_none() {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut members = Vec::new();
        while let Some(i) = stack.pop() {
            members.push(i);
            let (r, c) = (i / nc, i % nc);
            let mut push = |j: usize| {
                if !seen[j] && states[j].is_some() && letters[j] == letters[start] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if r > 0 {
                push(i - nc);
            }
            if r + 1 < nr {
                push(i + nc);
            }
            if c > 0 {
                push(i - 1);
            }
            if c + 1 < nc {
                push(i + 1);
            }
        }
        if members.len() < 4 {
            continue;
        }
        let n = members.len() as f64;
        let (mr, mc) = members.iter().fold((0.0, 0.0), |(a, b), &i| (a + (i / nc) as f64 / n, b + (i % nc) as f64 / n));
        let d = |i: usize| ((i / nc) as f64 - mr).powi(2) + ((i % nc) as f64 - mc).powi(2);
        let at = members.iter().copied().min_by(|&a, &b| d(a).total_cmp(&d(b))).unwrap_or(start);
        let centre = ((at % nc) as f64 + 0.5, -((at / nc) as f64 + 0.5));
        let text = (letters[start] as char).to_string();
        chart.plotting_area().draw(
            &(EmptyElement::at(centre)
                + Rectangle::new([(-10, -12), (10, 12)], WHITE.mix(0.85).filled())
                + Rectangle::new([(-10, -12), (10, 12)], RGBColor(70, 70, 70).stroke_width(1))
                + Text::new(text, (0, 0), font.clone())),
        )?;
    }
    Ok(())
}

/// The arrows of a policy layer, scaled to their block.
pub(crate) fn draw_arrows<DB: DrawingBackend>(
    chart: &ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    p: &PolicyLayer,
) -> Result<(), DrawError> {
    let (pw, _) = chart.plotting_area().dim_in_pixel();
    let ncols = chart.x_range().end.max(1.0);
    let block_px = pw as f64 / ncols * p.stride as f64;
    let width = if block_px >= 16.0 { 2 } else { 1 };
    let len = 0.8 * p.stride as f64;
    for &(x, y, m) in &p.arrows {
        let (_, dr, dc) = terrain::MOVES[m];
        let (dx, dy) = (dc as f64, -(dr as f64));
        let (nx, ny) = (-dy, dx);
        let tail = (x - 0.5 * len * dx, y - 0.5 * len * dy);
        let tip = (x + 0.5 * len * dx, y + 0.5 * len * dy);
        let base = (tip.0 - 0.45 * len * dx, tip.1 - 0.45 * len * dy);
        let half = 0.25 * len;
        chart.plotting_area().draw(&PathElement::new(vec![tail, base], ARROW.stroke_width(width)))?;
        chart.plotting_area().draw(&Polygon::new(
            vec![tip, (base.0 + half * nx, base.1 + half * ny), (base.0 - half * nx, base.1 - half * ny)],
            ARROW.filled(),
        ))?;
    }
    Ok(())
}

/// A policy over the map: for each cell with an entry `Some((move, visits))` (row-major, `nrows * ncols`
/// entries; `move` an index into [`terrain::MOVES`]: up, down, left, right), the cell is shaded by its expected
/// number of visits on a log colour scale (with a colour bar) and an arrow points in the direction of the
/// move. Cells with no entry, or fewer visits than [`POLICY_VISIT_FLOOR`] times the largest, are drawn as
/// grey hillshade. Region borders and letters, the start and the goal are marked as in the other maps.
///
/// Grids wider or taller than [`MAX_ARROWS_PER_SIDE`] cells get one arrow per `k x k` block of cells (`k` the
/// smallest that keeps at most that many arrows per side): the move with the most visits in the block
/// (visits added up per move), at the block's centre; the legend says so. Writes `stem.png` and
/// `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] if `cells` does not have one entry per cell, if an entry is on a cell without a state,
/// has a move index beyond 3 or a number of visits that is not finite and `>= 0`, or if a file cannot be
/// drawn or written.
pub fn plot_policy(
    layout: &Layout,
    title: &str,
    cells: &[Option<(usize, f64)>],
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let (nr, nc) = (layout.nrows(), layout.ncols());
    let bad = |msg: String| Error::Plot { file: with_ext(stem, "png").display().to_string(), msg };
    if cells.len() != nr * nc {
        return Err(bad(format!("{} policy cells for a {nr} x {nc} grid, expected {}", cells.len(), nr * nc)));
    }
    let mut visits = vec![f64::NAN; nr * nc];
    let mut max = 0.0f64;
    for (i, e) in cells.iter().enumerate() {
        let Some((m, v)) = *e else { continue };
        let at = format!("cell (row {}, column {})", i / nc, i % nc);
        if layout.state_of_cell()[i].is_none() {
            return Err(bad(format!("{at} has a policy entry but no state")));
        }
        if m >= terrain::MOVES.len() {
            return Err(bad(format!(
                "{at} has move {m}, expected 0..{} (up, down, left, right)",
                terrain::MOVES.len()
            )));
        }
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(format!("{at} has {v} expected visits, expected a finite number >= 0")));
        }
        visits[i] = v;
        max = max.max(v);
    }
    let max = if max > 0.0 { max } else { 1.0 };
    let floor = max * POLICY_VISIT_FLOOR;
    let stride = nr.max(nc).div_ceil(MAX_ARROWS_PER_SIDE).max(1);
    let mut arrows = Vec::new();
    for br in (0..nr).step_by(stride) {
        for bc in (0..nc).step_by(stride) {
            let (re, ce) = ((br + stride).min(nr), (bc + stride).min(nc));
            let mut per_move = [0.0f64; 4];
            for r in br..re {
                for c in bc..ce {
                    if let Some((m, v)) = cells[r * nc + c].filter(|&(_, v)| v >= floor) {
                        per_move[m] += v;
                    }
                }
            }
            let (m, &best) = per_move.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap_or((0, &0.0));
            if best > 0.0 {
                arrows.push(((bc + ce) as f64 / 2.0, -((br + re) as f64 / 2.0), m));
            }
        }
    }
    let policy = PolicyLayer { visits, max, floor, stride, arrows };
    let fig = MapFigure {
        grid: layout.elevation(),
        layer: Layer::Policy(layout, &policy),
        title: title.to_string(),
        shade: hillshade(layout.elevation(), layout.cell_size_m()),
    };
    render(&fig, fig.size(), stem)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{check_files, out_dir, paper_world};
    use terrain::{Cell, Grid, Rect, WorldConfig, build_world};

    #[test]
    fn policy_plot_files_and_input_checks() {
        let w = paper_world();
        let l = w.layout();
        let (nr, nc) = (l.nrows(), l.ncols());
        let dir = out_dir("policy");
        // Move left along row 0, then down column 0: arrows along the border, visits falling with distance.
        let mut cells: Vec<Option<(usize, f64)>> = vec![None; nr * nc];
        for (c, cell) in cells.iter_mut().enumerate().take(nc).skip(1) {
            *cell = Some((2, 1.0 / (nc - c) as f64));
        }
        for r in 0..nr - 1 {
            cells[r * nc] = Some((1, 0.5));
        }
        check_files(&plot_policy(l, "test policy", &cells, &dir.join("policy")).unwrap(), 20_000);
        // Wrong length, a bad move, bad visits: errors naming the problem, no panic.
        let err = plot_policy(l, "t", &cells[1..], &dir.join("bad")).unwrap_err().to_string();
        assert!(err.contains(&format!("{} policy cells for a 50 x 51 grid, expected 2550", nr * nc - 1)), "{err}");
        let mut bad = cells.clone();
        bad[3] = Some((4, 1.0));
        let err = plot_policy(l, "t", &bad, &dir.join("bad")).unwrap_err().to_string();
        assert!(err.contains("cell (row 0, column 3) has move 4, expected 0..4"), "{err}");
        bad[3] = Some((0, f64::NAN));
        let err = plot_policy(l, "t", &bad, &dir.join("bad")).unwrap_err().to_string();
        assert!(err.contains("cell (row 0, column 3) has NaN expected visits"), "{err}");
        bad[3] = Some((0, -1.0));
        assert!(plot_policy(l, "t", &bad, &dir.join("bad")).is_err());
        // No visited cell at all still draws (a blank map).
        check_files(&plot_policy(l, "nothing", &vec![None; nr * nc], &dir.join("empty")).unwrap(), 20_000);
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn policy_plot_on_a_large_grid_subsamples_the_arrows() {
        // 400 x 400 cells, every cell visited: at most MAX_ARROWS_PER_SIDE^2 arrows, quickly.
        let n = 400;
        let g = Grid::new(n, n, 10.0, (0..n * n).map(|i| Some(((i % n) as f64).sin() * 30.0)).collect()).unwrap();
        let w = build_world(&g, &WorldConfig::new(Cell::new(0, n - 1), Rect::cell(Cell::new(n - 1, 0)))).unwrap();
        let l = w.layout();
        let cells: Vec<Option<(usize, f64)>> = (0..n * n)
            .map(|i| l.state_of_cell()[i].map(|_| (if i % n == 0 { 1 } else { 2 }, 1.0 + (i / n) as f64)))
            .collect();
        let dir = out_dir("policy-large");
        let t = std::time::Instant::now();
        let files = plot_policy(l, "large", &cells, &dir.join("policy")).unwrap();
        eprintln!("400 x 400 policy figure: {:.2} s", t.elapsed().as_secs_f64());
        check_files(&files, 20_000);
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        let polygons = svg.matches("<polygon").count();
        assert!(polygons <= MAX_ARROWS_PER_SIDE * MAX_ARROWS_PER_SIDE + 10, "{polygons} polygons");
        assert!(svg.contains("of 7 x 7 cells: its"), "the legend names the block size");
        let _ = std::fs::remove_dir_all(dir);
    }
}
