//! Trade-off curves (a piecewise-linear value against one parameter) and heat maps (against two).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::Error;
use crate::panel::{LegendIcon, SIDE_PANEL, colour_bar, legend};
use crate::style::{
    DrawError, FAMILY, Figure, SERIES_COLOURS, finite_range_of, fraction, ramp, render, short, with_ext,
};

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
pub(crate) const HEAT_STOPS: [(f64, [u8; 3]); 4] =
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
