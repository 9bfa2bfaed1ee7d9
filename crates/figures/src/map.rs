//! The map renderer that every world map shares: the raster layers (terrain, risk, regions, the policy's
//! occupation and arrows), the axes, the overlays and the side panel, and the hillshade. [`crate::maps`] and
//! [`crate::policy`] draw their figures with it.
//!
//! Maps are drawn with row 0 at the top (north) and square cells, axes in columns and rows; cells without a
//! state (no data) are grey. Raster layers are rendered at the pixel size of the plotting area (the SVG embeds
//! them as one PNG image), so figures of a 1000 x 1000 world are as small and fast as those of a 50 x 50 one.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use terrain::{Cell, Grid, Layout};

use crate::panel::ARROW;
use crate::panel::{LegendIcon, SIDE_PANEL, colour_bar, colour_bar_with, draw_goal, draw_start, legend};
use crate::style::{DrawError, FAMILY, Figure, finite_range, finite_range_of, fraction, log_tick, ramp, shaded};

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

/// Occupation colours of [`plot_policy`], few to many expected visits (light yellow to blue, light enough
/// everywhere for the dark arrows to stand out).
pub(crate) const OCCUPATION_STOPS: [(f64, [u8; 3]); 4] =
    [(0.0, [255, 250, 190]), (0.35, [190, 230, 150]), (0.7, [95, 195, 200]), (1.0, [60, 130, 200])];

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
