//! The world maps: the terrain, the risk map, the regions and trajectories, drawn with [`crate::map`]'s renderer.

use std::path::{Path, PathBuf};

use terrain::{Cell, Grid, Layout};

use crate::Error;
use crate::map::{Layer, MapFigure, hillshade};
use crate::style::{render, with_ext};

/// Figure (a): the terrain, hillshaded elevation with a colour scale. Writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] if a file cannot be drawn or written (for example a missing directory).
pub fn plot_terrain(grid: &Grid, stem: &Path) -> Result<Vec<PathBuf>, Error> {
    let (dx, dy) = grid.cell_metres();
    let fig = MapFigure {
        grid,
        layer: Layer::Terrain,
        title: format!("Terrain: {} x {} cells of {dx:.0} m x {dy:.0} m", grid.nrows(), grid.ncols()),
        shade: hillshade(grid, (dx, dy)),
    };
    render(&fig, fig.size(), stem)
}

/// Figure (b): the risk map, each cell coloured by the mean failure probability of its moves (cold = low,
/// warm = high), with a colour bar, start and goal. Writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] if a file cannot be drawn or written.
pub fn plot_risk(layout: &Layout, stem: &Path) -> Result<Vec<PathBuf>, Error> {
    let fig = MapFigure {
        grid: layout.elevation(),
        layer: Layer::Risk(layout),
        title: "Risk: mean failure probability of a move".into(),
        shade: vec![1.0; layout.nrows() * layout.ncols()],
    };
    render(&fig, fig.size(), stem)
}

/// Figure (c): the regions, one colour per letter over a light hillshade, with a legend, start and goal.
/// Writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] if a file cannot be drawn or written.
pub fn plot_regions(layout: &Layout, stem: &Path) -> Result<Vec<PathBuf>, Error> {
    let fig = MapFigure {
        grid: layout.elevation(),
        layer: Layer::Regions(layout),
        title: "Regions, start and goal".into(),
        shade: hillshade(layout.elevation(), layout.cell_size_m()),
    };
    render(&fig, fig.size(), stem)
}

/// Figure (d): trajectories (cell paths, e.g. from [`Layout::path_cells`]) drawn over the terrain through
/// the cell centres, with start and goal. Up to 6 paths get distinct colours (each shifted by a fraction of
/// a cell so that shared stretches stay visible); more are drawn in one translucent colour, so that the figure
/// shows where they concentrate. Writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] naming the trajectory and step if a path leaves the grid, or if a file cannot be written.
pub fn plot_trajectories(layout: &Layout, paths: &[Vec<Cell>], stem: &Path) -> Result<Vec<PathBuf>, Error> {
    let (nrows, ncols) = (layout.nrows(), layout.ncols());
    for (k, path) in paths.iter().enumerate() {
        if let Some((i, c)) = path.iter().enumerate().find(|(_, c)| c.row >= nrows || c.col >= ncols) {
            return Err(Error::Plot {
                file: with_ext(stem, "png").display().to_string(),
                msg: format!(
                    "trajectory {k} leaves the {nrows} x {ncols} grid at step {i}: cell (row {}, column {})",
                    c.row, c.col
                ),
            });
        }
    }
    let title = match paths.len() {
        1 => "A trajectory from start to goal".to_string(),
        n => format!("{n} trajectories from start to goal"),
    };
    let fig = MapFigure {
        grid: layout.elevation(),
        layer: Layer::Trajectories(layout, paths),
        title,
        shade: hillshade(layout.elevation(), layout.cell_size_m()),
    };
    render(&fig, fig.size(), stem)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{REGION_COLOURS, RISK_STOPS, region_colour};
    use crate::style::{ramp, shaded};
    use crate::testutil::{check_files, out_dir, paper_world};
    use lcmdp::{ChoiceId, StateId};
    use std::collections::BinaryHeap;
    use terrain::{Rect, Region, World, WorldConfig, build_world};

    /// Minimum-risk path from the start to the goal (Dijkstra on the risk cost of the intended moves), as
    /// states: an independent way to get a plausible route for the figures and the calibration below.
    fn min_risk_path(w: &World) -> Vec<StateId> {
        let m = &w.model();
        let risk = m.cost_id("risk").unwrap();
        let n = m.num_states();
        let (mut dist, mut prev) = (vec![f64::INFINITY; n], vec![u32::MAX; n]);
        let s0 = m.initial()[0].0;
        dist[s0.as_usize()] = 0.0;
        let mut heap = BinaryHeap::new();
        heap.push((std::cmp::Reverse(0u64), s0.as_u32()));
        while let Some((std::cmp::Reverse(d), s)) = heap.pop() {
            let d = f64::from_bits(d);
            if d > dist[s as usize] || m.is_goal(StateId::from_u32(s)) {
                continue;
            }
            for c in m.choice_range(StateId::from_u32(s)) {
                let c = ChoiceId::new(c);
                let (ts, ps) = m.successors(c);
                let (&t, _) = ts.iter().zip(ps).max_by(|a, b| a.1.total_cmp(b.1)).unwrap();
                let nd = d + m.cost(c, risk);
                if nd < dist[t as usize] {
                    dist[t as usize] = nd;
                    prev[t as usize] = s;
                    heap.push((std::cmp::Reverse(nd.to_bits()), t));
                }
            }
        }
        let goal = (0..n).filter(|&s| m.is_goal(StateId::new(s))).min_by(|&a, &b| dist[a].total_cmp(&dist[b])).unwrap();
        let mut path = vec![StateId::new(goal)];
        while *path.last().unwrap() != s0 {
            path.push(StateId::from_u32(prev[path.last().unwrap().as_usize()]));
        }
        path.reverse();
        path
    }

    /// Simulated trajectories of the policy "take the move of the minimum-risk path from here" (re-planned
    /// from each cell by following `next`), with the model's own failure outcomes; a tiny LCG for randomness.
    fn simulate(w: &World, next: &[Option<ChoiceId>], runs: usize, seed: u64) -> Vec<Vec<Cell>> {
        let m = &w.model();
        let mut x = seed;
        let mut rand = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..runs)
            .map(|_| {
                let mut s = m.initial()[0].0;
                let mut path = vec![w.cell(s)];
                for _ in 0..2000 {
                    if m.is_goal(s) {
                        break;
                    }
                    let c = next[s.as_usize()].unwrap_or(ChoiceId::new(m.choice_range(s).start));
                    let (ts, ps) = m.successors(c);
                    let (mut u, mut k) = (rand(), 0);
                    while k + 1 < ps.len() && u >= ps[k] {
                        u -= ps[k];
                        k += 1;
                    }
                    s = StateId::from_u32(ts[k]);
                    path.push(w.cell(s));
                }
                path
            })
            .collect()
    }

    #[test]
    fn plot_smoke_small_world() {
        let x = None;
        let g = Grid::from_rows(
            &[
                vec![Some(0.0), Some(5.0), Some(9.0), Some(3.0)],
                vec![Some(1.0), x, Some(20.0), Some(2.0)],
                vec![Some(0.0), Some(4.0), Some(8.0), Some(1.0)],
            ],
            10.0,
        )
        .unwrap();
        let mut cfg = WorldConfig::new(Cell::new(0, 3), Rect::new(2..3, 0..2));
        cfg.regions.rects.push(Region { letter: 'D', rect: Rect::new(1..3, 0..2) });
        let w = build_world(&g, &cfg).unwrap();
        let dir = out_dir("small");
        check_files(&plot_terrain(&g, &dir.join("terrain")).unwrap(), 5_000);
        check_files(&plot_risk(w.layout(), &dir.join("risk")).unwrap(), 5_000);
        check_files(&plot_regions(w.layout(), &dir.join("regions")).unwrap(), 5_000);
        let path = vec![Cell::new(0, 3), Cell::new(0, 2), Cell::new(0, 1), Cell::new(0, 0), Cell::new(1, 0)];
        check_files(&plot_trajectories(w.layout(), std::slice::from_ref(&path), &dir.join("paths")).unwrap(), 5_000);
        let err =
            plot_trajectories(w.layout(), &[path, vec![Cell::new(7, 0)]], &dir.join("bad")).unwrap_err().to_string();
        assert!(err.contains("trajectory 1 leaves the 3 x 4 grid at step 0: cell (row 7, column 0)"), "{err}");
        let err = plot_terrain(&g, Path::new("/nonexistent-dir/terrain")).unwrap_err().to_string();
        assert!(err.starts_with("figure /nonexistent-dir/terrain.png: "), "{err}");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn demo_on_the_shipped_map() {
        let w = paper_world();
        assert_eq!((w.layout().nrows(), w.layout().ncols(), w.model().num_states()), (50, 51, 2550));
        let path = min_risk_path(&w);
        // Calibration of the default RiskModel: the minimum-risk route pays a few units of risk per step,
        // the magnitude of the paper (486.1 risk over 122.5 steps, about 4 per step).
        let risk = w.model().cost_id("risk").unwrap();
        let (mut total, mut steps) = (0.0, 0);
        for pair in path.windows(2) {
            let c = w.model().choice_range(pair[0]).find(|&c| {
                let (ts, ps) = w.model().successors(ChoiceId::new(c));
                ts.iter().zip(ps).max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0 == &pair[1].as_u32()
            });
            total += w.model().cost(ChoiceId::new(c.unwrap()), risk);
            steps += 1;
        }
        let per_step = total / steps as f64;
        eprintln!("min-risk path: {steps} steps, risk {total:.1}, {per_step:.2} per step");
        assert!(steps >= 99 && (1.5..10.0).contains(&per_step), "{steps} steps, {per_step} per step");
        // Policy for the simulation: from each state on the path, its move along the path; elsewhere, the
        // move that gets closest (Manhattan) to the goal.
        let m = &w.model();
        let goal = Cell::new(49, 0);
        let mut next: Vec<Option<ChoiceId>> = (0..m.num_states())
            .map(|s| {
                let s = StateId::new(s);
                m.choice_range(s)
                    .min_by_key(|&c| {
                        let (ts, ps) = m.successors(ChoiceId::new(c));
                        let t = ts.iter().zip(ps).max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
                        let tc = w.cell(StateId::from_u32(*t));
                        tc.row.abs_diff(goal.row) + tc.col.abs_diff(goal.col)
                    })
                    .map(ChoiceId::new)
            })
            .collect();
        for pair in path.windows(2) {
            next[pair[0].as_usize()] = m.choice_range(pair[0]).map(ChoiceId::new).find(|&c| {
                let (ts, ps) = m.successors(c);
                ts.iter().zip(ps).max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0 == &pair[1].as_u32()
            });
        }
        let paths = simulate(&w, &next, 5, 7);
        assert!(paths.iter().all(|p| *p.last().unwrap() == goal));

        let dir = out_dir("demo");
        check_files(&plot_terrain(w.layout().elevation(), &dir.join("terrain")).unwrap(), 50_000);
        check_files(&plot_risk(w.layout(), &dir.join("risk")).unwrap(), 20_000);
        check_files(&plot_regions(w.layout(), &dir.join("regions")).unwrap(), 20_000);
        check_files(&plot_trajectories(w.layout(), &paths, &dir.join("trajectories")).unwrap(), 50_000);
        let many = simulate(&w, &next, 60, 11);
        check_files(&plot_trajectories(w.layout(), &many, &dir.join("many")).unwrap(), 50_000);
        // Full-resolution terrain too (344 x 403 cells).
        let full =
            Grid::read_asc(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/maps/jacksboro_fault_dem.asc"))
                .unwrap();
        check_files(&plot_terrain(&full, &dir.join("terrain_full")).unwrap(), 100_000);
        if std::env::var_os("TERRAIN_KEEP_PLOTS").is_none() {
            let _ = std::fs::remove_dir_all(dir);
        } else {
            eprintln!("figures in {}", dir.display());
        }
    }

    #[test]
    fn extreme_elevations_draw_in_bounded_time() {
        // Ranges that overflow (-1e308..1e308), that are empty (all equal, also at 1e308), and huge but finite.
        let grids = [
            vec![vec![Some(1e308), Some(-1e308)], vec![Some(-1e308), Some(1e308)]],
            vec![vec![Some(5.0), Some(5.0)], vec![Some(5.0), Some(5.0)]],
            vec![vec![Some(1e308), Some(1e308)], vec![Some(1e308), Some(1e308)]],
            vec![vec![Some(-1.7e308), Some(0.0)], vec![Some(3.0), Some(1.7e308)]],
            vec![vec![Some(1e308), Some(1e308 * (1.0 + 1e-15))], vec![Some(1e308), None]],
        ];
        let dir = out_dir("extreme");
        for (k, rows) in grids.iter().enumerate() {
            let g = Grid::from_rows(rows, 10.0).unwrap();
            let t = std::time::Instant::now();
            let files = plot_terrain(&g, &dir.join(format!("terrain{k}"))).unwrap();
            assert!(t.elapsed().as_secs() < 20, "grid {k}: {:?}", t.elapsed());
            check_files(&files, 1_000);
        }
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn ramps_and_shading() {
        // Ramp endpoints and a midpoint between two stops: halfway from stop 0.0 to 0.25 of RISK_STOPS.
        assert_eq!(ramp(&RISK_STOPS, 0.0), [49, 54, 149]);
        assert_eq!(ramp(&RISK_STOPS, 1.0), [165, 0, 38]);
        assert_eq!(ramp(&RISK_STOPS, 0.125), [83, 114, 179]);
        assert_eq!(shaded([100, 200, 50], 1.0, 0.5), [100, 200, 50]);
        assert_eq!(shaded([100, 200, 50], 0.0, 0.5), [50, 100, 25]);
        // Flat terrain is lit exactly like flat ground: factor 1 everywhere.
        let g = Grid::new(3, 3, 10.0, vec![Some(5.0); 9]).unwrap();
        assert!(hillshade(&g, (10.0, 10.0)).iter().all(|&f| (f - 1.0).abs() < 1e-12));
        // Ground rising to the south-east faces the north-west light: brighter than flat; the opposite darker.
        let g = Grid::from_rows(&[vec![Some(0.0), Some(10.0)], vec![Some(10.0), Some(20.0)]], 10.0).unwrap();
        assert!(hillshade(&g, (10.0, 10.0))[0] > 1.0);
        let g = Grid::from_rows(&[vec![Some(20.0), Some(10.0)], vec![Some(10.0), Some(0.0)]], 10.0).unwrap();
        assert!(hillshade(&g, (10.0, 10.0))[0] < 1.0);
        assert_eq!(region_colour(b'A'), REGION_COLOURS[0]);
        assert_eq!(region_colour(b'd'), REGION_COLOURS[3]);
    }
}
