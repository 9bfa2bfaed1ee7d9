//! The trade-off figures: the curve with its breakpoints, the heat map of a surface with contour lines, and
//! the figures of collected runs, drawn by the `figures` crate.

use std::path::{Path, PathBuf};

use figures::{CurvePlot, HeatmapPlot};
use planner::Experiment;
use planner::tradeoff::{Curve, Parameter, Surface};

use super::short;
use crate::error::Error;

/// A figure that cannot be drawn or written.
pub(crate) fn plot_error(e: figures::Error) -> Error {
    Error::Write { file: "tradeoff.png".into(), message: e.to_string() }
}

/// The axis label of a parameter.
pub(crate) fn axis(key: &str) -> String {
    key.to_string()
}

/// Whether an axis over `[a, b]` can be drawn: finite ends and width, and enough floating-point numbers
/// between them for the ticks.
pub(crate) fn drawable(a: f64, b: f64) -> bool {
    a.is_finite() && b.is_finite() && b > a && (b - a).is_finite() && b - a > 1e-12 * a.abs().max(b.abs())
}

/// A range that [`drawable`] accepts around `[a, b]` (`a <= b`, both finite): the range itself, else halved
/// toward 0 until its width is finite, or widened around a single value.
pub(crate) fn drawable_range(a: f64, b: f64) -> (f64, f64) {
    let (mut a, mut b) = (a, b);
    while !(b - a).is_finite() {
        (a, b) = (a / 2.0, b / 2.0);
    }
    if drawable(a, b) {
        return (a, b);
    }
    let mid = 0.5 * a + 0.5 * b;
    let half = (1e-6 * mid.abs()).max(0.5);
    (mid - half, mid + half)
}

/// The x range a curve's figure shows, and whether it is cut: the whole interval, unless what happens on it
/// (the feasibility boundary, the solved vertices, the breakpoints, the slack point) takes less than a
/// thousandth of it (`--to 1e9` on a budget that goes slack at 3), or the interval is too wide to draw; then
/// that part with a margin.
fn shown_range(c: &Curve) -> ((f64, f64), bool) {
    let flat_end = c.slack.is_some_and(|s| s < c.to);
    let solved = c.vertices.iter().filter(|v| !(flat_end && v[0] == c.to)).map(|v| v[0]);
    let events: Vec<f64> = solved
        .chain(c.breakpoints.iter().map(|b| b.x))
        .chain(c.boundary.iter().map(|b| b.at))
        .chain(c.slack)
        .filter(|x| x.is_finite() && *x >= c.from && *x <= c.to)
        .collect();
    let whole = drawable(c.from, c.to);
    let (Some(lo), Some(hi)) = (events.iter().copied().reduce(f64::min), events.iter().copied().reduce(f64::max))
    else {
        return (drawable_range(c.from, c.to), !whole);
    };
    let span = hi - lo;
    let pad = if span > 0.0 { 0.15 * span } else { 0.1 * lo.abs().max(1.0) };
    let part = ((lo - pad).max(c.from), (hi + pad).min(c.to));
    if whole && (part.1 - part.0) >= 1e-3 * (c.to - c.from) {
        return ((c.from, c.to), false);
    }
    (drawable_range(part.0, part.1), true)
}

/// `line` (by increasing x) cut to `[a, b]`, the values at the cuts interpolated.
fn clip_line(line: &[(f64, f64)], (a, b): (f64, f64)) -> Vec<(f64, f64)> {
    let at = |p: (f64, f64), q: (f64, f64), x: f64| {
        if q.0 > p.0 { p.1 + (q.1 - p.1) * ((x - p.0) / (q.0 - p.0)) } else { p.1 }
    };
    let mut out = Vec::new();
    for (k, &p) in line.iter().enumerate() {
        if k > 0 {
            let q = line[k - 1];
            if q.0 < a && p.0 > a {
                out.push((a, at(q, p, a)));
            }
            if q.0 < b && p.0 > b && q.0 >= a {
                out.push((b, at(q, p, b)));
            }
        }
        if p.0 >= a && p.0 <= b {
            out.push(p);
        }
    }
    if line.len() > 1 && out.is_empty() {
        // The whole range between two vertices.
        if let Some(w) = line.windows(2).find(|w| w[0].0 < a && w[1].0 > b) {
            out = vec![(a, at(w[0], w[1], a)), (b, at(w[0], w[1], b))];
        }
    }
    out
}

/// Ranges cut to `[a, b]`; the empty ones dropped.
fn clip_ranges(ranges: &[[f64; 2]], (a, b): (f64, f64)) -> Vec<(f64, f64)> {
    ranges.iter().map(|r| (r[0].max(a), r[1].min(b))).filter(|r| r.1 > r.0).collect()
}

/// The figure of a curve: the line through its vertices, breakpoints labelled with their slopes, the solves, the
/// infeasible and unsolved ranges, the base experiment. The x axis is [`shown_range`].
pub(super) fn plot_curve(c: &Curve, stem: &Path) -> Result<Vec<PathBuf>, Error> {
    let (range, cut) = shown_range(c);
    let inside = |x: f64| x >= range.0 && x <= range.1;
    let mut all: Vec<(f64, f64)> = Vec::with_capacity(2 * c.vertices.len());
    for v in &c.vertices {
        // A staircase: flat up to each vertex, then the jump.
        if let Some(&(_, y)) = all.last().filter(|_| c.steps) {
            all.push((v[0], y));
        }
        all.push((v[0], v[1]));
    }
    let line = clip_line(&all, range);
    // Labels (the slopes) only where they do not overlap: at least a tenth of the axis apart.
    let mut last = f64::NEG_INFINITY;
    let breakpoints = c
        .breakpoints
        .iter()
        .filter(|b| inside(b.x))
        .map(|b| {
            let label = if b.x - last >= (range.1 - range.0) / 10.0 {
                last = b.x;
                match b.jump {
                    Some(jump) => format!("{}: jumps by {}", short(b.x), short(jump)),
                    None => format!("{}: slopes {} | {}", short(b.x), short(b.left_slope), short(b.right_slope)),
                }
            } else {
                String::new()
            };
            (b.x, b.value, label)
        })
        .collect();
    let solves = c.points.iter().filter(|p| inside(p.x)).filter_map(|p| p.value.map(|v| (p.x, v))).collect();
    let base = c
        .base_value
        .filter(|_| inside(c.base))
        .map(|v| (c.base, v, format!("base experiment ({} = {})", c.key, short(c.base))));
    let mut note = String::new();
    let slopes: Vec<String> = if c.steps { Vec::new() } else { pieces(c).iter().map(|s| short(*s)).collect() };
    if c.steps && !c.vertices.is_empty() {
        note = format!("a staircase of {} steps: the budget counts whole units", c.breakpoints.len() + 1);
    } else if slopes.len() > 6 {
        note = format!("{} linear pieces, slopes from {} to {}", slopes.len(), slopes[0], slopes[slopes.len() - 1]);
    } else if !slopes.is_empty() {
        note = format!("slopes of the pieces, left to right: {}", slopes.join(", "));
    }
    if cut {
        // What the figure leaves out, instead of the slopes (they are in tradeoff.csv).
        let flat = c.slack.filter(|s| *s < c.to).map(|s| format!(", flat from {}", short(s))).unwrap_or_default();
        note = format!(
            "x axis cut to [{}, {}] of [{}, {}]{flat}",
            short(range.0),
            short(range.1),
            short(c.from),
            short(c.to)
        );
    }
    let fig = CurvePlot {
        title: format!(
            "{} against {}: {} solves, {} {}",
            c.objective,
            c.key,
            c.stats.solves,
            c.stats.breakpoints,
            if c.steps { "jumps" } else { "breakpoints" }
        ),
        x_label: axis(&c.key),
        y_label: format!("optimal expected {}", c.objective),
        x_range: range,
        line,
        breakpoints,
        solves,
        infeasible: clip_ranges(&c.infeasible, range),
        unsolved: clip_ranges(&c.unsolved, range),
        base,
        note,
    };
    figures::plot_curve(&fig, stem).map_err(plot_error)
}

/// The slope of each linear piece between consecutive vertices.
fn pieces(c: &Curve) -> Vec<f64> {
    // The vertices include every certified solve, several on one linear piece: the pieces are what lies between
    // the breakpoints (and the ends).
    let secant = |w: &[[f64; 2]]| (w[1][1] - w[0][1]) / (w[1][0] - w[0][0]);
    match (c.breakpoints.first(), c.vertices.len()) {
        (_, 0 | 1) => Vec::new(),
        (None, _) => vec![secant(&[c.vertices[0], c.vertices[c.vertices.len() - 1]])],
        (Some(first), _) => {
            std::iter::once(first.left_slope).chain(c.breakpoints.iter().map(|b| b.right_slope)).collect()
        }
    }
}

/// The contour lines of the rows' exact curves `V_y(x)` at `levels`: where each row crosses a level, and where
/// the level lies between two neighbouring rows at one of their vertices' `x` (linear in `y` between the rows,
/// which catches the level lines that run along the rows, where no single row crosses them). The points are
/// joined in order of `x`: right for the level sets of a value monotone in both parameters (a budget and a
/// probability, or two budgets), where each level line is a monotone curve.
fn contours(rows: &[(f64, Vec<[f64; 2]>)], levels: &[f64]) -> Vec<(f64, Vec<figures::Polyline>)> {
    let at = |v: &[[f64; 2]], x: f64| -> Option<f64> {
        let w = v.windows(2).find(|w| w[0][0] <= x && x <= w[1][0])?;
        let ([x0, y0], [x1, y1]) = (w[0], w[1]);
        Some(if x1 > x0 { y0 + (y1 - y0) * (x - x0) / (x1 - x0) } else { y0 })
    };
    levels
        .iter()
        .map(|&level| {
            let mut points: Vec<(f64, f64)> = Vec::new();
            for (y, v) in rows {
                for w in v.windows(2) {
                    let ([x0, y0], [x1, y1]) = (w[0], w[1]);
                    if (y0 - level) * (y1 - level) <= 0.0 && y0 != y1 {
                        points.push((x0 + (x1 - x0) * (level - y0) / (y1 - y0), *y));
                    }
                }
            }
            for pair in rows.windows(2) {
                let ((ya, va), (yb, vb)) = (&pair[0], &pair[1]);
                for x in va.iter().chain(vb.iter()).map(|p| p[0]) {
                    if let (Some(a), Some(b)) = (at(va, x), at(vb, x))
                        && (a - level) * (b - level) < 0.0
                    {
                        points.push((x, ya + (yb - ya) * (level - a) / (b - a)));
                    }
                }
            }
            points.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.total_cmp(&q.1)));
            points.dedup();
            let lines = if points.len() > 1 { vec![points] } else { Vec::new() };
            (level, lines)
        })
        .collect()
}

/// About `n` round levels strictly inside `[lo, hi]`.
fn levels(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Vec::new();
    }
    let raw = (hi - lo) / (n + 1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * p).find(|s| *s >= raw).unwrap_or(10.0 * p);
    let mut v = Vec::new();
    let mut x = (lo / step).floor() * step + step;
    while x < hi {
        v.push(x);
        x += step;
    }
    v
}

/// The heat map of values over a grid, with contour lines of the rows' exact curves.
#[allow(clippy::too_many_arguments)]
pub(crate) fn heatmap(
    title: String,
    keys: (&str, &str),
    objective: &str,
    xs: Vec<f64>,
    ys: Vec<f64>,
    values: Vec<Vec<f64>>,
    rows: Vec<(f64, Vec<[f64; 2]>)>,
    base: Option<(f64, f64)>,
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let (lo, hi) = values
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let fig = HeatmapPlot {
        title,
        x_label: axis(keys.0),
        y_label: axis(keys.1),
        value_label: format!("optimal expected {objective}"),
        contours: contours(&rows, &levels(lo, hi, 7)),
        xs,
        ys,
        values,
        base,
    };
    figures::plot_heatmap(&fig, stem).map_err(plot_error)
}

/// The figure of a surface: the rows' exact curves read at `xs`, as a heat map.
pub(super) fn plot_surface(
    s: &Surface,
    xs: &[f64],
    exp: &Experiment,
    p1: &Parameter,
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let values: Vec<Vec<f64>> =
        s.rows.iter().map(|r| xs.iter().map(|&x| r.curve.value_at(x).unwrap_or(f64::NAN)).collect()).collect();
    let rows = s.rows.iter().map(|r| (r.y, r.curve.vertices.clone())).collect();
    let objective = s.rows.first().map_or(String::new(), |r| r.curve.objective.clone());
    let base = exp.slot(p1).ok().map(|slot| (exp.value(slot), s.base));
    heatmap(
        format!("{objective}: {} exact row curves, {} solves", s.rows.len(), s.solves),
        (&p1.key(), &s.key),
        &objective,
        xs.to_vec(),
        s.rows.iter().map(|r| r.y).collect(),
        values,
        rows,
        base,
        stem,
    )
}

/// The piecewise-linear interpolation of `line` at `x`, inside its range.
pub(crate) fn base_line(line: &[(f64, f64)], x: f64) -> Option<f64> {
    line.windows(2)
        .find(|w| w[0].0 <= x && x <= w[1].0)
        .map(|w| if w[1].0 > w[0].0 { w[0].1 + (w[1].1 - w[0].1) * (x - w[0].0) / (w[1].0 - w[0].0) } else { w[0].1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_and_contours() {
        assert_eq!(levels(0.0, 10.0, 4), vec![2.0, 4.0, 6.0, 8.0]);
        let rows = vec![(0.0, vec![[0.0, 0.0], [1.0, 1.0]]), (1.0, vec![[0.0, 0.0], [1.0, 2.0]])];
        let c = contours(&rows, &[0.5]);
        assert_eq!(c[0].1, vec![vec![(0.25, 1.0), (0.5, 0.0)]]);
        // A level between two rows that flatten out: no row crosses it right of x = 0.5, the columns do.
        let rows =
            vec![(0.0, vec![[0.0, 3.0], [1.0, 1.0], [2.0, 1.0]]), (1.0, vec![[0.0, 5.0], [1.0, 3.0], [2.0, 3.0]])];
        let c = contours(&rows, &[2.0]);
        assert_eq!(c[0].1, vec![vec![(0.5, 0.0), (1.0, 0.5), (2.0, 0.5)]]);
        assert_eq!(base_line(&[(0.0, 0.0), (2.0, 4.0)], 1.0), Some(2.0));
    }
}
