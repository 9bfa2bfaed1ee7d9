//! The world maps: the terrain, the risk map, the regions, trajectories (and, in [`crate::plot_policy`], the
//! policy), each a raster of the grid with axes, overlays and a side panel.
//!
//! Maps are drawn with row 0 at the top (north) and square cells, axes in columns and rows; cells without a
//! state (no data) are grey. Raster layers are rendered at the pixel size of the plotting area (the SVG embeds
//! them as one PNG image), so figures of a 1000 x 1000 world are as small and fast as those of a 50 x 50 one.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use terrain::{Cell, Grid, Layout};

use crate::Error;
use crate::panel::{LegendIcon, SIDE_PANEL, colour_bar, colour_bar_with, draw_goal, draw_start, legend};
use crate::policy::{OCCUPATION_STOPS, PolicyLayer, draw_arrows, draw_region_letters, region_borders};
use crate::style::{
    DrawError, FAMILY, Figure, finite_range, finite_range_of, fraction, log_tick, ramp, render, shaded, with_ext,
};

/// Cells without a state (no data, obstacles).
pub(crate) const NO_DATA: RGBColor = RGBColor(150, 150, 150);

/// Colours of the region letters, in the order A, B, C, D, E, ... (Tableau 10, then cycling).
pub(crate) const REGION_COLOURS: [RGBColor; 10] = [
    RGBColor(78, 121, 167),
    RGBColor(242, 142, 43),
    RGBColor(89, 161, 79),
    RGBColor(176, 122, 161),
    RGBColor(225, 87, 89),
    RGBColor(118, 183, 178),
    RGBColor(237, 201, 72),
    RGBColor(255, 157, 167),
    RGBColor(156, 117, 95),
    RGBColor(186, 176, 172),
];

/// Elevation colours: green lowlands, tan, brown, near-white summits.
pub(crate) const TERRAIN_STOPS: [(f64, [u8; 3]); 5] = [
    (0.0, [26, 120, 65]),
    (0.3, [140, 200, 100]),
    (0.55, [235, 220, 150]),
    (0.8, [166, 123, 79]),
    (1.0, [245, 245, 245]),
];

/// Risk colours: cold (low risk) to warm (high risk).
pub(crate) const RISK_STOPS: [(f64, [u8; 3]); 5] = [
    (0.0, [49, 54, 149]),
    (0.25, [116, 173, 209]),
    (0.5, [254, 224, 144]),
    (0.75, [244, 109, 67]),
    (1.0, [165, 0, 38]),
];

/// Trajectory colours (dark and saturated, to stand out on the terrain).
pub(crate) const PATH_COLOURS: [RGBColor; 6] = [
    RGBColor(200, 0, 0),
    RGBColor(0, 60, 200),
    RGBColor(120, 0, 160),
    RGBColor(0, 0, 0),
    RGBColor(220, 100, 0),
    RGBColor(0, 130, 130),
];

/// What is drawn on the map and in the side panel.
pub(crate) enum Layer<'a> {
    Terrain,
    Risk(&'a Layout),
    Regions(&'a Layout),
    Trajectories(&'a Layout, &'a [Vec<Cell>]),
    Policy(&'a Layout, &'a PolicyLayer),
}

/// A map figure: a raster with axes, overlays, and a side panel with a colour bar and/or a legend.
pub(crate) struct MapFigure<'a> {
    pub(crate) grid: &'a Grid,
    pub(crate) layer: Layer<'a>,
    pub(crate) title: String,
    /// Per cell: the hillshade factor (1 = flat ground lit at 45°), NaN for no data.
    pub(crate) shade: Vec<f64>,
}

/// Above this many trajectories (one per colour of `PATH_COLOURS`), they are drawn in one translucent colour.
pub(crate) const MANY_PATHS: usize = PATH_COLOURS.len();

impl MapFigure<'_> {
    pub(crate) fn size(&self) -> (u32, u32) {
        let (r, c) = (self.grid.nrows() as f64, self.grid.ncols() as f64);
        let scale = (720.0 / c).min(720.0 / r);
        let (w, h) = ((c * scale).round() as u32, (r * scale).round() as u32);
        (w + 96 + SIDE_PANEL + 20, h + 80 + 70)
    }

    fn layout(&self) -> Option<&Layout> {
        match self.layer {
            Layer::Terrain => None,
            Layer::Risk(w) | Layer::Regions(w) | Layer::Trajectories(w, _) | Layer::Policy(w, _) => Some(w),
        }
    }

    /// The colour of cell `i` (row-major).
    fn cell_colour(&self, i: usize, elev: (f64, f64), risk: (f64, f64)) -> [u8; 3] {
        let shade = self.shade[i];
        let Some(h) = self.grid.values()[i] else { return [NO_DATA.0, NO_DATA.1, NO_DATA.2] };
        let t = fraction;
        match self.layer {
            Layer::Terrain => shaded(ramp(&TERRAIN_STOPS, t(h, elev)), shade, 0.55),
            Layer::Trajectories(..) => {
                // Washed-out terrain, so that the paths stand out.
                let c = ramp(&TERRAIN_STOPS, t(h, elev));
                shaded(c.map(|v| (0.55 * v as f64 + 0.45 * 255.0) as u8), shade, 0.5)
            }
            Layer::Risk(w) => {
                let p = w.risk_map()[i];
                if p.is_nan() { [NO_DATA.0, NO_DATA.1, NO_DATA.2] } else { ramp(&RISK_STOPS, t(p, risk)) }
            }
            Layer::Regions(w) => {
                if w.state_of_cell()[i].is_none() {
                    return [NO_DATA.0, NO_DATA.1, NO_DATA.2];
                }
                let RGBColor(r, g, b) = region_colour(w.letters()[i]);
                shaded([r, g, b], shade, 0.25)
            }
            Layer::Policy(w, p) => {
                if w.state_of_cell()[i].is_none() {
                    return [NO_DATA.0, NO_DATA.1, NO_DATA.2];
                }
                match p.shade_t(i) {
                    // Occupation colour, lightly hillshaded so that the relief stays readable.
                    Some(t) => shaded(ramp(&OCCUPATION_STOPS, t), shade, 0.3),
                    // Unvisited: grey hillshade, so that the visited cells stand out.
                    None => shaded([228, 228, 228], shade, 0.45),
                }
            }
        }
    }
}

impl Figure for MapFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        root.fill(&WHITE)?;
        let (width, _) = root.dim_in_pixel();
        let (map_area, side) = root.split_horizontally(width - SIDE_PANEL);
        let (nrows, ncols) = (self.grid.nrows() as f64, self.grid.ncols() as f64);
        let mut chart = ChartBuilder::on(&map_area)
            .caption(&self.title, (FAMILY, 28))
            .margin(12)
            .x_label_area_size(56)
            .y_label_area_size(72)
            .build_cartesian_2d(0.0..ncols, -nrows..0.0)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("column")
            .y_desc("row")
            .x_labels(8)
            .y_labels(8)
            .label_style((FAMILY, 18))
            .axis_desc_style((FAMILY, 20))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{:.0}", -v + 0.0))
            .draw()?;

        // The raster, at the plotting area's pixel size.
        let elev = finite_range_of(self.grid.values().iter().flatten().copied());
        let risk = self.layout().map_or((0.0, 1.0), |w| finite_range(w.risk_map()));
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let (pw, ph) = (pw.max(1), ph.max(1));
        let mut buf = vec![0u8; (pw * ph * 3) as usize];
        let cols: Vec<usize> =
            (0..pw).map(|x| (((x as f64 + 0.5) * ncols / pw as f64) as usize).min(self.grid.ncols() - 1)).collect();
        for y in 0..ph {
            let r = (((y as f64 + 0.5) * nrows / ph as f64) as usize).min(self.grid.nrows() - 1);
            for (x, &c) in cols.iter().enumerate() {
                let rgb = self.cell_colour(r * self.grid.ncols() + c, elev, risk);
                let o = ((y * pw) as usize + x) * 3;
                buf[o..o + 3].copy_from_slice(&rgb);
            }
        }
        if let Layer::Policy(w, _) = self.layer {
            region_borders(&mut buf, (pw, ph), &cols, w);
        }
        if let Some(img) = BitMapElement::with_owned_buffer((0.0, 0.0), (pw, ph), buf) {
            chart.draw_series(std::iter::once(img))?;
        }

        // Overlays: region borders, paths, start and goal.
        let centre = |c: Cell| (c.col as f64 + 0.5, -(c.row as f64 + 0.5));
        if let Layer::Trajectories(_, paths) = self.layer {
            let n = paths.len();
            for (k, path) in paths.iter().enumerate() {
                // Few paths: distinct colours, each shifted by a fraction of a cell so that paths sharing cells
                // stay visible. Many: one translucent colour, so the figure shows where they concentrate.
                let (colour, shift) = if n <= MANY_PATHS {
                    let step = (0.5 / n as f64).min(0.12);
                    (PATH_COLOURS[k % PATH_COLOURS.len()].mix(0.9), (k as f64 - (n - 1) as f64 / 2.0) * step)
                } else {
                    (PATH_COLOURS[0].mix((6.0 / n as f64).clamp(0.04, 0.3)), 0.0)
                };
                let points = path.iter().map(|&c| {
                    let (x, y) = centre(c);
                    (x + shift, y - shift)
                });
                chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))?;
            }
        }
        if let Layer::Policy(w, p) = self.layer {
            draw_arrows(&chart, p)?;
            draw_region_letters(&chart, w)?;
        }
        if let Some(w) = self.layout() {
            let g = w.goal();
            let rect = [(g.cols.start as f64, -(g.rows.start as f64)), (g.cols.end as f64, -(g.rows.end as f64))];
            chart.draw_series(std::iter::once(Rectangle::new(rect, WHITE.stroke_width(5))))?;
            chart.draw_series(std::iter::once(Rectangle::new(rect, BLACK.stroke_width(2))))?;
            let (gx, gy) = ((rect[0].0 + rect[1].0) / 2.0, (rect[0].1 + rect[1].1) / 2.0);
            draw_goal(chart.plotting_area(), (gx, gy))?;
            draw_start(chart.plotting_area(), centre(w.start()))?;
        }

        // Side panel.
        let side = side.margin(70, 60, 10, 10);
        match self.layer {
            Layer::Terrain => colour_bar(&side, &TERRAIN_STOPS, elev, "elevation (m)")?,
            Layer::Risk(w) => {
                let label = format!("mean failure probability p of a move (risk cost = {} p)", w.risk().risk_scale);
                colour_bar(&side, &RISK_STOPS, risk, &label)?
            }
            Layer::Regions(w) => {
                let mut letters: Vec<u8> = w.cell_of_state().iter().map(|&i| w.letters()[i as usize]).collect();
                letters.sort_unstable();
                letters.dedup();
                let mut items: Vec<(LegendIcon, String)> = letters
                    .iter()
                    .map(|&l| (LegendIcon::Square(region_colour(l)), format!("region {}", l as char)))
                    .collect();
                if w.state_of_cell().iter().any(Option::is_none) {
                    items.push((LegendIcon::Square(NO_DATA), "no data".into()));
                }
                items.push((LegendIcon::Start, "start".into()));
                items.push((LegendIcon::Goal, "goal".into()));
                legend(&side, &items)?;
            }
            Layer::Trajectories(_, paths) => {
                let (bar, rest) = side.split_vertically(side.dim_in_pixel().1 * 11 / 20);
                colour_bar(&bar, &TERRAIN_STOPS, elev, "elevation (m)")?;
                let mut items = vec![(LegendIcon::Start, "start".to_string()), (LegendIcon::Goal, "goal".into())];
                if paths.len() <= PATH_COLOURS.len() {
                    for (k, &colour) in PATH_COLOURS.iter().enumerate().take(paths.len()) {
                        items.push((LegendIcon::Line(colour), format!("trajectory {}", k + 1)));
                    }
                } else {
                    items.push((LegendIcon::Line(PATH_COLOURS[0]), format!("{} trajectories", paths.len())));
                }
                legend(&rest.margin(40, 0, 0, 0), &items)?;
            }
            Layer::Policy(_, p) => {
                let (bar, rest) = side.split_vertically(side.dim_in_pixel().1 * 11 / 20);
                let (lo, hi) = (p.floor.log10(), p.max.log10());
                // Ticks at whole decades only.
                let fmt = |v: &f64| {
                    if (v - v.round()).abs() < 1e-6 { log_tick(10f64.powf(v.round())) } else { String::new() }
                };
                colour_bar_with(&bar, &OCCUPATION_STOPS, (lo, hi), "expected visits of the cell (log scale)", &fmt)?;
                let mut items = vec![
                    (LegendIcon::Start, "start".to_string()),
                    (LegendIcon::Goal, "goal".into()),
                    (LegendIcon::Arrow, "most likely move".into()),
                    (LegendIcon::Square(RGBColor(215, 215, 215)), format!("< {} visits", log_tick(p.floor))),
                ];
                if p.stride > 1 {
                    items.push((LegendIcon::Text, "one arrow per block".into()));
                    items.push((LegendIcon::Text, format!("of {0} x {0} cells: its", p.stride)));
                    items.push((LegendIcon::Text, "most visited move".into()));
                }
                legend(&rest.margin(40, 0, 0, 0), &items)?;
            }
        }
        Ok(())
    }
}

/// The colour of region letter `letter` (A is the first of [`REGION_COLOURS`]).
pub(crate) fn region_colour(letter: u8) -> RGBColor {
    let i = letter.to_ascii_uppercase().wrapping_sub(b'A') as usize;
    REGION_COLOURS[i % REGION_COLOURS.len()]
}

/// Hillshade factors per cell: the cosine between the surface normal and light from the north-west at 45°
/// elevation, divided by its value on flat ground (so 1 = flat, 0 = in shadow, up to 1.41 facing the light).
/// Slopes are exaggerated so that the median grade becomes about 0.25 (between 1x and 10x): coarse
/// resamplings of a terrain look as legible as the original. NaN where there is no data.
pub(crate) fn hillshade(grid: &Grid, (dx, dy): (f64, f64)) -> Vec<f64> {
    let (nr, nc) = (grid.nrows(), grid.ncols());
    let at = |r: usize, c: usize, fallback: f64| grid.values()[r * nc + c].unwrap_or(fallback);
    let mut grads: Vec<(f64, f64)> = Vec::with_capacity(nr * nc);
    for r in 0..nr {
        for c in 0..nc {
            let Some(h) = grid.values()[r * nc + c] else {
                grads.push((f64::NAN, f64::NAN));
                continue;
            };
            let (w, e) = (at(r, c.saturating_sub(1), h), at(r, (c + 1).min(nc - 1), h));
            let (n, s) = (at(r.saturating_sub(1), c, h), at((r + 1).min(nr - 1), c, h));
            let span_x = ((c + 1).min(nc - 1) - c.saturating_sub(1)).max(1) as f64 * dx;
            let span_y = ((r + 1).min(nr - 1) - r.saturating_sub(1)).max(1) as f64 * dy;
            // Gradient in (east, north): rows grow southward.
            grads.push(((e - w) / span_x, (n - s) / span_y));
        }
    }
    let mut mags: Vec<f64> = grads.iter().map(|g| g.0.hypot(g.1)).filter(|m| m.is_finite()).collect();
    let exaggeration = if mags.is_empty() {
        1.0
    } else {
        let mid = mags.len() / 2;
        let median = *mags.select_nth_unstable_by(mid, f64::total_cmp).1;
        if median > 0.0 { (0.25 / median).clamp(1.0, 10.0) } else { 1.0 }
    };
    let alt = std::f64::consts::FRAC_PI_4;
    let light = (-alt.cos() * std::f64::consts::FRAC_1_SQRT_2, alt.cos() * std::f64::consts::FRAC_1_SQRT_2, alt.sin());
    grads
        .into_iter()
        .map(|(gx, gy)| {
            let (gx, gy) = (gx * exaggeration, gy * exaggeration);
            let norm = (gx * gx + gy * gy + 1.0).sqrt();
            let cos = (-gx * light.0 - gy * light.1 + light.2) / norm;
            cos.max(0.0) / light.2
        })
        .collect()
}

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
