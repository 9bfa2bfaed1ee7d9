//! The policy map: per cell the most likely move as an arrow, the cell shaded by its expected visits.

use crate::Error;
use crate::map::{Layer, MapFigure, PolicyLayer, hillshade};
use crate::style::{render, with_ext};
use std::path::{Path, PathBuf};
use terrain::Layout;

/// Cells with fewer expected visits than this fraction of the largest are drawn as unvisited (no shading,
/// no arrow): the exact occupation is positive almost everywhere a slip can lead.
pub const POLICY_VISIT_FLOOR: f64 = 1e-3;

/// At most this many arrows along each side of a [`plot_policy`] figure: larger grids get one arrow per
/// block of cells.
pub const MAX_ARROWS_PER_SIDE: usize = 60;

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
