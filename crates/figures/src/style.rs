//! What every figure shares: the font, the rendering of one figure to PNG and SVG, colour ramps, and the
//! numbers on axes and in legends.
//!
//! Text uses the DejaVu Sans font shipped in `assets/` (registered with plotters' `ab_glyph` font backend),
//! so drawing needs no system font.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::Error;

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The font family every text is drawn in (registered as DejaVu Sans by [`ensure_font`]).
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers [`FONT`] as [`FAMILY`], once per process.
pub(crate) fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    // Registering cannot fail for this font; with plotters' `ttf` backend enabled instead the registration is
    // unused and the system's sans-serif is drawn.
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// A drawing error, before it is given the file name.
pub(crate) struct DrawError(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        DrawError(e.to_string())
    }
}

/// `stem.ext`, keeping any dots already in the stem.
pub(crate) fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// A figure that draws itself on any plotters backend, so one code path writes both the PNG and the SVG.
pub(crate) trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError>;
}

/// Draws `fig` at `size` pixels into `stem.png` and `stem.svg`.
pub(crate) fn render(fig: &impl Figure, size: (u32, u32), stem: &Path) -> Result<Vec<PathBuf>, Error> {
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

/// Line colours of the log-log plots and the curves, one per series (cycling).
pub(crate) const SERIES_COLOURS: [RGBColor; 6] = [
    RGBColor(200, 30, 30),
    RGBColor(30, 90, 200),
    RGBColor(40, 150, 60),
    RGBColor(130, 40, 170),
    RGBColor(230, 120, 0),
    RGBColor(0, 0, 0),
];

/// The colour at `t` in `0..=1` of a piecewise-linear ramp.
pub(crate) fn ramp(stops: &[(f64, [u8; 3])], t: f64) -> [u8; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let k = stops.iter().rposition(|&(s, _)| s <= t).unwrap_or(0).min(stops.len() - 2);
    let ((s0, c0), (s1, c1)) = (stops[k], stops[k + 1]);
    let u = ((t - s0) / (s1 - s0)).clamp(0.0, 1.0);
    std::array::from_fn(|i| (c0[i] as f64 + u * (c1[i] as f64 - c0[i] as f64)).round() as u8)
}

/// `rgb` darkened or lightened by the hillshade factor `f` (1 = flat), with the given strength.
pub(crate) fn shaded(rgb: [u8; 3], f: f64, strength: f64) -> [u8; 3] {
    let f = if f.is_finite() { f } else { 1.0 };
    let k = 1.0 - strength + strength * f;
    rgb.map(|v| (v as f64 * k).round().clamp(0.0, 255.0) as u8)
}

/// The smallest and largest finite values of `v`, `(0, 1)` if there is none.
pub(crate) fn finite_range(v: &[f64]) -> (f64, f64) {
    finite_range_of(v.iter().copied())
}

/// The smallest and largest finite values, `(0, 1)` if there is none.
pub(crate) fn finite_range_of(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.filter(|x| x.is_finite())
        .fold(None, |acc: Option<(f64, f64)>, x| match acc {
            None => Some((x, x)),
            Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
        })
        .unwrap_or((0.0, 1.0))
}

/// At most this many ticks on an axis computed by [`axis_ticks`].
pub(crate) const MAX_TICKS: usize = 8;

/// `hi - lo` without overflow: the difference scaled by the larger magnitude, scaled back, so that it is
/// `f64::MAX` rather than infinite for `-1e308..1e308` (NaN if either end is not finite).
pub(crate) fn safe_span(lo: f64, hi: f64) -> f64 {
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
pub(crate) fn fraction(v: f64, (lo, hi): (f64, f64)) -> f64 {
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
pub(crate) fn axis_ticks(lo: f64, hi: f64) -> Vec<f64> {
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

/// The smallest of 1, 2, 2.5, 5 times a power of ten that is at least `w` (`w > 0`).
pub(crate) fn nice_width(w: f64) -> f64 {
    if !(w.is_finite() && w > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(w.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * p).find(|&v| v >= w * (1.0 - 1e-12)).unwrap_or(10.0 * p)
}

/// A number for a legend: up to 4 significant digits, no trailing zeros.
pub(crate) fn short(v: f64) -> String {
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

/// A tick label of a log axis: plain digits from 0.01 to 9,999, powers of ten written `1e4` beyond.
pub(crate) fn log_tick(v: f64) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
