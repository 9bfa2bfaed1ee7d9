//! `lcmdp tradeoff`: trade-off curves and surfaces. The computation is `planner::tradeoff`; this module reads
//! the flags, writes tradeoff.csv, tradeoff.json and the figure through the all-or-nothing output folder, or
//! (`--emit-jobs`, in [`jobs`]) writes job files for GNU parallel or a Slurm job array, whose reports
//! `lcmdp collect` merges back into the same table and figure.

mod jobs;
pub(crate) mod plot;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use planner::study::linspace;
use planner::tradeoff::{self, Computed, Curve, Parameter, Surface, TradeoffReport};
use planner::{Experiment, StudyFlags};

pub(crate) use jobs::{Job, JobParameter, Kind, Manifest};

use super::{Method, Overrides, load};
use crate::error::{Error, Outcome};
use crate::output::{Output, print_stdout};
use crate::progress::Progress;

/// The flags of `lcmdp tradeoff`. The study's fields left out come from the experiment's `[tradeoff]` table.
#[derive(Debug, clap::Args)]
pub(crate) struct TradeoffArgs {
    /// The experiment file (TOML).
    experiment: PathBuf,
    /// The parameter: bound.<cost> or spec.<name>.min_probability (default: the file's [tradeoff] table).
    #[arg(long, value_parser = Parameter::parse)]
    vary: Option<Parameter>,
    /// The interval's start.
    #[arg(long, allow_negative_numbers = true)]
    from: Option<f64>,
    /// The interval's end.
    #[arg(long, allow_negative_numbers = true)]
    to: Option<f64>,
    /// A second parameter: one exact curve of --vary per value of it.
    #[arg(long, value_parser = Parameter::parse)]
    vary2: Option<Parameter>,
    /// The second parameter's start.
    #[arg(long, allow_negative_numbers = true)]
    from2: Option<f64>,
    /// The second parameter's end.
    #[arg(long, allow_negative_numbers = true)]
    to2: Option<f64>,
    /// Values of the second parameter, evenly spaced [default: 11].
    #[arg(long)]
    steps2: Option<usize>,
    /// Grid points of --vary for --emit-jobs and for the heat map's columns [default: 41].
    #[arg(long)]
    steps: Option<usize>,
    /// Output folder (default: beside the experiment file, `<name>_tradeoff`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
    /// Override `solver.method`.
    #[arg(long, value_enum)]
    method: Option<Method>,
    /// Also write the optimal policy at each vertex of the curve (policy-<k>.json, as policy.json).
    #[arg(long)]
    policies: bool,
    /// Solve every point from scratch instead of from the earlier solves' work (to measure the warm starts).
    #[arg(long)]
    cold: bool,
    /// Do not solve: write one experiment file per grid point, jobs.txt, slurm.sh and jobs.json into DIR.
    #[arg(long, value_name = "DIR")]
    emit_jobs: Option<PathBuf>,
}

impl TradeoffArgs {
    /// The flags of the study (the planner merges them over the `[tradeoff]` table and checks them).
    fn study_flags(&self) -> StudyFlags {
        StudyFlags {
            vary: self.vary.clone(),
            from: self.from,
            to: self.to,
            vary2: self.vary2.clone(),
            from2: self.from2,
            to2: self.to2,
            steps2: self.steps2,
            steps: self.steps,
            policies: self.policies,
            cold: self.cold,
            jobs: self.emit_jobs.is_some(),
        }
    }
}

fn input(msg: String) -> Error {
    Error::Input(msg)
}

/// `lcmdp tradeoff`: the curve (or the surface with `--vary2`), or the job files with `--emit-jobs`.
/// [`Outcome::NotOptimal`] when some solve ended neither certified nor infeasible (that part of the curve is
/// `unsolved`: no uncertified value is on it), or `--policies` could not write every policy (see the warnings).
///
/// # Errors
/// Bad input (a parameter the experiment does not have, an empty interval), a planner failure, or an output
/// that cannot be written.
pub(crate) fn run(args: TradeoffArgs) -> Result<Outcome, Error> {
    let overrides = Overrides { size: None, method: args.method, no_figures: true };
    let exp = load(&args.experiment, overrides)?;
    let study = exp.study(&args.study_flags())?;
    if let Some(dir) = &args.emit_jobs {
        return jobs::emit(&args, &exp, &study, dir);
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
    let computed = tradeoff::study(&exp, &study, &progress, &mut progress_line)?;
    drop(progress);
    let (report, text, warnings) = match computed {
        Computed::Curve(c) => {
            output.write("tradeoff.csv", &curve_csv(&c)?)?;
            plot::plot_curve(&c, &output.stage().join("tradeoff"))?;
            let mut text = curve_summary(&c);
            let mut warnings = c.warnings.clone();
            if study.policies {
                let (lines, w) = write_policies(&exp, &c, &output)?;
                text.push_str(&lines);
                warnings.extend(w);
            }
            (TradeoffReport::new(&exp, Some(*c), None), text, warnings)
        }
        Computed::Surface(s) => {
            let xs = linspace(study.first.from, study.first.to, study.steps);
            output.write("tradeoff.csv", &surface_csv(&s, &xs)?)?;
            plot::plot_surface(&s, &xs, &exp, &study.first.parameter, &output.stage().join("tradeoff"))?;
            let text = surface_summary(&s);
            let warnings = s.rows.iter().flat_map(|r| r.curve.warnings.clone()).collect();
            (TradeoffReport::new(&exp, None, Some(s)), text, warnings)
        }
    };
    let json = serde_json::to_vec_pretty(&report).map_err(|e| Error::write(&dir.join("tradeoff.json"), &e))?;
    output.write("tradeoff.json", &json)?;
    output.commit()?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    if !quiet {
        print_stdout(&format!(
            "{text}written: tradeoff.csv, tradeoff.json, tradeoff.png, tradeoff.svg in {}\n",
            dir.display()
        ));
    }
    Ok(Outcome::from_ok(warnings.is_empty()))
}

/// The default output folder: beside the experiment file, `<stem>_tradeoff`.
fn default_dir(path: &Path) -> PathBuf {
    let stem = path.file_stem().map_or("experiment".into(), |s| s.to_string_lossy().into_owned());
    path.with_file_name(format!("{stem}_tradeoff"))
}

/// Compact numbers for messages and labels.
pub(crate) fn short(v: f64) -> String {
    if v.abs() < 1e-9 {
        return "0".into();
    }
    // Just below 1 (a probability near its largest) show three digits of `1 - v`.
    let near_one = 1.0 - v.abs();
    let decimals = if near_one > 0.0 && near_one < 1e-4 { (-near_one.log10()).ceil() as usize + 2 } else { 6 };
    let s = if v.abs() >= 1e5 || v.abs() < 1e-3 { format!("{v:.4e}") } else { format!("{v:.decimals$}") };
    if s.contains('.') && !s.contains('e') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// A number, or nothing (an empty CSV cell).
pub(crate) fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

/// The CSV columns after the parameters.
pub(crate) const COLUMNS: [&str; 7] = ["kind", "status", "value", "left_slope", "right_slope", "gap", "certified"];

/// A CSV table in memory, through the `csv` crate: a field with a comma, a quote or a line break (a spec or
/// cost name in the header) is quoted as RFC 4180 says; lines end in `\n`.
pub(crate) struct Table(csv::Writer<Vec<u8>>);

impl Table {
    /// A table with the parameters' keys (`keys`) and [`COLUMNS`] as its header.
    pub(crate) fn new(keys: &[String]) -> Table {
        let w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
        let mut t = Table(w);
        t.row(keys.iter().map(String::as_str).chain(COLUMNS));
        t
    }

    /// One record.
    pub(crate) fn row<'a>(&mut self, fields: impl IntoIterator<Item = &'a str>) {
        // Writing into memory cannot fail.
        let _ = self.0.write_record(fields);
    }

    /// The table's bytes.
    pub(crate) fn into_bytes(self) -> Result<Vec<u8>, Error> {
        self.0.into_inner().map_err(|e| Error::Internal(format!("tradeoff.csv: {}", e.error())))
    }
}

/// tradeoff.csv of a curve: every solve (`kind` = its role) and every breakpoint, by increasing x.
fn curve_csv(c: &Curve) -> Result<Vec<u8>, Error> {
    let mut t = Table::new(std::slice::from_ref(&c.key));
    curve_rows(c, None, &mut t);
    t.into_bytes()
}

fn curve_rows(c: &Curve, prefix: Option<f64>, t: &mut Table) {
    let mut rows: Vec<(f64, Vec<String>)> = c
        .points
        .iter()
        .map(|p| {
            let s = opt(p.slope);
            let cert = p.certified.map(|b| b.to_string()).unwrap_or_default();
            let fields =
                [p.x.to_string(), p.role.clone(), p.status.clone(), opt(p.value), s.clone(), s, opt(p.gap), cert];
            (p.x, fields.into())
        })
        .collect();
    rows.extend(c.breakpoints.iter().map(|b| {
        let fields = [
            b.x.to_string(),
            if b.jump.is_some() { "jump" } else { "breakpoint" }.into(),
            "optimal".into(),
            b.value.to_string(),
            b.left_slope.to_string(),
            b.right_slope.to_string(),
            opt(b.gap),
            b.certified.to_string(),
        ];
        (b.x, fields.into())
    }));
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let prefix = prefix.map(|y| y.to_string());
    for (_, r) in &rows {
        t.row(prefix.iter().chain(r).map(String::as_str));
    }
}

/// tradeoff.csv of a surface: per row its solves and breakpoints, and the curve read at `xs` (`kind` =
/// `grid`).
fn surface_csv(s: &Surface, xs: &[f64]) -> Result<Vec<u8>, Error> {
    let key1 = s.rows.first().map_or(String::new(), |r| r.curve.key.clone());
    let mut t = Table::new(&[s.key.clone(), key1]);
    for row in &s.rows {
        curve_rows(&row.curve, Some(row.y), &mut t);
        let y = row.y.to_string();
        for &x in xs {
            let at = x.to_string();
            match row.curve.value_at(x) {
                Some(v) => t.row([y.as_str(), &at, "grid", "optimal", &v.to_string(), "", "", "", ""]),
                None => t.row([y.as_str(), &at, "grid", "infeasible", "", "", "", "", ""]),
            }
        }
    }
    t.into_bytes()
}

fn curve_summary(c: &Curve) -> String {
    let mut t = format!(
        "tradeoff of {} ({}) over {} in [{}, {}]: {} solves ({}), {} {}, {:.3} s (setup {:.3} s, {}; the solver \
         alone {:.3} s, {} sweeps)\n",
        c.objective,
        c.sense,
        c.key,
        short(c.from),
        short(c.to),
        c.stats.solves,
        if c.stats.warm_starts { "warm started" } else { "cold" },
        c.stats.breakpoints,
        if c.steps { "jumps (a staircase: the budget counts whole units)" } else { "breakpoints" },
        c.stats.seconds,
        c.stats.setup_seconds,
        if c.steps { "per solve: each budget its own product" } else { "once" },
        c.stats.solve_seconds,
        c.stats.sweeps
    );
    if c.method == "basis_walk" {
        let _ = writeln!(
            t,
            "  by the basis walk: {} pieces, {} pricing solves, {} kinks merged (slopes within {:.0e}), values \
             certified to {:.0e} relative",
            c.pieces.len(),
            c.stats.pricing_solves,
            c.pieces.iter().map(|p| p.merged).sum::<u32>(),
            c.slope_tolerance.unwrap_or(f64::NAN),
            c.tolerance
        );
    }
    if let Some(why) = &c.fallback {
        let _ = writeln!(t, "  {why}");
    }
    if let Some(b) = &c.boundary {
        let _ = writeln!(t, "  feasibility boundary: {} = {} ({})", c.key, short(b.at), b.method);
    }
    for r in &c.infeasible {
        let _ = writeln!(t, "  infeasible: [{}, {}]", short(r[0]), short(r[1]));
    }
    if let Some(s) = c.slack.filter(|s| *s < c.to)
        && let Some(v) = c.vertices.last()
    {
        let _ = writeln!(
            t,
            "  slack from {} = {}: {} {} up to {}",
            c.key,
            short(s.max(c.from)),
            c.objective,
            short(v[1]),
            short(c.to)
        );
    }
    for r in &c.unsolved {
        let _ =
            writeln!(t, "  not solved: ({}, {}) (the solver failed there; see the warnings)", short(r[0]), short(r[1]));
    }
    for v in c.vertices.first().iter().chain(c.vertices.last().filter(|_| c.vertices.len() > 1).iter()) {
        let _ = writeln!(t, "  end {}: {} {}", short(v[0]), c.objective, short(v[1]));
    }
    for b in &c.breakpoints {
        if let Some(jump) = b.jump {
            let _ = writeln!(
                t,
                "  step at {}: {} {} (jumps by {}){}",
                short(b.x),
                c.objective,
                short(b.value),
                short(jump),
                b.gap.map(|g| format!(", gap {g:.1e}")).unwrap_or_default()
            );
            continue;
        }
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

/// `--policies`: a full plan at each vertex of the curve (on the flat part beyond the slack point, the plan at
/// the slack point: its policy meets every larger budget), its policy written as `policy-<k>.json` (the format
/// of `lcmdp run`'s policy.json). All of them or none: when the plan at some vertex is not certified no policy
/// file is written, and the warnings say which. Returns the summary lines and the warnings.
fn write_policies(exp: &Experiment, c: &Curve, output: &Output) -> Result<(String, Vec<String>), Error> {
    let slot = exp.slot(&c.parameter).map_err(input)?;
    let mut files = Vec::new();
    let mut warnings = Vec::new();
    let mut planned: Vec<(f64, Vec<u8>)> = Vec::new();
    for (k, v) in c.vertices.iter().enumerate() {
        let x = match c.slack {
            Some(s) if v[0] > s => s,
            _ => v[0],
        };
        let name = format!("policy-{k}.json");
        let bytes = match planned.iter().find(|(y, _)| *y == x) {
            Some((_, bytes)) => bytes.clone(),
            None => {
                let mut e = exp.clone();
                e.set_value(slot, x);
                e.simulation.trajectories = 0;
                let plan = planner::plan(&e)?;
                if plan.outcome() != planner::Outcome::Certified {
                    warnings.push(format!(
                        "--policies: the plan at {} = {x} ended {}: no policy file is written",
                        c.key,
                        plan.outcome().as_str()
                    ));
                    continue;
                }
                let policy = plan.policy_file()?;
                let bytes = serde_json::to_vec(&policy)
                    .map_err(|e| Error::Write { file: name.clone(), message: e.to_string() })?;
                planned.push((x, bytes.clone()));
                bytes
            }
        };
        files.push((name, bytes, v[0], x));
    }
    let mut text = String::new();
    if !warnings.is_empty() {
        return Ok((text, warnings));
    }
    for (name, bytes, x, planned) in &files {
        output.write(name, bytes)?;
        let slack = if planned == x {
            String::new()
        } else {
            format!(" (the one at {}: the budget is slack)", short(*planned))
        };
        let _ = writeln!(text, "  {name}: the policy at {} = {}{slack}", c.key, short(*x));
    }
    Ok((text, warnings))
}
