//! `lcmdp tradeoff` and `lcmdp collect`: trade-off curves and surfaces. The computation is
//! `planner::tradeoff`; this module reads the flags, writes tradeoff.csv, tradeoff.json and the figure through
//! the all-or-nothing output folder, emits job files for GNU parallel or a Slurm job array, and merges their
//! reports back into the same table and figure.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use figures::{CurvePlot, HeatmapPlot};
use planner::Experiment;
use planner::report::Report;
use planner::tradeoff::{self, Curve, Parameter, Slot, Surface, TradeoffReport};

use crate::output::Output;
use crate::progress::Progress;
use crate::run::RunError;

/// The flags of `lcmdp tradeoff`. The study's fields left out come from the experiment's `[tradeoff]` table.
#[derive(Debug, Clone)]
pub struct Args {
    /// The experiment file.
    pub experiment: PathBuf,
    /// `--vary`: the first parameter.
    pub vary: Option<String>,
    /// `--from`.
    pub from: Option<f64>,
    /// `--to`.
    pub to: Option<f64>,
    /// `--vary2`: the second parameter (a surface).
    pub vary2: Option<String>,
    /// `--from2`.
    pub from2: Option<f64>,
    /// `--to2`.
    pub to2: Option<f64>,
    /// `--steps2`: values of the second parameter.
    pub steps2: Option<usize>,
    /// `--steps`: grid points of the first parameter (for `--emit-jobs` and the heat map's columns).
    pub steps: Option<usize>,
    /// `--out`.
    pub out: Option<PathBuf>,
    /// `--quiet`.
    pub quiet: bool,
    /// `--method`.
    pub method: Option<String>,
    /// `--policies`: write the policy at each breakpoint.
    pub policies: bool,
    /// `--cold`: solve every point from scratch (to measure what the warm starts save).
    pub cold: bool,
    /// `--emit-jobs DIR`: write job files instead of solving.
    pub emit_jobs: Option<PathBuf>,
}

/// The study: the flags with the experiment's `[tradeoff]` table filling in what they leave out.
#[derive(Debug, Clone)]
struct Study {
    experiment: PathBuf,
    vary: String,
    from: f64,
    to: f64,
    vary2: Option<String>,
    from2: Option<f64>,
    to2: Option<f64>,
    steps2: usize,
    steps: usize,
    out: Option<PathBuf>,
    quiet: bool,
    method: Option<String>,
    policies: bool,
    emit_jobs: Option<PathBuf>,
}

impl Study {
    /// The flags over `exp.tradeoff`; `--vary` (or the table) is required, and `--from`/`--to` with it.
    fn new(args: &Args, exp: &Experiment) -> Result<Study, RunError> {
        let table = exp.tradeoff.as_ref();
        let file = args.experiment.display();
        let Some(vary) = args.vary.clone().or_else(|| table.map(|t| t.vary.clone())) else {
            return Err(input(format!(
                "--vary: not given, and {file} has no [tradeoff] table (expected --vary bound.<cost> or \
                 --vary spec.<name>.min_probability with --from and --to)"
            )));
        };
        // The table's interval goes with the table's parameter.
        let same = table.is_some_and(|t| t.vary == vary);
        let pick = |flag: Option<f64>, t: Option<f64>, name: &str| {
            flag.or(t.filter(|_| same)).ok_or_else(|| input(format!("{name}: expected a number with --vary {vary}")))
        };
        let from = pick(args.from, table.map(|t| t.from), "--from")?;
        let to = pick(args.to, table.map(|t| t.to), "--to")?;
        let vary2 = args.vary2.clone().or_else(|| table.and_then(|t| t.vary2.clone()).filter(|_| args.vary.is_none()));
        let same2 = table.is_some_and(|t| t.vary2 == vary2);
        Ok(Study {
            experiment: args.experiment.clone(),
            vary,
            from,
            to,
            from2: args.from2.or(table.and_then(|t| t.from2).filter(|_| same2)),
            to2: args.to2.or(table.and_then(|t| t.to2).filter(|_| same2)),
            vary2,
            steps2: args.steps2.or(table.map(|t| t.steps2)).unwrap_or(11),
            steps: args.steps.or(table.map(|t| t.steps)).unwrap_or(41),
            out: args.out.clone(),
            quiet: args.quiet,
            method: args.method.clone(),
            policies: args.policies || table.is_some_and(|t| t.policies),
            emit_jobs: args.emit_jobs.clone(),
        })
    }
}

/// The manifest of `--emit-jobs` (DIR/jobs.json), read back by `lcmdp collect`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// 1.
    pub schema_version: u32,
    /// The base experiment file.
    pub experiment: String,
    /// The objective cost and `minimize` or `maximize`.
    pub objective: String,
    /// `minimize` or `maximize`.
    pub sense: String,
    /// The parameters' keys: one, or two (the first varies along x, the second along y).
    pub parameters: Vec<String>,
    /// The base experiment's values of the parameters.
    pub base: Vec<f64>,
    /// The points.
    pub points: Vec<Job>,
}

/// One emitted run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// The experiment file of this point, relative to the jobs folder.
    pub file: String,
    /// Its output folder, relative to the jobs folder.
    pub out: String,
    /// The parameters' values, in the manifest's order.
    pub values: Vec<f64>,
}

fn input(msg: String) -> RunError {
    RunError::Input(msg)
}

/// `n` evenly spaced values from `a` to `b` (`a` alone for `n = 1`).
fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n <= 1 {
        return vec![a];
    }
    (0..n).map(|k| if k + 1 == n { b } else { a + (b - a) * k as f64 / (n - 1) as f64 }).collect()
}

fn parse_param(flag: &str, s: &str, exp: &Experiment) -> Result<(Parameter, Slot), RunError> {
    let p = Parameter::parse(s).map_err(|m| input(format!("{flag} {m}")))?;
    let slot = p.resolve(exp).map_err(|m| input(format!("{flag} {s}: {m}")))?;
    Ok((p, slot))
}

fn check_interval(flags: (&str, &str), p: &Parameter, from: f64, to: f64) -> Result<(), RunError> {
    let (lo, hi) = p.domain();
    if !(from.is_finite() && to.is_finite() && from < to) {
        return Err(input(format!(
            "{} {from} {} {to}: expected finite numbers with {} < {}",
            flags.0, flags.1, flags.0, flags.1
        )));
    }
    if from < lo || to > hi {
        return Err(input(format!(
            "{} {from} {} {to}: {} is a probability, expected values in [0, 1]",
            flags.0,
            flags.1,
            p.key()
        )));
    }
    Ok(())
}

/// `lcmdp tradeoff`: exit 0 when every solve ended optimal or infeasible, 1 when some did not (see the
/// warnings), 2 bad input, 3 a failure.
pub fn cli(args: Args) -> ExitCode {
    match run(&args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

fn run(args: &Args) -> Result<ExitCode, RunError> {
    let overrides = crate::run::Overrides { size: None, method: args.method.clone(), no_figures: true };
    let mut exp = crate::run::load(&args.experiment, &overrides)?;
    let study = Study::new(args, &exp)?;
    if args.cold {
        let t = exp.tradeoff.get_or_insert_with(|| planner::TradeoffSettings {
            vary: study.vary.clone(),
            from: study.from,
            to: study.to,
            vary2: None,
            from2: None,
            to2: None,
            steps2: study.steps2,
            steps: study.steps,
            policies: false,
            warm_starts: true,
        });
        t.warm_starts = false;
    }
    let args = &study;
    let (p1, _) = parse_param("--vary", &args.vary, &exp)?;
    check_interval(("--from", "--to"), &p1, args.from, args.to)?;
    let second = match &args.vary2 {
        None => None,
        Some(v) => {
            let (p2, _) = parse_param("--vary2", v, &exp)?;
            if p2 == p1 {
                return Err(input(format!("--vary2 {v}: must differ from --vary")));
            }
            let (Some(a), Some(b)) = (args.from2, args.to2) else {
                return Err(input("--vary2: needs --from2 and --to2".into()));
            };
            check_interval(("--from2", "--to2"), &p2, a, b)?;
            if args.steps2 < 2 {
                return Err(input(format!("--steps2 {}: expected at least 2", args.steps2)));
            }
            Some((p2, linspace(a, b, args.steps2)))
        }
    };
    if args.steps < 2 {
        return Err(input(format!("--steps {}: expected at least 2", args.steps)));
    }
    if let Some(dir) = &args.emit_jobs {
        return emit_jobs(args, &exp, &p1, second.as_ref(), dir);
    }
    let dir = args.out.clone().unwrap_or_else(|| default_dir(&args.experiment));
    let output = Output::begin(&dir)?;
    let lines = !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let quiet = args.quiet;
    let mut progress_line = |p: &tradeoff::CurvePoint| {
        if lines {
            let v = p.value.map_or(p.status.clone(), |v| format!("{v:.6}, slope {:.6}", p.slope.unwrap_or(f64::NAN)));
            eprintln!("tradeoff: {} {} -> {v} ({:.3} s)", p.role, short(p.x), p.seconds);
        }
    };
    let progress = Progress::new(!quiet);
    let (report, text, warnings) = match &second {
        None => {
            let c = tradeoff::curve(&exp, &p1, args.from, args.to, &progress, &mut progress_line)?;
            drop(progress);
            output.write("tradeoff.csv", curve_csv(&c).as_bytes())?;
            let files = plot_curve(&c, &output.stage().join("tradeoff"))?;
            let mut text = curve_summary(&c);
            if args.policies {
                text.push_str(&write_policies(&exp, &c, &output)?);
            }
            let warnings = c.warnings.clone();
            let _ = files;
            (TradeoffReport::new(&exp, Some(c), None), text, warnings)
        }
        Some((p2, ys)) => {
            let s = tradeoff::surface(&exp, &p1, args.from, args.to, p2, ys, &progress, &mut progress_line)?;
            drop(progress);
            let xs = linspace(args.from, args.to, args.steps);
            output.write("tradeoff.csv", surface_csv(&s, &xs).as_bytes())?;
            plot_surface(&s, &xs, &exp, &p1, &output.stage().join("tradeoff"))?;
            let text = surface_summary(&s);
            let warnings = s.rows.iter().flat_map(|r| r.curve.warnings.clone()).collect();
            (TradeoffReport::new(&exp, None, Some(s)), text, warnings)
        }
    };
    let json = serde_json::to_vec_pretty(&report).map_err(|e| RunError::Write {
        file: dir.join("tradeoff.json").display().to_string(),
        message: e.to_string(),
    })?;
    output.write("tradeoff.json", &json)?;
    output.commit()?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if !quiet {
        crate::print_stdout(&format!(
            "{text}written: tradeoff.csv, tradeoff.json, tradeoff.png, tradeoff.svg in {}\n",
            dir.display()
        ));
    }
    Ok(if warnings.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// The default output folder: beside the experiment file, `<stem>_tradeoff`.
fn default_dir(path: &Path) -> PathBuf {
    let stem = path.file_stem().map_or("experiment".into(), |s| s.to_string_lossy().into_owned());
    path.with_file_name(format!("{stem}_tradeoff"))
}

/// Compact numbers for messages and labels.
fn short(v: f64) -> String {
    if v.abs() < 1e-9 {
        return "0".into();
    }
    // Just below 1 (a probability near its largest) show three digits of `1 - v`.
    let near_one = 1.0 - v.abs();
    let decimals = if near_one > 0.0 && near_one < 1e-4 { (-near_one.log10()).ceil() as usize + 2 } else { 6 };
    let s = if v.abs() >= 1e5 || v.abs() < 1e-3 { format!("{v:.4e}") } else { format!("{v:.decimals$}") };
    if s.contains('.') && !s.contains('e') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

/// The CSV columns after the parameters.
const COLUMNS: &str = "kind,status,value,left_slope,right_slope,gap,certified";

/// tradeoff.csv of a curve: every solve (`kind` = its role) and every breakpoint, by increasing x.
pub fn curve_csv(c: &Curve) -> String {
    let mut out = format!("{},{COLUMNS}\n", c.key);
    curve_rows(c, "", &mut out);
    out
}

fn curve_rows(c: &Curve, prefix: &str, out: &mut String) {
    let mut rows: Vec<(f64, String)> = c
        .points
        .iter()
        .map(|p| {
            let s = opt(p.slope);
            let cert = p.certified.map(|b| b.to_string()).unwrap_or_default();
            (p.x, format!("{prefix}{},{},{},{},{s},{s},{},{cert}", p.x, p.role, p.status, opt(p.value), opt(p.gap)))
        })
        .collect();
    rows.extend(c.breakpoints.iter().map(|b| {
        (
            b.x,
            format!(
                "{prefix}{},breakpoint,optimal,{},{},{},{},{}",
                b.x,
                b.value,
                b.left_slope,
                b.right_slope,
                opt(b.gap),
                b.certified
            ),
        )
    }));
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, r) in rows {
        out.push_str(&r);
        out.push('\n');
    }
}

/// tradeoff.csv of a surface: per row its solves and breakpoints, and the curve read at `xs` (`kind` =
/// `grid`).
pub fn surface_csv(s: &Surface, xs: &[f64]) -> String {
    let key1 = s.rows.first().map_or(String::new(), |r| r.curve.key.clone());
    let mut out = format!("{},{key1},{COLUMNS}\n", s.key);
    for row in &s.rows {
        let prefix = format!("{},", row.y);
        curve_rows(&row.curve, &prefix, &mut out);
        for &x in xs {
            match row.curve.value_at(x) {
                Some(v) => {
                    let _ = writeln!(out, "{prefix}{x},grid,optimal,{v},,,,");
                }
                None => {
                    let _ = writeln!(out, "{prefix}{x},grid,infeasible,,,,,");
                }
            }
        }
    }
    out
}

fn curve_summary(c: &Curve) -> String {
    let mut t = format!(
        "tradeoff of {} ({}) over {} in [{}, {}]: {} solves ({}), {} breakpoints, {:.3} s (setup {:.3} s, once; \
         the solver alone {:.3} s, {} sweeps)\n",
        c.objective,
        c.sense,
        c.key,
        short(c.from),
        short(c.to),
        c.stats.solves,
        if c.stats.warm_starts { "warm started" } else { "cold" },
        c.stats.breakpoints,
        c.stats.seconds,
        c.stats.setup_seconds,
        c.stats.solve_seconds,
        c.stats.sweeps
    );
    if let Some(b) = &c.boundary {
        let _ = writeln!(t, "  feasibility boundary: {} = {} ({})", c.key, short(b.at), b.method);
    }
    for r in &c.infeasible {
        let _ = writeln!(t, "  infeasible: [{}, {}]", short(r[0]), short(r[1]));
    }
    for r in &c.unsolved {
        let _ =
            writeln!(t, "  not solved: ({}, {}) (the solver failed there; see the warnings)", short(r[0]), short(r[1]));
    }
    for v in c.vertices.first().iter().chain(c.vertices.last().filter(|_| c.vertices.len() > 1).iter()) {
        let _ = writeln!(t, "  end {}: {} {}", short(v[0]), c.objective, short(v[1]));
    }
    for b in &c.breakpoints {
        let _ = writeln!(
            t,
            "  breakpoint {}: {} {}, slope {} left, {} right{}",
            short(b.x),
            c.objective,
            short(b.value),
            short(b.left_slope),
            short(b.right_slope),
            b.gap.map(|g| format!(", gap {g:.1e}")).unwrap_or_default()
        );
    }
    if let Some(v) = c.base_value {
        let _ = writeln!(t, "  base {} = {}: {} {}", c.key, short(c.base), c.objective, short(v));
    }
    t
}

fn surface_summary(s: &Surface) -> String {
    let mut t =
        format!("tradeoff surface: {} rows of {}, {} solves, {:.3} s\n", s.rows.len(), s.key, s.solves, s.seconds);
    for r in &s.rows {
        let c = &r.curve;
        let _ = writeln!(
            t,
            "  {} = {}: {} solves, {} breakpoints{}",
            s.key,
            short(r.y),
            c.stats.solves,
            c.stats.breakpoints,
            c.boundary.as_ref().map(|b| format!(", boundary {} = {}", c.key, short(b.at))).unwrap_or_default()
        );
    }
    t
}

fn plot_error(e: figures::Error) -> RunError {
    RunError::Write { file: "tradeoff.png".into(), message: e.to_string() }
}

/// The axis label of a parameter.
fn axis(key: &str) -> String {
    key.to_string()
}

fn plot_curve(c: &Curve, stem: &Path) -> Result<Vec<PathBuf>, RunError> {
    let line: Vec<(f64, f64)> = c.vertices.iter().map(|v| (v[0], v[1])).collect();
    // Labels (the slopes) only where they do not overlap: at least a tenth of the axis apart.
    let mut last = f64::NEG_INFINITY;
    let breakpoints = c
        .breakpoints
        .iter()
        .map(|b| {
            let label = if b.x - last >= (c.to - c.from) / 10.0 {
                last = b.x;
                format!("{}: slopes {} | {}", short(b.x), short(b.left_slope), short(b.right_slope))
            } else {
                String::new()
            };
            (b.x, b.value, label)
        })
        .collect();
    let solves = c.points.iter().filter_map(|p| p.value.map(|v| (p.x, v))).collect();
    let base = c.base_value.map(|v| (c.base, v, format!("base experiment ({} = {})", c.key, short(c.base))));
    let mut note = String::new();
    let slopes: Vec<String> = pieces(c).iter().map(|s| short(*s)).collect();
    if slopes.len() > 6 {
        note = format!("{} linear pieces, slopes from {} to {}", slopes.len(), slopes[0], slopes[slopes.len() - 1]);
    } else if !slopes.is_empty() {
        note = format!("slopes of the pieces, left to right: {}", slopes.join(", "));
    }
    let fig = CurvePlot {
        title: format!(
            "{} against {}: {} solves, {} breakpoints",
            c.objective, c.key, c.stats.solves, c.stats.breakpoints
        ),
        x_label: axis(&c.key),
        y_label: format!("optimal expected {}", c.objective),
        x_range: (c.from, c.to),
        line,
        breakpoints,
        solves,
        infeasible: c.infeasible.iter().map(|r| (r[0], r[1])).collect(),
        unsolved: c.unsolved.iter().map(|r| (r[0], r[1])).collect(),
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

#[allow(clippy::too_many_arguments)]
fn heatmap(
    title: String,
    keys: (&str, &str),
    objective: &str,
    xs: Vec<f64>,
    ys: Vec<f64>,
    values: Vec<Vec<f64>>,
    rows: Vec<(f64, Vec<[f64; 2]>)>,
    base: Option<(f64, f64)>,
    stem: &Path,
) -> Result<Vec<PathBuf>, RunError> {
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

fn plot_surface(
    s: &Surface,
    xs: &[f64],
    exp: &Experiment,
    p1: &Parameter,
    stem: &Path,
) -> Result<Vec<PathBuf>, RunError> {
    let values: Vec<Vec<f64>> =
        s.rows.iter().map(|r| xs.iter().map(|&x| r.curve.value_at(x).unwrap_or(f64::NAN)).collect()).collect();
    let rows = s.rows.iter().map(|r| (r.y, r.curve.vertices.clone())).collect();
    let objective = s.rows.first().map_or(String::new(), |r| r.curve.objective.clone());
    let base = p1.resolve(exp).ok().map(|slot| (slot.get(exp), s.base));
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

/// `--policies`: a full plan at each end of the feasible part and each breakpoint, its policy written as
/// `policy-<k>.json` (the format of `lcmdp run`'s policy.json). Returns the summary lines.
fn write_policies(exp: &Experiment, c: &Curve, output: &Output) -> Result<String, RunError> {
    let slot = c.parameter.resolve(exp).map_err(input)?;
    let mut text = String::new();
    for (k, v) in c.vertices.iter().enumerate() {
        let mut e = exp.clone();
        slot.set(&mut e, v[0]);
        e.simulation.trajectories = 0;
        let plan = planner::plan(&e)?;
        if !plan.is_optimal() {
            continue;
        }
        let policy = plan.policy_file()?;
        let name = format!("policy-{k}.json");
        let bytes =
            serde_json::to_vec(&policy).map_err(|e| RunError::Write { file: name.clone(), message: e.to_string() })?;
        output.write(&name, &bytes)?;
        let _ = writeln!(text, "  {name}: the policy at {} = {}", c.key, short(v[0]));
    }
    Ok(text)
}

/// `--emit-jobs DIR`: one experiment file per grid point, `jobs.txt` (one `lcmdp run` per line), `slurm.sh`
/// (a job array over those lines) and `jobs.json` (what `lcmdp collect` reads).
fn emit_jobs(
    args: &Study,
    exp: &Experiment,
    p1: &Parameter,
    second: Option<&(Parameter, Vec<f64>)>,
    dir: &Path,
) -> Result<ExitCode, RunError> {
    let path = &args.experiment;
    let text = std::fs::read_to_string(path).map_err(|e| input(format!("{}: cannot read: {e}", path.display())))?;
    let base: toml::Table = text.parse().map_err(|e| input(format!("{}: {e}", path.display())))?;
    let xs = linspace(args.from, args.to, args.steps);
    let grid: Vec<Vec<f64>> = match second {
        None => xs.iter().map(|&x| vec![x]).collect(),
        Some((_, ys)) => ys.iter().flat_map(|&y| xs.iter().map(move |&x| vec![x, y])).collect(),
    };
    let mut params = vec![p1.clone()];
    if let Some((p2, _)) = second {
        params.push(p2.clone());
    }
    let slots: Vec<Slot> = params.iter().map(|p| p.resolve(exp)).collect::<Result<_, _>>().map_err(input)?;
    let output = Output::begin(dir)?;
    let mut jobs = Vec::new();
    let mut lines = String::new();
    for (k, values) in grid.iter().enumerate() {
        let mut table = base.clone();
        absolute_paths(&mut table, exp);
        for (slot, &v) in slots.iter().zip(values) {
            set_in_table(&mut table, *slot, v)?;
        }
        if let Some(m) = &args.method {
            let solver = table.entry("solver").or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(t) = solver.as_table_mut() {
                t.insert("method".into(), toml::Value::String(m.clone()));
            }
        }
        let name = format!("point-{k:04}");
        let mut body = format!("# point {k} of `lcmdp tradeoff --emit-jobs` on {}:", path.display());
        for (p, v) in params.iter().zip(values) {
            let _ = write!(body, " {} = {v}", p.key());
        }
        body.push('\n');
        body.push_str(&toml::to_string(&table).map_err(|e| input(format!("{}: {e}", path.display())))?);
        output.write(&format!("{name}.toml"), body.as_bytes())?;
        let _ = writeln!(lines, "${{LCMDP:-lcmdp}} run {name}.toml --out {name} --quiet --no-figures --no-policy");
        jobs.push(Job { file: format!("{name}.toml"), out: name, values: values.clone() });
    }
    output.write("jobs.txt", lines.as_bytes())?;
    let abs = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let slurm = format!(
        "#!/bin/bash\n# A Slurm job array over jobs.txt: `sbatch {}/slurm.sh`, then `lcmdp collect {}`.\n\
         #SBATCH --job-name=lcmdp-tradeoff\n#SBATCH --array=0-{}\n#SBATCH --cpus-per-task=2\n#SBATCH --chdir={}\n\
         #SBATCH --output=slurm-%A_%a.out\nset -u\nline=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" jobs.txt)\neval \"$line\"\n",
        abs.display(),
        abs.display(),
        grid.len() - 1,
        abs.display()
    );
    output.write("slurm.sh", slurm.as_bytes())?;
    let manifest = Manifest {
        schema_version: 1,
        experiment: path.display().to_string(),
        objective: exp.objective.cost().to_string(),
        sense: if exp.objective.sense() == lp_solver::Sense::Minimize { "minimize" } else { "maximize" }.into(),
        parameters: params.iter().map(|p| p.key()).collect(),
        base: slots.iter().map(|s| s.get(exp)).collect(),
        points: jobs,
    };
    let json = serde_json::to_vec_pretty(&manifest)
        .map_err(|e| RunError::Write { file: dir.join("jobs.json").display().to_string(), message: e.to_string() })?;
    output.write("jobs.json", &json)?;
    output.commit()?;
    if !args.quiet {
        crate::print_stdout(&format!(
            "{} jobs in {d}: run them with `cd {d} && parallel < jobs.txt` (or `sbatch {d}/slurm.sh`), then `lcmdp \
             collect {d}`\n",
            grid.len(),
            d = dir.display()
        ));
    }
    Ok(ExitCode::SUCCESS)
}

/// Makes the model's paths absolute (the point files live elsewhere).
fn absolute_paths(table: &mut toml::Table, exp: &Experiment) {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()).display().to_string();
    match &exp.model {
        planner::ModelSource::Drn { path, .. } => {
            if let Some(m) = table.get_mut("model").and_then(|v| v.as_table_mut()) {
                m.insert("drn".into(), toml::Value::String(abs(path)));
            }
        }
        planner::ModelSource::Terrain(t) => {
            if let Some(m) = table.get_mut("terrain").and_then(|v| v.as_table_mut()) {
                m.insert("map".into(), toml::Value::String(abs(&t.map)));
                if let Some(r) = &t.label_raster {
                    m.insert("label_raster".into(), toml::Value::String(abs(r)));
                }
            }
        }
        planner::ModelSource::Given(_) => {}
    }
}

/// Sets `bound[i].max` or `spec[j].min_probability` in the experiment file's table.
fn set_in_table(table: &mut toml::Table, slot: Slot, v: f64) -> Result<(), RunError> {
    let (key, k, field) = match slot {
        Slot::Bound(i) => ("bound", i, "max"),
        Slot::Spec(j) => ("spec", j, "min_probability"),
    };
    let entry = match table.get_mut(key) {
        Some(toml::Value::Array(a)) => a.get_mut(k).and_then(|v| v.as_table_mut()),
        Some(toml::Value::Table(t)) if k == 0 => Some(t),
        _ => None,
    };
    let entry = entry.ok_or_else(|| input(format!("{key}[{k}]: not found in the experiment file")))?;
    entry.insert(field.into(), toml::Value::Float(v));
    Ok(())
}

/// One collected point.
struct Collected {
    values: Vec<f64>,
    report: Option<Report>,
}

/// `lcmdp collect DIR [--out OUT]`: reads DIR/jobs.json and each point's report.json, writes tradeoff.csv
/// (`kind` = `grid`) and the figure into OUT (default DIR/collected). Exit 1 when some point has no finished
/// report (they are listed), 2 bad input, 3 a failure.
pub fn collect_cli(dir: PathBuf, out: Option<PathBuf>, quiet: bool) -> ExitCode {
    match collect(&dir, out, quiet) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

fn collect(dir: &Path, out: Option<PathBuf>, quiet: bool) -> Result<ExitCode, RunError> {
    let mfile = dir.join("jobs.json");
    let text = std::fs::read_to_string(&mfile).map_err(|e| {
        input(format!("{}: cannot read (written by `lcmdp tradeoff --emit-jobs`): {e}", mfile.display()))
    })?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| input(format!("{}: {e}", mfile.display())))?;
    let params: Vec<Parameter> = m
        .parameters
        .iter()
        .map(|k| Parameter::parse(k).map_err(|e| input(format!("{}: {e}", mfile.display()))))
        .collect::<Result<_, _>>()?;
    let mut missing = Vec::new();
    let mut points = Vec::new();
    for job in &m.points {
        let folder = dir.join(&job.out);
        let report = if folder.join(crate::output::COMPLETE).exists() {
            let f = folder.join("report.json");
            let t = std::fs::read_to_string(&f).map_err(|e| input(format!("{}: cannot read: {e}", f.display())))?;
            Some(serde_json::from_str::<Report>(&t).map_err(|e| input(format!("{}: {e}", f.display())))?)
        } else {
            missing.push(job.out.clone());
            None
        };
        points.push(Collected { values: job.values.clone(), report });
    }
    let sign = if m.sense == "minimize" { 1.0 } else { -1.0 };
    let slope = |r: &Report| -> Option<f64> {
        let d = match &params[0] {
            Parameter::Bound(c) => -r.lp.duals.bounds.get(c).copied().flatten()?,
            Parameter::Spec(n) => r.lp.duals.specs.get(n).copied().flatten()?,
        };
        Some(sign * d)
    };
    let out_dir = out.unwrap_or_else(|| dir.join("collected"));
    let output = Output::begin(&out_dir)?;
    let mut csv = format!("{},{COLUMNS}\n", m.parameters.iter().rev().cloned().collect::<Vec<_>>().join(","));
    for p in &points {
        let keys: Vec<String> = p.values.iter().rev().map(|v| v.to_string()).collect();
        let _ = match &p.report {
            None => writeln!(csv, "{},grid,missing,,,,,", keys.join(",")),
            Some(r) => {
                let s = opt(slope(r));
                let cert = r.certificate.as_ref();
                writeln!(
                    csv,
                    "{},grid,{},{},{s},{s},{},{}",
                    keys.join(","),
                    r.lp.status,
                    opt(r.lp.objective.filter(|_| r.lp.status == "optimal")),
                    opt(cert.and_then(|c| c.gap)),
                    cert.map(|c| c.certified.to_string()).unwrap_or_default()
                )
            }
        };
    }
    output.write("tradeoff.csv", csv.as_bytes())?;
    let value = |p: &Collected| p.report.as_ref().and_then(|r| r.lp.objective.filter(|_| r.lp.status == "optimal"));
    let infeasible = |p: &Collected| p.report.as_ref().is_some_and(|r| r.lp.status.contains("infeasible"));
    let stem = output.stage().join("tradeoff");
    if params.len() == 1 {
        let xs: Vec<f64> = points.iter().map(|p| p.values[0]).collect();
        let step = if xs.len() > 1 { (xs[xs.len() - 1] - xs[0]) / (xs.len() - 1) as f64 } else { 1.0 };
        let line: Vec<(f64, f64)> = points.iter().filter_map(|p| value(p).map(|v| (p.values[0], v))).collect();
        let shaded = points
            .iter()
            .filter(|p| infeasible(p))
            .map(|p| ((p.values[0] - step / 2.0).max(xs[0]), (p.values[0] + step / 2.0).min(xs[xs.len() - 1])))
            .collect();
        let base_x = m.base[0];
        let base = base_line(&line, base_x)
            .map(|v| (base_x, v, format!("base experiment ({} = {})", m.parameters[0], short(base_x))));
        let fig = CurvePlot {
            title: format!("{} against {}: {} collected runs", m.objective, m.parameters[0], points.len()),
            x_label: axis(&m.parameters[0]),
            y_label: format!("optimal expected {}", m.objective),
            x_range: (xs[0], xs[xs.len() - 1]),
            solves: line.clone(),
            line,
            breakpoints: Vec::new(),
            infeasible: shaded,
            unsolved: Vec::new(),
            base,
            note: "grid of independent runs, joined by straight lines".into(),
        };
        figures::plot_curve(&fig, &stem).map_err(plot_error)?;
    } else {
        let mut xs: Vec<f64> = points.iter().map(|p| p.values[0]).collect();
        let mut ys: Vec<f64> = points.iter().map(|p| p.values[1]).collect();
        for v in [&mut xs, &mut ys] {
            v.sort_by(f64::total_cmp);
            v.dedup();
        }
        let mut values = vec![vec![f64::NAN; xs.len()]; ys.len()];
        for p in &points {
            let (Some(c), Some(r)) =
                (xs.iter().position(|&x| x == p.values[0]), ys.iter().position(|&y| y == p.values[1]))
            else {
                continue;
            };
            values[r][c] = value(p).unwrap_or(f64::NAN);
        }
        let rows = ys
            .iter()
            .zip(&values)
            .map(|(&y, row)| (y, xs.iter().zip(row).filter(|(_, v)| v.is_finite()).map(|(&x, &v)| [x, v]).collect()))
            .collect();
        heatmap(
            format!("{} over {} x {}: {} collected runs", m.objective, m.parameters[0], m.parameters[1], points.len()),
            (&m.parameters[0], &m.parameters[1]),
            &m.objective,
            xs,
            ys,
            values,
            rows,
            Some((m.base[0], m.base[1])),
            &stem,
        )?;
    }
    output.commit()?;
    if !missing.is_empty() {
        eprintln!(
            "warning: {} of {} points have no finished report: {}",
            missing.len(),
            points.len(),
            missing.join(", ")
        );
    }
    if !quiet {
        crate::print_stdout(&format!(
            "collected {} of {} runs: tradeoff.csv, tradeoff.png, tradeoff.svg in {}\n",
            points.len() - missing.len(),
            points.len(),
            out_dir.display()
        ));
    }
    Ok(if missing.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// The piecewise-linear interpolation of `line` at `x`, inside its range.
fn base_line(line: &[(f64, f64)], x: f64) -> Option<f64> {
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
        assert_eq!(linspace(0.0, 1.0, 3), vec![0.0, 0.5, 1.0]);
        assert_eq!(base_line(&[(0.0, 0.0), (2.0, 4.0)], 1.0), Some(2.0));
    }
}
