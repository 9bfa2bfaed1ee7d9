//! The side panels' pieces, shared by the maps and the heat map: colour bars, legends, the start and goal
//! markers.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::style::{DrawError, FAMILY, axis_ticks, fraction, ramp, safe_span};

/// Width in pixels of the side panel (colour bar, legend) right of a map or heat map.
pub(crate) const SIDE_PANEL: u32 = 250;

/// The arrows' colour.
pub(crate) const ARROW: RGBColor = RGBColor(25, 25, 25);

/// The icon of a [`legend`] line.
pub(crate) enum LegendIcon {
    Square(RGBColor),
    Line(RGBColor),
    Start,
    Goal,
    Arrow,
    /// No icon: a line of text.
    Text,
}

/// The start marker: a white disc ringed in black, centred on `at`.
pub(crate) fn draw_start<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
) -> Result<(), DrawError>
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

/// The goal marker: a black square with a white centre, centred on `at`.
pub(crate) fn draw_goal<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
) -> Result<(), DrawError>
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
pub(crate) fn colour_bar<DB: DrawingBackend>(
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

/// [`colour_bar`] with the tick labels written by `fmt`.
///
/// The bar is drawn on a normalised axis (`0..1`) and its ticks ([`axis_ticks`]) are placed by hand, so that
/// any finite range, however large or small, draws in bounded time.
pub(crate) fn colour_bar_with<DB: DrawingBackend>(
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
pub(crate) fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[(LegendIcon, String)],
) -> Result<(), DrawError> {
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
