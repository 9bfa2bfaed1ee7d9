//! Figures of a world, each written as PNG and SVG: the terrain, the risk map, the regions, trajectories.
//!
//! Every function takes a *path stem* (`out/terrain` writes `out/terrain.png` and `out/terrain.svg`; the
//! directory must exist) and returns the files written. Maps are drawn with row 0 at the top (north) and
//! square cells, axes in columns and rows; cells without a state (no data) are grey. Raster layers are
//! rendered at the pixel size of the plotting area (the SVG embeds them as one PNG image), so figures of a
//! 1000 x 1000 world are as small and fast as those of a 50 x 50 one.
//!
//! Text uses the DejaVu Sans font shipped in `assets/` (registered with plotters' `ab_glyph` font backend),
//! so drawing needs no system font.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::{Cell, Error, Grid, Layout};

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

const FAMILY: &str = "sans-serif";
const NO_DATA: RGBColor = RGBColor(150, 150, 150);

/// Colours of the region letters, in the order A, B, C, D, E, ... (Tableau 10, then cycling).
pub const REGION_COLOURS: [RGBColor; 10] = [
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
const TERRAIN_STOPS: [(f64, [u8; 3]); 5] = [
    (0.0, [26, 120, 65]),
    (0.3, [140, 200, 100]),
    (0.55, [235, 220, 150]),
    (0.8, [166, 123, 79]),
    (1.0, [245, 245, 245]),
];

/// Risk colours: cold (low risk) to warm (high risk).
const RISK_STOPS: [(f64, [u8; 3]); 5] = [
    (0.0, [49, 54, 149]),
    (0.25, [116, 173, 209]),
    (0.5, [254, 224, 144]),
    (0.75, [244, 109, 67]),
    (1.0, [165, 0, 38]),
];

/// Trajectory colours (dark and saturated, to stand out on the terrain).
const PATH_COLOURS: [RGBColor; 6] = [
    RGBColor(200, 0, 0),
    RGBColor(0, 60, 200),
    RGBColor(120, 0, 160),
    RGBColor(0, 0, 0),
    RGBColor(220, 100, 0),
    RGBColor(0, 130, 130),
];

fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    // Registering cannot fail for this font; with plotters' `ttf` backend enabled instead the registration is
    // unused and the system's sans-serif is drawn.
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// A drawing error, before it is given the file name.
struct DrawError(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        DrawError(e.to_string())
    }
}

fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// What is drawn on the map and in the side panel.
enum Layer<'a> {
    Terrain,
    Risk(&'a Layout),
    Regions(&'a Layout),
    Trajectories(&'a Layout, &'a [Vec<Cell>]),
    Policy(&'a Layout, &'a PolicyLayer),
}

/// A map figure: a raster with axes, overlays, and a side panel with a colour bar and/or a legend.
struct MapFigure<'a> {
    grid: &'a Grid,
    layer: Layer<'a>,
    title: String,
    /// Per cell: the hillshade factor (1 = flat ground lit at 45°), NaN for no data.
    shade: Vec<f64>,
}

const SIDE_PANEL: u32 = 250;

/// Above this many trajectories (one per colour of `PATH_COLOURS`), they are drawn in one translucent colour.
const MANY_PATHS: usize = PATH_COLOURS.len();

impl MapFigure<'_> {
    fn size(&self) -> (u32, u32) {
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

enum LegendIcon {
    Square(RGBColor),
    Line(RGBColor),
    Start,
    Goal,
    Arrow,
    /// No icon: a line of text.
    Text,
}

fn draw_start<DB: DrawingBackend, CT: CoordTranslate>(area: &DrawingArea<DB, CT>, at: CT::From) -> Result<(), DrawError>
where
    CT::From: Clone,
{
    area.draw(
        &(EmptyElement::at(at)
            + Circle::new((0, 0), 8, WHITE.filled())
            + Circle::new((0, 0), 8, BLACK.stroke_width(3))),
    )?;
    Ok(())
}

fn draw_goal<DB: DrawingBackend, CT: CoordTranslate>(area: &DrawingArea<DB, CT>, at: CT::From) -> Result<(), DrawError>
where
    CT::From: Clone,
{
    area.draw(
        &(EmptyElement::at(at)
            + Rectangle::new([(-8, -8), (8, 8)], BLACK.filled())
            + Rectangle::new([(-4, -4), (4, 4)], WHITE.filled())),
    )?;
    Ok(())
}

/// A vertical colour bar for `stops` over `range`, its axis on the right, described by `label`.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    stops: &[(f64, [u8; 3])],
    (lo, hi): (f64, f64),
    label: &str,
) -> Result<(), DrawError> {
    let span = safe_span(lo, hi);
    let decimals = if span < 0.1 {
        3
    } else if span < 10.0 {
        2
    } else {
        0
    };
    let fmt = |v: &f64| {
        if v.abs() >= 1e7 { format!("{v:.2e}") } else { format!("{:.decimals$}", v + 0.0) }
    };
    colour_bar_with(area, stops, (lo, hi), label, &fmt)
}

/// At most this many ticks on an axis computed by [`axis_ticks`].
const MAX_TICKS: usize = 8;

/// `hi - lo` without overflow: the difference scaled by the larger magnitude, scaled back, so that it is
/// `f64::MAX` rather than infinite for `-1e308..1e308` (NaN if either end is not finite).
fn safe_span(lo: f64, hi: f64) -> f64 {
    if !(lo.is_finite() && hi.is_finite()) {
        return f64::NAN;
    }
    let s = lo.abs().max(hi.abs());
    if s == 0.0 {
        return 0.0;
    }
    ((hi / s - lo / s) * s).clamp(-f64::MAX, f64::MAX)
}

/// Where `v` lies in `lo..=hi`, as a fraction (0.5 if the range is empty or not finite), computed on values
/// scaled by the largest magnitude, so that it cannot overflow.
fn fraction(v: f64, (lo, hi): (f64, f64)) -> f64 {
    let s = lo.abs().max(hi.abs()).max(v.abs());
    if !(s.is_finite() && s > 0.0) {
        return 0.5;
    }
    let (v, lo, hi) = (v / s, lo / s, hi / s);
    if hi > lo { (v - lo) / (hi - lo) } else { 0.5 }
}

/// Tick values for an axis over `lo..=hi`: at most [`MAX_TICKS`] multiples of a round step (1, 2, 2.5 or 5
/// times a power of ten), finite, increasing. A single tick (`lo`, or none if `lo` is not finite) when the
/// range is empty, not finite, or too narrow for distinct ticks at `f64` precision.
fn axis_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let single = if lo.is_finite() { vec![lo] } else { vec![] };
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return single;
    }
    // Work on values scaled by the largest magnitude (in [-1, 1]): nothing can overflow.
    let s = lo.abs().max(hi.abs());
    let (a, b) = (lo / s, hi / s);
    if b - a < 1e-12 {
        return single;
    }
    // A round step in the values' units: at most 2 * f64::MAX / 7 before rounding, so finite.
    let mut step = nice_width((b - a) / (MAX_TICKS - 1) as f64 * s);
    let mut ticks = Vec::new();
    for _ in 0..4 {
        let (k0, k1) = ((lo / step).ceil(), (hi / step).floor());
        if step.is_finite() && k1 - k0 + 1.0 <= MAX_TICKS as f64 {
            ticks = (0..=(k1 - k0).max(-1.0) as i64).map(|i| (k0 + i as f64) * step).collect();
            break;
        }
        step = nice_width(step * 1.5);
    }
    ticks.retain(|t: &f64| t.is_finite());
    ticks.dedup();
    if ticks.is_empty() { single } else { ticks }
}

/// [`colour_bar`] with the tick labels written by `fmt`.
///
/// The bar is drawn on a normalised axis (`0..1`) and its ticks ([`axis_ticks`]) are placed by hand, so that
/// any finite range, however large or small, draws in bounded time.
fn colour_bar_with<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    stops: &[(f64, [u8; 3])],
    (lo, hi): (f64, f64),
    label: &str,
    fmt: &dyn Fn(&f64) -> String,
) -> Result<(), DrawError> {
    let (bar_area, _) = area.split_horizontally(140);
    let mut chart = ChartBuilder::on(&bar_area)
        .set_label_area_size(LabelAreaPosition::Right, 92)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(0)
        .y_desc(label)
        .axis_desc_style((FAMILY, 19))
        .draw()?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let (pw, ph) = (pw.max(1), ph.max(1));
    let mut buf = Vec::with_capacity((pw * ph * 3) as usize);
    for y in 0..ph {
        let rgb = ramp(stops, 1.0 - (y as f64 + 0.5) / ph as f64);
        for _ in 0..pw {
            buf.extend_from_slice(&rgb);
        }
    }
    if let Some(img) = BitMapElement::with_owned_buffer((0.0, 1.0), (pw, ph), buf) {
        chart.draw_series(std::iter::once(img))?;
    }
    chart.draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (1.0, 1.0)], BLACK.stroke_width(1))))?;
    let font = TextStyle::from((FAMILY, 17).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let ticks = axis_ticks(lo, hi);
    for t in &ticks {
        let f = if ticks.len() == 1 { 0.5 } else { fraction(*t, (lo, hi)).clamp(0.0, 1.0) };
        chart.plotting_area().draw(
            &(EmptyElement::at((1.0, f))
                + PathElement::new(vec![(0, 0), (6, 0)], BLACK.stroke_width(1))
                + Text::new(fmt(t), (10, 0), font.clone())),
        )?;
    }
    Ok(())
}

/// A legend: one icon and label per line.
fn legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, items: &[(LegendIcon, String)]) -> Result<(), DrawError> {
    let font = TextStyle::from((FAMILY, 20).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    for (k, (icon, label)) in items.iter().enumerate() {
        let y = 14 + 32 * k as i32;
        match icon {
            LegendIcon::Square(c) => {
                area.draw(&Rectangle::new([(6, y - 10), (28, y + 10)], c.filled()))?;
                area.draw(&Rectangle::new([(6, y - 10), (28, y + 10)], BLACK.stroke_width(1)))?;
            }
            LegendIcon::Line(c) => area.draw(&PathElement::new(vec![(4, y), (30, y)], c.stroke_width(3)))?,
            LegendIcon::Start => draw_start(area, (17, y))?,
            LegendIcon::Goal => draw_goal(area, (17, y))?,
            LegendIcon::Arrow => {
                area.draw(&PathElement::new(vec![(4, y), (24, y)], ARROW.stroke_width(2)))?;
                area.draw(&Polygon::new(vec![(31, y), (22, y - 5), (22, y + 5)], ARROW.filled()))?;
            }
            LegendIcon::Text => {}
        }
        area.draw(&Text::new(label.as_str(), (40, y), font.clone()))?;
    }
    Ok(())
}

/// The colour at `t` in `0..=1` of a piecewise-linear ramp.
fn ramp(stops: &[(f64, [u8; 3])], t: f64) -> [u8; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let k = stops.iter().rposition(|&(s, _)| s <= t).unwrap_or(0).min(stops.len() - 2);
    let ((s0, c0), (s1, c1)) = (stops[k], stops[k + 1]);
    let u = ((t - s0) / (s1 - s0)).clamp(0.0, 1.0);
    std::array::from_fn(|i| (c0[i] as f64 + u * (c1[i] as f64 - c0[i] as f64)).round() as u8)
}

/// `rgb` darkened or lightened by the hillshade factor `f` (1 = flat), with the given strength.
fn shaded(rgb: [u8; 3], f: f64, strength: f64) -> [u8; 3] {
    let f = if f.is_finite() { f } else { 1.0 };
    let k = 1.0 - strength + strength * f;
    rgb.map(|v| (v as f64 * k).round().clamp(0.0, 255.0) as u8)
}

/// The colour of region letter `letter` (A is the first of [`REGION_COLOURS`]).
pub fn region_colour(letter: u8) -> RGBColor {
    let i = letter.to_ascii_uppercase().wrapping_sub(b'A') as usize;
    REGION_COLOURS[i % REGION_COLOURS.len()]
}

fn finite_range(v: &[f64]) -> (f64, f64) {
    finite_range_of(v.iter().copied())
}

/// The smallest and largest finite values, `(0, 1)` if there is none.
fn finite_range_of(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.filter(|x| x.is_finite())
        .fold(None, |acc: Option<(f64, f64)>, x| match acc {
            None => Some((x, x)),
            Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
        })
        .unwrap_or((0.0, 1.0))
}

/// Hillshade factors per cell: the cosine between the surface normal and light from the north-west at 45°
/// elevation, divided by its value on flat ground (so 1 = flat, 0 = in shadow, up to 1.41 facing the light).
/// Slopes are exaggerated so that the median grade becomes about 0.25 (between 1x and 10x): coarse
/// resamplings of a terrain look as legible as the original. NaN where there is no data.
fn hillshade(grid: &Grid, (dx, dy): (f64, f64)) -> Vec<f64> {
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

/// A figure that draws itself on any plotters backend, so one code path writes both the PNG and the SVG.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>;
}

/// Draws `fig` at `size` pixels into `stem.png` and `stem.svg`.
fn render(fig: &impl Figure, size: (u32, u32), stem: &Path) -> Result<Vec<PathBuf>, Error> {
    ensure_font();
    let png = with_ext(stem, "png");
    let svg = with_ext(stem, "svg");
    let fail = |file: &Path, e: DrawError| Error::Plot { file: file.display().to_string(), msg: e.0 };
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        fig.draw(&root).and_then(|()| Ok(root.present()?)).map_err(|e| fail(&png, e))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        fig.draw(&root).and_then(|()| Ok(root.present()?)).map_err(|e| fail(&svg, e))?;
    }
    // plotters writes embedded rasters as `data:png;base64`; the standard media type is `image/png`.
    let io = |source| Error::Io { file: svg.display().to_string(), source };
    let text = std::fs::read_to_string(&svg).map_err(io)?;
    std::fs::write(&svg, text.replace("href=\"data:png;base64,", "href=\"data:image/png;base64,")).map_err(io)?;
    Ok(vec![png, svg])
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

/// Occupation colours of [`plot_policy`], few to many expected visits (light yellow to blue, light enough
/// everywhere for the dark arrows to stand out).
const OCCUPATION_STOPS: [(f64, [u8; 3]); 4] =
    [(0.0, [255, 250, 190]), (0.35, [190, 230, 150]), (0.7, [95, 195, 200]), (1.0, [60, 130, 200])];

/// The arrows' colour.
const ARROW: RGBColor = RGBColor(25, 25, 25);

/// Cells with fewer expected visits than this fraction of the largest are drawn as unvisited (no shading,
/// no arrow): the exact occupation is positive almost everywhere a slip can lead.
pub const POLICY_VISIT_FLOOR: f64 = 1e-3;

/// At most this many arrows along each side of a [`plot_policy`] figure: larger grids get one arrow per
/// block of cells.
pub const MAX_ARROWS_PER_SIDE: usize = 60;

/// What [`plot_policy`] draws over the map.
struct PolicyLayer {
    /// Per cell (row-major): expected visits, NaN for a cell without a policy entry.
    visits: Vec<f64>,
    /// The largest and the smallest shaded number of visits (`max * POLICY_VISIT_FLOOR`).
    max: f64,
    floor: f64,
    /// Cells per arrow along each side.
    stride: usize,
    /// Arrows: centre (column, -row) in map coordinates, the move (index into [`crate::MOVES`]).
    arrows: Vec<(f64, f64, usize)>,
}

impl PolicyLayer {
    /// The position of cell `i` on the log colour scale, `None` if it is below the floor.
    fn shade_t(&self, i: usize) -> Option<f64> {
        let v = self.visits[i];
        (v >= self.floor).then(|| {
            let (lo, hi) = (self.floor.log10(), self.max.log10());
            if hi > lo { (v.log10() - lo) / (hi - lo) } else { 1.0 }
        })
    }
}

/// Darkens the pixels of `buf` (`pw x ph`, columns of the pixels `cols`) where the region letter changes to
/// the right or below, between cells that have a state.
fn region_borders(buf: &mut [u8], (pw, ph): (u32, u32), cols: &[usize], w: &Layout) {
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
fn draw_region_letters<DB: DrawingBackend>(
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
fn draw_arrows<DB: DrawingBackend>(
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
        let (_, dr, dc) = crate::MOVES[m];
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
/// entries; `move` an index into [`crate::MOVES`]: up, down, left, right), the cell is shaded by its expected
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
        if m >= crate::MOVES.len() {
            return Err(bad(format!("{at} has move {m}, expected 0..{} (up, down, left, right)", crate::MOVES.len())));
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

/// One panel of [`plot_histograms`], binned.
struct HistPanel<'a> {
    name: &'a str,
    /// Bin edges `start + k * width`, counts per bin.
    start: f64,
    width: f64,
    counts: Vec<usize>,
    mean: f64,
    bound: Option<f64>,
    samples: usize,
}

/// Bins `samples` (finite, not empty): integer-valued samples get integer bins centred on integers; others
/// about Rice's `2 n^(1/3)` bins (10 to 60).
fn bin(samples: &[f64]) -> (f64, f64, Vec<usize>) {
    let (lo, hi) = finite_range(samples);
    let target = (2.0 * (samples.len() as f64).cbrt()).ceil().clamp(10.0, 60.0);
    let integer = samples.iter().all(|v| v.fract() == 0.0 && v.abs() < 1e15);
    let (start, width) = if integer {
        // The lattice the samples lie on (path lengths on a grid all have the parity of the start-goal
        // distance): bins are whole multiples of its step, each lattice point inside a bin, not on an edge.
        let step = samples.iter().fold(0u64, |g, &v| gcd(g, (v - lo) as u64)).max(1) as f64;
        let m = nice_width((hi - lo + step) / step / target).ceil().max(1.0);
        (lo - step / 2.0, m * step)
    } else if hi > lo {
        let w = nice_width(safe_span(lo, hi) / target);
        ((lo / w).floor() * w, w)
    } else {
        (lo - 0.5, 0.1)
    };
    // Bin indices from values divided by the width first, so that no difference overflows; at most 4 times
    // the target number of bins whatever rounding does.
    let index = |v: f64| (v / width - start / width).floor().max(0.0);
    let n = (index(hi) + 1.0).clamp(1.0, 4.0 * target) as usize;
    let mut counts = vec![0; n];
    for &v in samples {
        counts[(index(v) as usize).min(n - 1)] += 1;
    }
    (start, width, counts)
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The smallest of 1, 2, 2.5, 5 times a power of ten that is at least `w` (`w > 0`).
fn nice_width(w: f64) -> f64 {
    if !(w.is_finite() && w > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(w.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * p).find(|&v| v >= w * (1.0 - 1e-12)).unwrap_or(10.0 * p)
}

/// What [`plot_histograms`] draws.
struct Histograms<'a> {
    title: &'a str,
    panels: Vec<HistPanel<'a>>,
}

const HIST_PANEL_HEIGHT: u32 = 420;

impl Figure for Histograms<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        root.fill(&WHITE)?;
        let body = root.titled(self.title, (FAMILY, 26))?;
        let areas = body.split_evenly((self.panels.len(), 1));
        for (area, p) in areas.iter().zip(&self.panels) {
            let end = p.start + p.width * p.counts.len() as f64;
            let (mut x0, mut x1) = (p.start, end);
            if let Some(b) = p.bound {
                (x0, x1) = (x0.min(b), x1.max(b));
            }
            let pad = 0.04 * (x1 - x0).max(1e-9);
            let top = *p.counts.iter().max().unwrap_or(&1) as f64 * 1.45;
            let mut chart = ChartBuilder::on(area)
                .margin(16)
                .x_label_area_size(52)
                .y_label_area_size(80)
                .build_cartesian_2d((x0 - pad)..(x1 + pad), 0.0..top.max(1.0))?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_desc(p.name)
                .y_desc("trajectories")
                .label_style((FAMILY, 17))
                .axis_desc_style((FAMILY, 19))
                .x_label_formatter(&|v| short(*v))
                .y_label_formatter(&|v| format!("{v:.0}"))
                .light_line_style(WHITE.mix(0.0))
                .bold_line_style(RGBColor(215, 215, 215))
                .draw()?;
            let fill = RGBColor(90, 140, 200);
            chart
                .draw_series(p.counts.iter().enumerate().filter(|&(_, &n)| n > 0).map(|(k, &n)| {
                    let a = p.start + p.width * k as f64;
                    Rectangle::new([(a, 0.0), (a + p.width, n as f64)], fill.filled())
                }))?
                .label(format!("{} trajectories (bins of {})", p.samples, short(p.width)))
                .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 20, y + 7)], fill.filled()));
            chart.draw_series(p.counts.iter().enumerate().filter(|&(_, &n)| n > 0).map(|(k, &n)| {
                let a = p.start + p.width * k as f64;
                Rectangle::new([(a, 0.0), (a + p.width, n as f64)], WHITE.stroke_width(1))
            }))?;
            if let Some(b) = p.bound {
                let red = RGBColor(210, 30, 30);
                chart
                    .draw_series(LineSeries::new(vec![(b, 0.0), (b, top)], red.stroke_width(4)))?
                    .label(format!("bound on the mean {}", short(b)))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(3)));
            }
            // The mean over the bound (dashes, so that both stay visible where they coincide), with a marker on
            // top.
            let mean = p.mean;
            chart
                .draw_series(DashedLineSeries::new(vec![(mean, 0.0), (mean, top)], 8, 6, BLACK.stroke_width(2)))?
                .label(format!("mean {}", short(mean)))
                .legend(|(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (8, 0)], BLACK.stroke_width(2))
                        + PathElement::new(vec![(13, 0), (20, 0)], BLACK.stroke_width(2))
                });
            chart.plotting_area().draw(
                &(EmptyElement::at((mean, top)) + Polygon::new(vec![(-7, 0), (7, 0), (0, 11)], BLACK.filled())),
            )?;
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FAMILY, 18))
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .draw()?;
        }
        Ok(())
    }
}

/// A number for a legend: up to 4 significant digits, no trailing zeros.
fn short(v: f64) -> String {
    let digits = if v.abs() >= 1000.0 {
        0
    } else if v.abs() >= 100.0 {
        1
    } else if v.abs() >= 1.0 {
        2
    } else {
        4
    };
    let s = format!("{v:.digits$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// The largest magnitude of a sample or bound of [`plot_histograms`]: axes over wider ranges would overflow.
const MAX_HIST_VALUE: f64 = 1e300;

/// Histograms of samples (for example a cost per simulated trajectory), one panel per series, stacked:
/// `(name, samples, bound)`; the mean is drawn as a dashed black line and the bound, if any (a bound on the
/// mean, drawn where it lies), as a red line. Integer-valued samples (path lengths) get integer-aligned bins.
/// Writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] if there is no series, a series has no sample, a sample or a bound is not finite or
/// beyond `1e300` in magnitude (naming the series and the sample), or if a file cannot be drawn or written.
pub fn plot_histograms(
    title: &str,
    series: &[(&str, &[f64], Option<f64>)],
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let bad = |msg: String| Error::Plot { file: with_ext(stem, "png").display().to_string(), msg };
    if series.is_empty() {
        return Err(bad("no series to plot, expected at least one".into()));
    }
    let mut panels = Vec::with_capacity(series.len());
    for &(name, samples, bound) in series {
        if samples.is_empty() {
            return Err(bad(format!("series '{name}' has no sample, expected at least one")));
        }
        if let Some(i) = samples.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("series '{name}' sample {i} is {}, expected a finite number", samples[i])));
        }
        if let Some(b) = bound.filter(|b| !b.is_finite()) {
            return Err(bad(format!("series '{name}' has bound {b}, expected a finite number")));
        }
        if let Some(i) = samples.iter().position(|v| v.abs() > MAX_HIST_VALUE) {
            return Err(bad(format!(
                "series '{name}' sample {i} is {:e}, expected at most 1e300 in magnitude (the axis would overflow)",
                samples[i]
            )));
        }
        if let Some(b) = bound.filter(|b| b.abs() > MAX_HIST_VALUE) {
            return Err(bad(format!(
                "series '{name}' has bound {b:e}, expected at most 1e300 in magnitude (the axis would overflow)"
            )));
        }
        let (start, width, counts) = bin(samples);
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        panels.push(HistPanel { name, start, width, counts, mean, bound, samples: samples.len() });
    }
    let fig = Histograms { title, panels };
    render(&fig, (960, 50 + HIST_PANEL_HEIGHT * series.len() as u32), stem)
}

/// Line colours of [`plot_loglog`], one per series (cycling).
const SERIES_COLOURS: [RGBColor; 6] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 90, 200),
    RGBColor(40, 150, 60),
    RGBColor(130, 40, 170),
    RGBColor(230, 120, 0),
    RGBColor(0, 0, 0),
];

/// A tick label of a log axis: plain digits from 0.01 to 9,999, powers of ten written `1e4` beyond.
fn log_tick(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    if (0.01..1e4).contains(&v) {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let e = v.log10().floor();
        let m = v / 10f64.powf(e);
        if (m - 1.0).abs() < 1e-9 { format!("1e{e:.0}") } else { format!("{m:.1}e{e:.0}") }
    }
}

/// The decade-aligned range `[10^floor(log10 lo), 10^ceil(log10 hi)]` (one more decade each side if it
/// would be empty).
///
/// The decades are clamped to `1e-307..=1e308` (normal, finite `f64`), so that the axis stays finite even
/// for points near the ends of the `f64` range (those beyond are clipped).
fn decades(lo: f64, hi: f64) -> (f64, f64) {
    let (a, b) = (lo.log10().floor(), hi.log10().ceil());
    let (a, b) = if a < b { (a, b) } else { (a - 1.0, b + 1.0) };
    let (a, b) = (a.clamp(-307.0, 307.0), b.clamp(-306.0, 308.0));
    let b = if b > a { b } else { a + 1.0 };
    (10f64.powf(a), 10f64.powf(b))
}

/// What [`plot_loglog`] draws, on any backend.
struct LogLog<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [(&'a str, Vec<(f64, f64)>)],
    x_range: (f64, f64),
    y_range: (f64, f64),
}

impl Figure for LogLog<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        // The axes are linear in log10 units, labelled at whole decades: plotters' own log scale generates its
        // key points decade by decade and does not finish over the hundreds of decades of f64's range.
        let (x_range, y_range) = (self.x_range, self.y_range);
        let lg = |r: (f64, f64)| r.0.log10()..r.1.log10();
        let decade =
            |v: &f64| if (v - v.round()).abs() < 1e-6 { log_tick(10f64.powf(v.round())) } else { String::new() };
        let labels = |r: (f64, f64)| ((r.1.log10() - r.0.log10()).round().clamp(1.0, 11.0) as usize) + 1;
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FAMILY, 26))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(80)
            .build_cartesian_2d(lg(x_range), lg(y_range))?;
        chart
            .configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .label_style((FAMILY, 17))
            .axis_desc_style((FAMILY, 19))
            .x_labels(labels(x_range))
            .y_labels(labels(y_range))
            .x_label_formatter(&decade)
            .y_label_formatter(&decade)
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(200, 200, 200))
            .draw()?;
        for (k, (name, points)) in self.series.iter().enumerate() {
            let colour = SERIES_COLOURS[k % SERIES_COLOURS.len()];
            let points: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x.log10(), y.log10())).collect();
            chart
                .draw_series(LineSeries::new(points.iter().copied(), colour.stroke_width(2)))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3)));
            chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font((FAMILY, 18))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}

/// A log-log line plot: one line with point markers per series, a legend (lower right, where rising curves
/// leave room), axes over whole decades. Writes `stem.png` and `stem.svg` (the directory must exist) and
/// returns them.
///
/// `series` are `(name, points)`; points are `(x, y)` drawn in the given order, so sort them by `x` for a
/// line that goes left to right. A series may be empty (it still gets a legend entry); leave out points that
/// have no value (a measurement that was not made) rather than passing zero.
///
/// # Errors
/// [`Error::Plot`] if no series has a point, if a coordinate is not a finite number `> 0` (naming the series
/// and the point), or if a file cannot be drawn or written.
///
/// # Example
/// ```no_run
/// let series = vec![("quadratic", vec![(1.0, 1.0), (10.0, 100.0), (100.0, 10_000.0)])];
/// terrain::plot::plot_loglog("y = x^2", "x", "y", &series, std::path::Path::new("out/square"))?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn plot_loglog(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, Vec<(f64, f64)>)],
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let png = with_ext(stem, "png");
    let bad = |msg: String| Error::Plot { file: png.display().to_string(), msg };
    let mut range: Option<(f64, f64, f64, f64)> = None;
    for (name, points) in series {
        for (i, &(x, y)) in points.iter().enumerate() {
            if !(x.is_finite() && x > 0.0 && y.is_finite() && y > 0.0) {
                return Err(bad(format!(
                    "series '{name}' point {i} is ({x}, {y}), expected finite coordinates > 0 for a log-log plot"
                )));
            }
            range = Some(match range {
                None => (x, x, y, y),
                Some((x0, x1, y0, y1)) => (x0.min(x), x1.max(x), y0.min(y), y1.max(y)),
            });
        }
    }
    let Some((x0, x1, y0, y1)) = range else {
        return Err(bad(format!("no points to plot in {} series, expected at least one", series.len())));
    };
    let (x_range, y_range) = (decades(x0, x1), decades(y0, y1));
    let fig = LogLog { title, x_label, y_label, series, x_range, y_range };
    render(&fig, (960, 640), stem)
}

/// What [`plot_curve`] draws: a piecewise-linear curve with its breakpoints, solves, infeasible ranges and
/// one marked base point.
#[derive(Debug, Clone, Default)]
pub struct CurvePlot {
    /// The title.
    pub title: String,
    /// The x axis.
    pub x_label: String,
    /// The y axis.
    pub y_label: String,
    /// The x range of the axes.
    pub x_range: (f64, f64),
    /// The curve's vertices, by increasing x (drawn as a line).
    pub line: Vec<(f64, f64)>,
    /// Breakpoints, each with a label drawn beside it (for example its slopes).
    pub breakpoints: Vec<(f64, f64, String)>,
    /// Other solved points (small open circles).
    pub solves: Vec<(f64, f64)>,
    /// Infeasible x ranges (shaded).
    pub infeasible: Vec<(f64, f64)>,
    /// Feasible x ranges where the curve is not known (shaded in another colour; the line is not drawn there).
    pub unsolved: Vec<(f64, f64)>,
    /// The base experiment's point, with a label.
    pub base: Option<(f64, f64, String)>,
    /// A text line under the title (for example the slopes of the pieces).
    pub note: String,
}

impl Figure for CurvePlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        root.fill(&WHITE)?;
        let ys = self.line.iter().chain(&self.solves).map(|p| p.1).chain(self.breakpoints.iter().map(|b| b.1));
        let (mut y0, mut y1) = finite_range_of(ys);
        if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
            (y0, y1) = (y0 - 1.0, y0 + 1.0);
        }
        let pad = 0.08 * (y1 - y0);
        let (y0, y1) = (y0 - pad, y1 + 2.0 * pad);
        let (x0, x1) = self.x_range;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title.as_str(), (FAMILY, 26))
            .margin(18)
            .x_label_area_size(56)
            .y_label_area_size(84)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style((FAMILY, 17))
            .axis_desc_style((FAMILY, 19))
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()?;
        let grey = RGBColor(215, 215, 215);
        for (k, &(a, b)) in self.infeasible.iter().enumerate() {
            let r = chart.draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], grey.mix(0.8).filled())))?;
            if k == 0 {
                r.label("infeasible")
                    .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 20, y + 7)], grey.filled()));
            }
        }
        let amber = RGBColor(255, 200, 120);
        for (k, &(a, b)) in self.unsolved.iter().enumerate() {
            let r = chart.draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], amber.mix(0.6).filled())))?;
            if k == 0 {
                r.label("not solved (the solver failed)")
                    .legend(move |(x, y)| Rectangle::new([(x, y - 7), (x + 20, y + 7)], amber.filled()));
            }
        }
        let line = SERIES_COLOURS[1];
        // One polyline per stretch between unsolved ranges.
        let inside = |a: f64, b: f64| self.unsolved.iter().any(|&(u, v)| a >= u && b <= v);
        let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for w in self.line.windows(2) {
            let piece = pieces.last_mut().expect("one piece at least");
            if inside(w[0].0, w[1].0) {
                pieces.push(Vec::new());
                continue;
            }
            if piece.is_empty() {
                piece.push(w[0]);
            }
            piece.push(w[1]);
        }
        if self.line.len() == 1 {
            pieces[0].push(self.line[0]);
        }
        for (k, piece) in pieces.iter().filter(|p| !p.is_empty()).enumerate() {
            let r = chart.draw_series(LineSeries::new(piece.iter().copied(), line.stroke_width(3)))?;
            if k == 0 {
                r.label("optimal value (exact)")
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line.stroke_width(3)));
            }
        }
        chart
            .draw_series(self.solves.iter().map(|&p| Circle::new(p, 4, BLACK.stroke_width(1))))?
            .label("solves")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.stroke_width(1)));
        let red = SERIES_COLOURS[0];
        let radius = if self.breakpoints.len() > 12 { 4 } else { 7 };
        if !self.breakpoints.is_empty() {
            chart
                .draw_series(self.breakpoints.iter().map(|b| Circle::new((b.0, b.1), radius, red.filled())))?
                .label("breakpoints")
                .legend(move |(x, y)| Circle::new((x + 10, y), 6, red.filled()));
        }
        let font = TextStyle::from((FAMILY, 16).into_font()).pos(Pos::new(HPos::Left, VPos::Bottom));
        for b in self.breakpoints.iter().filter(|b| !b.2.is_empty()) {
            chart
                .plotting_area()
                .draw(&(EmptyElement::at((b.0, b.1)) + Text::new(b.2.clone(), (8, -8), font.clone())))?;
        }
        if let Some((x, y, label)) = &self.base {
            let green = SERIES_COLOURS[2];
            chart
                .draw_series(std::iter::once(TriangleMarker::new((*x, *y), 9, green.filled())))?
                .label(label.as_str())
                .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 7, green.filled()));
        }
        if !self.note.is_empty() {
            let font = TextStyle::from((FAMILY, 16).into_font()).pos(Pos::new(HPos::Left, VPos::Top));
            chart.plotting_area().draw(&(EmptyElement::at((x0, y1)) + Text::new(self.note.clone(), (8, 6), font)))?;
        }
        // Rising curves leave the lower right empty, falling ones the upper right.
        let rising = self.line.last().zip(self.line.first()).is_some_and(|(l, f)| l.1 > f.1);
        chart
            .configure_series_labels()
            .position(if rising { SeriesLabelPosition::LowerRight } else { SeriesLabelPosition::UpperRight })
            .label_font((FAMILY, 17))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}

/// A trade-off curve: the line through the vertices, breakpoints (filled, labelled), the other solves (open
/// circles), infeasible ranges shaded, the base point as a triangle. Writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] if the x range is empty or not finite, or a file cannot be drawn or written.
pub fn plot_curve(fig: &CurvePlot, stem: &Path) -> Result<Vec<PathBuf>, Error> {
    let (x0, x1) = fig.x_range;
    if !(x0.is_finite() && x1.is_finite() && x1 > x0) {
        let file = with_ext(stem, "png").display().to_string();
        return Err(Error::Plot { file, msg: format!("x range [{x0}, {x1}] is empty or not finite") });
    }
    render(fig, (960, 640), stem)
}

/// A polyline of a contour: points `(x, y)` in order.
pub type Polyline = Vec<(f64, f64)>;

/// What [`plot_heatmap`] draws: values on a grid (NaN = infeasible) with contour lines.
#[derive(Debug, Clone, Default)]
pub struct HeatmapPlot {
    /// The title.
    pub title: String,
    /// The x axis.
    pub x_label: String,
    /// The y axis.
    pub y_label: String,
    /// The colour bar's label.
    pub value_label: String,
    /// Column centres, increasing.
    pub xs: Vec<f64>,
    /// Row centres, increasing.
    pub ys: Vec<f64>,
    /// `values[row][col]`; NaN where infeasible.
    pub values: Vec<Vec<f64>>,
    /// Contour lines: `(level, polylines)`.
    pub contours: Vec<(f64, Vec<Polyline>)>,
    /// The base experiment's point.
    pub base: Option<(f64, f64)>,
}

/// The colours of [`plot_heatmap`] (low to high).
const HEAT_STOPS: [(f64, [u8; 3]); 4] =
    [(0.0, [255, 255, 204]), (0.35, [253, 174, 97]), (0.7, [215, 48, 39]), (1.0, [103, 0, 13])];

impl Figure for HeatmapPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        root.fill(&WHITE)?;
        let (main, side) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(SIDE_PANEL));
        let half = |v: &[f64], k: usize| -> (f64, f64) {
            let n = v.len();
            let d = |i: usize| {
                if n > 1 {
                    (v[(i + 1).min(n - 1)] - v[i.saturating_sub(1)]) / if i == 0 || i == n - 1 { 2.0 } else { 4.0 }
                } else {
                    0.5
                }
            };
            (v[k] - d(k), v[k] + d(k))
        };
        let (x0, x1) = (half(&self.xs, 0).0, half(&self.xs, self.xs.len() - 1).1);
        let (y0, y1) = (half(&self.ys, 0).0, half(&self.ys, self.ys.len() - 1).1);
        let mut chart = ChartBuilder::on(&main)
            .caption(self.title.as_str(), (FAMILY, 24))
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style((FAMILY, 17))
            .axis_desc_style((FAMILY, 19))
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
            .draw()?;
        let range = finite_range_of(self.values.iter().flatten().copied());
        let hatch = RGBColor(190, 190, 190);
        for (r, row) in self.values.iter().enumerate() {
            let (ya, yb) = half(&self.ys, r);
            for (c, &v) in row.iter().enumerate() {
                let (xa, xb) = half(&self.xs, c);
                let colour = if v.is_finite() {
                    let [r, g, b] = ramp(&HEAT_STOPS, fraction(v, range));
                    RGBColor(r, g, b)
                } else {
                    hatch
                };
                chart.draw_series(std::iter::once(Rectangle::new([(xa, ya), (xb, yb)], colour.filled())))?;
            }
        }
        let font = TextStyle::from((FAMILY, 15).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
        for (level, lines) in &self.contours {
            for line in lines {
                chart.draw_series(std::iter::once(PathElement::new(line.clone(), BLACK.stroke_width(1))))?;
                if let Some(&p) = line.get(line.len() / 2) {
                    chart.plotting_area().draw(
                        &(EmptyElement::at(p)
                            + Rectangle::new([(-18, -8), (18, 8)], WHITE.mix(0.8).filled())
                            + Text::new(short(*level), (0, 0), font.clone())),
                    )?;
                }
            }
        }
        if let Some(b) = self.base {
            chart.draw_series(std::iter::once(TriangleMarker::new(b, 9, SERIES_COLOURS[2].filled())))?;
        }
        let (bar, rest) = side.split_vertically(side.dim_in_pixel().1 * 2 / 3);
        colour_bar(&bar.margin(60, 10, 10, 10), &HEAT_STOPS, range, &self.value_label)?;
        let items = vec![
            (LegendIcon::Square(hatch), "infeasible".to_string()),
            (LegendIcon::Line(BLACK), "contour".to_string()),
        ];
        legend(&rest.margin(10, 0, 10, 0), &items)?;
        if self.base.is_some() {
            rest.draw(&TriangleMarker::new((17, 78), 8, SERIES_COLOURS[2].filled()))?;
            let f = TextStyle::from((FAMILY, 20).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
            rest.draw(&Text::new("base experiment", (40, 78), f))?;
        }
        Ok(())
    }
}

/// A heat map of values over a grid (infeasible cells grey) with labelled contour lines and a colour bar.
/// Writes `stem.png` and `stem.svg`.
///
/// # Errors
/// [`Error::Plot`] if the grid is empty or its shape does not match, or a file cannot be drawn or written.
pub fn plot_heatmap(fig: &HeatmapPlot, stem: &Path) -> Result<Vec<PathBuf>, Error> {
    let ok = !fig.xs.is_empty()
        && !fig.ys.is_empty()
        && fig.values.len() == fig.ys.len()
        && fig.values.iter().all(|r| r.len() == fig.xs.len());
    if !ok {
        let file = with_ext(stem, "png").display().to_string();
        return Err(Error::Plot { file, msg: "the grid is empty or its rows do not match its columns".into() });
    }
    render(fig, (1100, 700), stem)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Rect, Region, World, WorldConfig, build_world};
    use lcmdp::{ChoiceId, StateId};
    use std::collections::BinaryHeap;

    fn out_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("terrain-plots-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn check_files(files: &[PathBuf], min_png: u64) {
        assert_eq!(files.len(), 2);
        let png = std::fs::read(&files[0]).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() as u64 > min_png, "{:?}: {}", files[0], png.len());
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("data:image/png;base64,"), "{:?}", files[1]);
        assert!(
            svg.len() < 3_000_000,
            "{:?} is {} bytes: the raster should be one embedded image",
            files[1],
            svg.len()
        );
    }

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

    /// The paper's setting on the shipped map: the whole Jacksboro terrain resampled to 50 x 51 cells, start
    /// top right, goal bottom left (Manhattan distance 49 + 50 = 99, as in the paper), regions A-D.
    fn paper_world() -> World {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/maps/jacksboro_fault_dem.asc");
        let grid = Grid::read_asc(&path).unwrap().resample(50, 51).unwrap();
        let mut cfg = WorldConfig::new(Cell::new(0, 50), Rect::cell(Cell::new(49, 0)));
        cfg.regions.rects = vec![
            Region { letter: 'B', rect: Rect::new(0..25, 0..25) },
            Region { letter: 'C', rect: Rect::new(25..50, 25..51) },
            Region { letter: 'D', rect: Rect::new(30..50, 0..20) },
        ];
        build_world(&grid, &cfg).unwrap()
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
    fn loglog_plot_files_ticks_and_errors() {
        let dir = out_dir("loglog");
        // Two power laws over four decades (y = x^1.5 and y = x / 10), one empty series.
        let a: Vec<(f64, f64)> = [1e3, 1e4, 1e5, 1e6].iter().map(|&x: &f64| (x, x.powf(1.5))).collect();
        let b: Vec<(f64, f64)> = [1e3, 1e4].iter().map(|&x| (x, x / 10.0)).collect();
        let files = plot_loglog("t", "x", "y", &[("a", a), ("b", b), ("none", vec![])], &dir.join("ll")).unwrap();
        assert_eq!(files.len(), 2);
        let png = std::fs::read(&files[0]).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 5_000, "{}", png.len());
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        // The legend names every series; the x axis spans whole decades 1e3..1e6 (ticks written "1e6").
        // plotters writes each text element as `<text ...>\nTEXT\n</text>`.
        assert!(svg.starts_with("<svg") && svg.contains("\na\n</text>") && svg.contains("\nnone\n</text>"), "legend");
        assert!(svg.contains("1e6"), "no 1e6 tick");
        let err = plot_loglog("t", "x", "y", &[("a", vec![(1.0, 0.0)])], &dir.join("bad")).unwrap_err().to_string();
        assert!(err.contains("series 'a' point 0 is (1, 0), expected finite coordinates > 0"), "{err}");
        let err = plot_loglog("t", "x", "y", &[("a", vec![])], &dir.join("empty")).unwrap_err().to_string();
        assert!(err.contains("no points to plot in 1 series"), "{err}");
        // Extreme ranges (the smallest positive double to the largest) draw in bounded time.
        let t = std::time::Instant::now();
        let wide = vec![(f64::MIN_POSITIVE, 5e-324_f64.max(1e-300)), (f64::MAX, f64::MAX)];
        let files = plot_loglog("t", "x", "y", &[("wide", wide)], &dir.join("wide")).unwrap();
        assert_eq!(files.len(), 2);
        assert!(t.elapsed().as_secs() < 60, "{:?}", t.elapsed());
        let _ = std::fs::remove_dir_all(dir);
    }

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

    #[test]
    fn histograms_files_bins_and_input_checks() {
        let dir = out_dir("hist");
        // Odd path lengths 99..=181 (a grid's parity): bins are even, every length inside a bin.
        let lengths: Vec<f64> = (0..1000).map(|i| 99.0 + 2.0 * ((i * 37) % 42) as f64).collect();
        let risks: Vec<f64> = (0..1000).map(|i| 400.0 + ((i * 7919) % 1000) as f64 * 0.4).collect();
        let files =
            plot_histograms("t", &[("length", &lengths, Some(140.0)), ("risk", &risks, None)], &dir.join("h")).unwrap();
        assert_eq!(files.len(), 2);
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("bound on the mean 140") && svg.contains("mean "), "legend");
        let (start, width, counts) = bin(&lengths);
        assert_eq!(width % 2.0, 0.0, "width {width}");
        assert_eq!(counts.iter().sum::<usize>(), 1000);
        for &v in &lengths {
            let f = (v - start) / width;
            assert!(f.fract() > 0.0, "{v} on an edge (start {start}, width {width})");
        }
        let (_, w, c) = bin(&risks);
        assert_eq!(
            (c.iter().sum::<usize>(), [1.0, 2.0, 2.5, 5.0].contains(&(w / 10f64.powf(w.log10().floor())))),
            (1000, true)
        );
        let (_, _, c) = bin(&[3.0; 5]);
        assert_eq!(c, vec![5]);
        // Errors: no series, no sample, a non-finite sample or bound.
        let err = plot_histograms("t", &[], &dir.join("e")).unwrap_err().to_string();
        assert!(err.contains("no series to plot"), "{err}");
        let err = plot_histograms("t", &[("x", &[], None)], &dir.join("e")).unwrap_err().to_string();
        assert!(err.contains("series 'x' has no sample"), "{err}");
        let err = plot_histograms("t", &[("x", &[1.0, f64::INFINITY], None)], &dir.join("e")).unwrap_err().to_string();
        assert!(err.contains("series 'x' sample 1 is inf"), "{err}");
        let err = plot_histograms("t", &[("x", &[1.0], Some(f64::NAN))], &dir.join("e")).unwrap_err().to_string();
        assert!(err.contains("series 'x' has bound NaN"), "{err}");
        let err = plot_histograms("t", &[("x", &[1.0, -1e308], None)], &dir.join("e")).unwrap_err().to_string();
        assert!(err.contains("series 'x' sample 1 is -1e308, expected at most 1e300 in magnitude"), "{err}");
        let err = plot_histograms("t", &[("x", &[1.0], Some(1e308))], &dir.join("e")).unwrap_err().to_string();
        assert!(err.contains("series 'x' has bound 1e308, expected at most 1e300"), "{err}");
        // The widest accepted range bins and draws in bounded time (a hang guard, not a speed check); binning is
        // bounded even far beyond it.
        let t = std::time::Instant::now();
        let files = plot_histograms("t", &[("x", &[-1e300, 1e300], Some(0.0))], &dir.join("wide")).unwrap();
        assert!(files.iter().all(|f| std::fs::metadata(f).is_ok_and(|m| m.len() > 1_000)), "{files:?}");
        assert!(t.elapsed().as_secs() < 20, "{:?}", t.elapsed());
        for v in [vec![-1e308, 1e308, 0.0], vec![1e308; 3]] {
            let (start, width, c) = bin(&v);
            assert!(start.is_finite() && width.is_finite() && width > 0.0 && (1..=240).contains(&c.len()), "{v:?}");
            assert_eq!(c.iter().sum::<usize>(), v.len());
        }
        let _ = std::fs::remove_dir_all(dir);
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
    fn axis_ticks_are_bounded_and_finite() {
        let check = |lo: f64, hi: f64| {
            let t = axis_ticks(lo, hi);
            assert!(!t.is_empty() && t.len() <= MAX_TICKS, "{lo}..{hi}: {t:?}");
            assert!(t.iter().all(|v| v.is_finite()) && t.windows(2).all(|w| w[0] < w[1]), "{lo}..{hi}: {t:?}");
            t
        };
        assert_eq!(check(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(check(-1e308, 1e308).len(), 5);
        assert_eq!(check(-f64::MAX, f64::MAX).len(), 3);
        assert_eq!(check(1e308, 1e308), vec![1e308]);
        assert_eq!(check(1e308, 1e308 * (1.0 + 1e-15)), vec![1e308]);
        assert_eq!(check(3.0, 3.0), vec![3.0]);
        check(1e-300, 2e-300);
        check(-5e-324, 5e-324);
        assert_eq!(axis_ticks(f64::NAN, 1.0), Vec::<f64>::new());
        assert_eq!(axis_ticks(0.0, f64::INFINITY), vec![0.0]);
        assert_eq!(safe_span(-1e308, 1e308), f64::MAX);
        assert_eq!(fraction(0.0, (-1e308, 1e308)), 0.5);
        assert_eq!(fraction(1e308, (-1e308, 1e308)), 1.0);
        assert_eq!(fraction(2.0, (2.0, 2.0)), 0.5);
    }

    #[test]
    fn log_ticks_and_decades() {
        // By hand: plain numbers below 1e5, powers of ten above; ranges snap outwards to decades.
        assert_eq!(log_tick(1000.0), "1000");
        assert_eq!(log_tick(1e4), "1e4");
        assert_eq!(log_tick(0.5), "0.5");
        assert_eq!(log_tick(1e6), "1e6");
        assert_eq!(log_tick(2e6), "2.0e6");
        assert_eq!(log_tick(0.001), "1e-3");
        assert_eq!(decades(1527.0, 1.2e6), (1e3, 1e7));
        assert_eq!(decades(10.0, 10.0), (1.0, 100.0));
        // Clamped to finite, normal decades at the ends of the f64 range.
        assert_eq!(decades(1e-320, f64::MAX), (1e-307, 1e308));
        assert_eq!(decades(f64::MAX, f64::MAX), (1e307, 1e308));
        assert_eq!(decades(5e-324, 5e-324), (1e-307, 1e-306));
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
