//! Histograms of samples (a cost per simulated trajectory), one panel per series, with the mean, a bound on
//! the mean and the budgets of chance bounds.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::Error;
use crate::style::{DrawError, FAMILY, Figure, finite_range, nice_width, render, safe_span, short, with_ext};

/// One panel of [`plot_histograms`], binned.
pub(crate) struct HistPanel<'a> {
    name: &'a str,
    /// Bin edges `start + k * width`, counts per bin.
    start: f64,
    width: f64,
    counts: Vec<usize>,
    mean: f64,
    bound: Option<f64>,
    /// Chance budgets: where, and the legend.
    budgets: Vec<(f64, String)>,
    samples: usize,
}

/// A chance bound's budget drawn on a histogram ([`plot_histograms_with_budgets`]): a vertical line at `at`
/// with `label` in the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Budget {
    /// The budget, on the samples' axis.
    pub at: f64,
    /// Its legend, for example `P(length <= 150) >= 0.9: exactly 0.9000`.
    pub label: String,
}

/// Bins `samples` (finite, not empty): integer-valued samples get integer bins centred on integers; others
/// about Rice's `2 n^(1/3)` bins (10 to 60).
pub(crate) fn bin(samples: &[f64]) -> (f64, f64, Vec<usize>) {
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

/// The greatest common divisor (`gcd(0, b) = b`).
pub(crate) fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// What [`plot_histograms`] draws.
pub(crate) struct Histograms<'a> {
    title: &'a str,
    panels: Vec<HistPanel<'a>>,
}

/// Height in pixels of one histogram panel.
pub(crate) const HIST_PANEL_HEIGHT: u32 = 420;

impl Figure for Histograms<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        root.fill(&WHITE)?;
        let body = root.titled(self.title, (FAMILY, 26))?;
        let areas = body.split_evenly((self.panels.len(), 1));
        for (area, p) in areas.iter().zip(&self.panels) {
            let end = p.start + p.width * p.counts.len() as f64;
            let (mut x0, mut x1) = (p.start, end);
            for b in p.bound.iter().chain(p.budgets.iter().map(|(b, _)| b)) {
                (x0, x1) = (x0.min(*b), x1.max(*b));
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
            let orange = RGBColor(235, 130, 0);
            for (b, label) in &p.budgets {
                chart
                    .draw_series(DashedLineSeries::new(vec![(*b, 0.0), (*b, top)], 14, 5, orange.stroke_width(4)))?
                    .label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], orange.stroke_width(3)));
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
    let none: Vec<&[Budget]> = vec![&[]; series.len()];
    plot_histograms_with_budgets(title, series, &none, stem)
}

/// [`plot_histograms`] with the budgets of chance bounds on each series (`budgets[i]` for series `i`), drawn as
/// orange dashed lines with their legends.
///
/// # Errors
/// As [`plot_histograms`]; a budget that is not finite or beyond `1e300` in magnitude, or a `budgets` of
/// another length than `series`.
pub fn plot_histograms_with_budgets(
    title: &str,
    series: &[(&str, &[f64], Option<f64>)],
    budgets: &[&[Budget]],
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let bad = |msg: String| Error::Plot { file: with_ext(stem, "png").display().to_string(), msg };
    if series.is_empty() {
        return Err(bad("no series to plot, expected at least one".into()));
    }
    if budgets.len() != series.len() {
        return Err(bad(format!(
            "{} lists of budgets for {} series, expected one per series",
            budgets.len(),
            series.len()
        )));
    }
    let mut panels = Vec::with_capacity(series.len());
    for (&(name, samples, bound), budgets) in series.iter().zip(budgets) {
        if let Some(b) = budgets.iter().find(|b| !(b.at.is_finite() && b.at.abs() <= MAX_HIST_VALUE)) {
            return Err(bad(format!(
                "series '{name}' has budget {:e}, expected a finite number of at most 1e300",
                b.at
            )));
        }
        let budgets: Vec<(f64, String)> = budgets.iter().map(|b| (b.at, b.label.clone())).collect();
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
        panels.push(HistPanel { name, start, width, counts, mean, bound, budgets, samples: samples.len() });
    }
    let fig = Histograms { title, panels };
    render(&fig, (960, 50 + HIST_PANEL_HEIGHT * series.len() as u32), stem)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::out_dir;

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
        // A chance budget: its line and legend; one list per series.
        let budget = [Budget { at: 150.0, label: "chance budget 150".into() }];
        let none: [Budget; 0] = [];
        let series = [("length", lengths.as_slice(), Some(140.0)), ("risk", risks.as_slice(), None)];
        let files = plot_histograms_with_budgets("t", &series, &[&budget, &none], &dir.join("hb")).unwrap();
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("chance budget 150"), "the budget's legend");
        let err = plot_histograms_with_budgets("t", &series, &[&budget], &dir.join("e")).unwrap_err().to_string();
        assert!(err.contains("1 lists of budgets for 2 series"), "{err}");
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
}
