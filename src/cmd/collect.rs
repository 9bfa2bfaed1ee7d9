//! `lcmdp collect DIR`: the report.json files of the runs emitted by `lcmdp tradeoff --emit-jobs DIR` merged
//! into tradeoff.csv and the figure. Each report is checked against its job first (the experiment file by name
//! and content hash, the objective and sense, the varied parameters' values): a report of another point, of
//! another experiment or left by an earlier `--emit-jobs` is refused, naming the point.

use std::path::{Path, PathBuf};

use figures::CurvePlot;
use planner::Outcome as PlanOutcome;
use planner::report::Report;
use planner::study::num;

use super::tradeoff::plot::{axis, base_line, drawable, drawable_range, heatmap, plot_error};
use super::tradeoff::{Job, JobParameter, Kind, Manifest, Table, opt, short};
use super::{MAX_REPORT_BYTES, read_text};
use crate::error::{Error, Outcome};
use crate::output::{COMPLETE, Output, print_stdout};

/// The largest jobs.json read: a manifest lists one entry per point (a few hundred bytes each, at most
/// [`planner::study::MAX_JOB_POINTS`] points).
const MAX_MANIFEST_BYTES: u64 = 16 << 20;

/// The flags of `lcmdp collect`.
#[derive(Debug, clap::Args)]
pub(crate) struct CollectArgs {
    /// The jobs folder (with jobs.json).
    dir: PathBuf,
    /// Output folder (default: DIR/collected).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
}

/// One collected point: its values, and its report when its run finished.
struct Collected {
    values: Vec<f64>,
    report: Option<Report>,
}

impl Collected {
    /// How its run ended (`None` without a report).
    fn outcome(&self) -> Option<PlanOutcome> {
        self.report.as_ref().map(|r| r.outcome)
    }

    /// Its value: the objective of a certified answer only.
    fn value(&self) -> Option<f64> {
        self.report.as_ref().filter(|r| r.outcome == PlanOutcome::Certified).and_then(|r| r.lp.objective)
    }
}

fn input(msg: String) -> Error {
    Error::Input(msg)
}

/// What a point is, for messages: `point 3 (point-0003.toml, bound.length = 120)`.
fn describe(k: usize, job: &Job, params: &[JobParameter]) -> String {
    let values: Vec<String> = params.iter().zip(&job.values).map(|(p, v)| format!("{} = {}", p.key, num(*v))).collect();
    format!("point {k} ({}, {})", job.file, values.join(", "))
}

fn sense(s: planner::report::Sense) -> &'static str {
    match s {
        planner::report::Sense::Minimize => "minimize",
        planner::report::Sense::Maximize => "maximize",
    }
}

/// Checks `r`, the report in `folder`, against its job: the experiment file it ran (by name and content hash),
/// the report's version, the objective and its sense, and each varied parameter's value (exactly).
fn check(r: &Report, m: &Manifest, k: usize, job: &Job, file: &Path) -> Result<(), Error> {
    let point = describe(k, &m.points[k], &m.parameters);
    let fail = |what: String| {
        input(format!(
            "{}: {point}: {what}: not this job's report (a stale folder from an earlier --emit-jobs, or another \
             experiment's run?); run the point again",
            file.display()
        ))
    };
    if r.schema_version != planner::report::SCHEMA_VERSION {
        return Err(input(format!(
            "{}: {point}: schema_version {}: expected {} (written by another lcmdp); run the point again",
            file.display(),
            r.schema_version,
            planner::report::SCHEMA_VERSION
        )));
    }
    let e = &r.experiment;
    let name = |f: &str| Path::new(f).file_name().map(|n| n.to_os_string());
    match &e.file {
        Some(f) if name(f) == name(&job.file) => {}
        Some(f) => return Err(fail(format!("experiment.file is '{f}', expected {}", job.file))),
        None => return Err(fail(format!("experiment.file is null, expected {}", job.file))),
    }
    if e.file_hash.as_deref() != Some(job.content_hash.as_str()) {
        return Err(fail(format!(
            "experiment.file_hash is {}, expected {} (the hash of the point's file when it was emitted)",
            e.file_hash.as_deref().unwrap_or("null"),
            job.content_hash
        )));
    }
    if e.objective.cost != m.objective || e.objective.sense != m.sense {
        return Err(fail(format!(
            "experiment.objective is to {} '{}', expected to {} '{}'",
            sense(e.objective.sense),
            e.objective.cost,
            sense(m.sense),
            m.objective
        )));
    }
    for (p, &want) in m.parameters.iter().zip(&job.values) {
        let got = match p.kind {
            Kind::Bound => e.bounds.iter().find(|b| b.cost == p.name).map(|b| b.max),
            Kind::Spec => e.specs.iter().find(|s| s.name == p.name).map(|s| s.min_probability),
            Kind::Chance => r.chance.get(&p.name).map(|c| c.min_probability),
            Kind::ChanceBudget => r.chance.get(&p.name).map(|c| c.budget.budget),
        };
        match got {
            Some(v) if v == want => {}
            Some(v) => return Err(fail(format!("{} is {}, expected {}", p.key, num(v), num(want)))),
            None => return Err(fail(format!("it has no {}", p.key))),
        }
    }
    Ok(())
}

/// `lcmdp collect DIR [--out OUT]`: reads DIR/jobs.json ([`Manifest::parse`]) and each point's report.json
/// (through the bounded reader), checks each against its job, writes tradeoff.csv (`kind` = `grid`) and the
/// figure into OUT (default DIR/collected). Only certified answers are values; [`Outcome::NotOptimal`] when
/// some point has no finished report, or one that is not certified, infeasible or optimal (they are listed).
///
/// # Errors
/// A missing or malformed manifest (exit 2 naming the field), a report that is malformed or not its job's
/// (exit 2 naming the point), or an output that cannot be written.
pub(crate) fn run(args: CollectArgs) -> Result<Outcome, Error> {
    let (dir, quiet) = (&args.dir, args.quiet);
    let mfile = dir.join("jobs.json");
    let text = read_text(&mfile, MAX_MANIFEST_BYTES).map_err(|e| {
        input(format!("{}: cannot read (written by `lcmdp tradeoff --emit-jobs`): {e}", mfile.display()))
    })?;
    let m = Manifest::parse(&text).map_err(|e| input(format!("{}: {e}", mfile.display())))?;
    let two = m.parameters.len() == 2;
    // The figure's axes: the points' values must span a range a figure can show (a heat map's cells reach
    // half a cell beyond the outer values, at least 0.5 around a single one).
    for (i, p) in m.parameters.iter().enumerate() {
        let lo = m.points.iter().map(|q| q.values[i]).fold(f64::INFINITY, f64::min);
        let hi = m.points.iter().map(|q| q.values[i]).fold(f64::NEG_INFINITY, f64::max);
        // (One value of a curve's x is always shown: the figure widens the axis around it.)
        let half = if hi > lo { (hi - lo) / 2.0 } else { 0.5 };
        let ok = match (two, hi > lo) {
            (true, _) => drawable(lo - half, hi + half),
            (false, true) => drawable(lo, hi),
            (false, false) => true,
        };
        if !ok {
            return Err(input(format!(
                "{}: points: the values of {} span [{}, {}], which no figure can show (a width beyond the \
                 largest number, or too few numbers between them)",
                mfile.display(),
                p.key,
                num(lo),
                num(hi)
            )));
        }
    }
    let mut missing = Vec::new();
    let mut unusable = Vec::new();
    let mut points = Vec::new();
    for (k, job) in m.points.iter().enumerate() {
        let folder = dir.join(&job.out);
        let report = if folder.join(COMPLETE).is_file() {
            let f = folder.join("report.json");
            let t = read_text(&f, MAX_REPORT_BYTES).map_err(|e| input(format!("{}: cannot read: {e}", f.display())))?;
            let r = serde_json::from_str::<Report>(&t).map_err(|e| input(format!("{}: {e}", f.display())))?;
            check(&r, &m, k, job, &f)?;
            if !matches!(r.outcome, PlanOutcome::Certified | PlanOutcome::Infeasible) {
                unusable.push(format!("{} ({})", job.out, r.outcome.as_str()));
            }
            Some(r)
        } else {
            missing.push(job.out.clone());
            None
        };
        points.push(Collected { values: job.values.clone(), report });
    }
    let sign = if m.sense == planner::report::Sense::Minimize { 1.0 } else { -1.0 };
    let slope = |r: &Report| -> Option<f64> {
        let p = &m.parameters[0];
        let d = match p.kind {
            Kind::Bound => -r.lp.duals.bounds.get(&p.name).copied().flatten()?,
            Kind::Spec => r.lp.duals.specs.get(&p.name).copied().flatten()?,
            Kind::Chance => r.chance.get(&p.name)?.dual?,
            // A staircase: flat between the budgets where it jumps, no dual.
            Kind::ChanceBudget => return None,
        };
        Some(sign * d)
    };
    let out_dir = args.out.clone().unwrap_or_else(|| dir.join("collected"));
    let output = Output::begin(&out_dir)?;
    let keys: Vec<String> = m.parameters.iter().rev().map(|p| p.key.clone()).collect();
    let mut table = Table::new(&keys);
    for p in &points {
        let mut row: Vec<String> = p.values.iter().rev().map(|v| v.to_string()).collect();
        row.push("grid".into());
        match &p.report {
            None => row.extend(["missing".to_string(), String::new(), String::new(), String::new()]),
            Some(r) => {
                // An answer that is not certified is no value: its row says so, without the numbers.
                let status = match r.outcome {
                    PlanOutcome::Certified | PlanOutcome::Infeasible => r.lp.status.as_str().to_string(),
                    o => o.as_str().to_string(),
                };
                let s = opt(p.value().and(slope(r)));
                row.extend([status, opt(p.value()), s.clone(), s]);
            }
        }
        let cert = p.report.as_ref().and_then(|r| r.certificate.as_ref());
        row.push(opt(cert.and_then(|c| c.gap)));
        row.push(cert.map(|c| c.certified.to_string()).unwrap_or_default());
        table.row(row.iter().map(String::as_str));
    }
    output.write("tradeoff.csv", &table.into_bytes()?)?;
    let infeasible = |p: &Collected| p.outcome() == Some(PlanOutcome::Infeasible);
    let stem = output.stage().join("tradeoff");
    let keys: Vec<&str> = m.parameters.iter().map(|p| p.key.as_str()).collect();
    if !two {
        let mut order: Vec<&Collected> = points.iter().collect();
        order.sort_by(|a, b| a.values[0].total_cmp(&b.values[0]));
        let (lo, hi) = (order[0].values[0], order[order.len() - 1].values[0]);
        let x_range = drawable_range(lo, hi);
        // Each infeasible point shades half the mean spacing to each side.
        let step =
            if order.len() > 1 { (hi / 2.0 - lo / 2.0) / (order.len() - 1) as f64 } else { x_range.1 - x_range.0 };
        let line: Vec<(f64, f64)> = order.iter().filter_map(|p| p.value().map(|v| (p.values[0], v))).collect();
        let shaded = order
            .iter()
            .filter(|p| infeasible(p))
            .map(|p| ((p.values[0] - step / 2.0).max(x_range.0), (p.values[0] + step / 2.0).min(x_range.1)))
            .collect();
        let base_x = m.base[0];
        let base =
            base_line(&line, base_x).map(|v| (base_x, v, format!("base experiment ({} = {})", keys[0], short(base_x))));
        let fig = CurvePlot {
            title: format!("{} against {}: {} collected runs", m.objective, keys[0], points.len()),
            x_label: axis(keys[0]),
            y_label: format!("optimal expected {}", m.objective),
            x_range,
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
            values[r][c] = p.value().unwrap_or(f64::NAN);
        }
        let rows = ys
            .iter()
            .zip(&values)
            .map(|(&y, row)| (y, xs.iter().zip(row).filter(|(_, v)| v.is_finite()).map(|(&x, &v)| [x, v]).collect()))
            .collect();
        heatmap(
            format!("{} over {} x {}: {} collected runs", m.objective, keys[0], keys[1], points.len()),
            (keys[0], keys[1]),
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
    if !unusable.is_empty() {
        eprintln!(
            "warning: {} of {} points have no certified answer (not used as values): {}",
            unusable.len(),
            points.len(),
            unusable.join(", ")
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
    Ok(Outcome::from_ok(missing.is_empty() && unusable.is_empty()))
}
