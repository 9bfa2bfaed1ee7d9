//! `lcmdp collect DIR`: the report.json files of the runs emitted by `lcmdp tradeoff --emit-jobs DIR` merged
//! into tradeoff.csv and the figure.

use std::fmt::Write as _;
use std::path::PathBuf;

use figures::CurvePlot;
use planner::report::Report;
use planner::tradeoff::Parameter;

use super::tradeoff::plot::{axis, base_line, heatmap, plot_error};
use super::tradeoff::{COLUMNS, Manifest, opt, short};
use super::{MAX_REPORT_BYTES, read_text};
use crate::error::{Error, Outcome};
use crate::output::{COMPLETE, Output, print_stdout};

/// The largest jobs.json read: a manifest lists one line per point (a few hundred bytes each).
const MAX_MANIFEST_BYTES: u64 = 64 << 20;

/// The flags of `lcmdp collect`.
#[derive(Debug, clap::Args)]
pub struct CollectArgs {
    /// The jobs folder (with jobs.json).
    dir: PathBuf,
    /// Output folder (default: DIR/collected).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
}

/// One collected point.
struct Collected {
    values: Vec<f64>,
    report: Option<Report>,
}

fn input(msg: String) -> Error {
    Error::Input(msg)
}

/// `lcmdp collect DIR [--out OUT]`: reads DIR/jobs.json and each point's report.json (through the bounded
/// reader), writes tradeoff.csv (`kind` = `grid`) and the figure into OUT (default DIR/collected).
/// [`Outcome::NotOptimal`] when some point has no finished report (they are listed).
///
/// # Errors
/// A missing or malformed manifest or report, or an output that cannot be written.
pub fn run(args: CollectArgs) -> Result<Outcome, Error> {
    let (dir, quiet) = (&args.dir, args.quiet);
    let mfile = dir.join("jobs.json");
    let text = read_text(&mfile, MAX_MANIFEST_BYTES).map_err(|e| {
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
        let report = if folder.join(COMPLETE).exists() {
            let f = folder.join("report.json");
            let t = read_text(&f, MAX_REPORT_BYTES).map_err(|e| input(format!("{}: cannot read: {e}", f.display())))?;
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
    let out_dir = args.out.clone().unwrap_or_else(|| dir.join("collected"));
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
                    opt(r.lp.objective.filter(|_| r.lp.status == planner::report::Status::Optimal)),
                    opt(cert.and_then(|c| c.gap)),
                    cert.map(|c| c.certified.to_string()).unwrap_or_default()
                )
            }
        };
    }
    output.write("tradeoff.csv", csv.as_bytes())?;
    let value = |p: &Collected| {
        p.report.as_ref().and_then(|r| r.lp.objective.filter(|_| r.lp.status == planner::report::Status::Optimal))
    };
    let infeasible = |p: &Collected| p.report.as_ref().is_some_and(|r| r.lp.status.as_str().contains("infeasible"));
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
        print_stdout(&format!(
            "collected {} of {} runs: tradeoff.csv, tradeoff.png, tradeoff.svg in {}\n",
            points.len() - missing.len(),
            points.len(),
            out_dir.display()
        ));
    }
    Ok(Outcome::from_ok(missing.is_empty()))
}
