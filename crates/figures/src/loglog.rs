//! Log-log line plots (solve time against LP size and the like).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::Error;
use crate::style::{DrawError, FAMILY, Figure, SERIES_COLOURS, log_tick, render, with_ext};

/// The decade-aligned range `[10^floor(log10 lo), 10^ceil(log10 hi)]` (one more decade each side if it
/// would be empty).
///
/// The decades are clamped to `1e-307..=1e308` (normal, finite `f64`), so that the axis stays finite even
/// for points near the ends of the `f64` range (those beyond are clipped).
pub(crate) fn decades(lo: f64, hi: f64) -> (f64, f64) {
    let (a, b) = (lo.log10().floor(), hi.log10().ceil());
    let (a, b) = if a < b { (a, b) } else { (a - 1.0, b + 1.0) };
    let (a, b) = (a.clamp(-307.0, 307.0), b.clamp(-306.0, 308.0));
    let b = if b > a { b } else { a + 1.0 };
    (10f64.powf(a), 10f64.powf(b))
}

/// What [`plot_loglog`] draws, on any backend.
pub(crate) struct LogLog<'a> {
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
/// figures::plot_loglog("y = x^2", "x", "y", &series, std::path::Path::new("out/square"))?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::out_dir;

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
}
