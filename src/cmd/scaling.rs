//! `lcmdp scaling`: the solver benchmark of issue 5. One terrain experiment is rescaled to several grid sizes
//! (as in `lcmdp sweep`) and run end to end at each size with each solver method, every run in its own
//! process (`lcmdp run --size R,C --method M --no-figures`), so that its peak memory (`VmHWM`, recorded in its
//! report) is its own. The table has every phase's time, the LP size, the objective, the certificate's gap and
//! the peak memory; the plot is total solve time against LP variables, one series per method.
//!
//! ```toml
//! [scaling]
//! base = "paper.toml"
//! sizes = [[50, 51], [100, 100], [300, 300]]
//! methods = ["decomposition", "lp"]
//! lp_max_variables = 100000
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use planner::Report;
use serde::Deserialize;

use super::{MAX_REPORT_BYTES, default_out_dir, read_text};
use crate::error::{Error, Outcome};
use crate::output::{Output, print_stdout};

/// The flags of `lcmdp scaling`.
#[derive(Debug, clap::Args)]
pub(crate) struct ScalingArgs {
    /// The scaling file (TOML, a `[scaling]` table).
    config: PathBuf,
    /// Output folder (default: beside the scaling file, named after it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
}

/// The scaling file: one `[scaling]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScalingFile {
    scaling: ScalingConfig,
}

/// `[scaling]`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct ScalingConfig {
    /// The terrain experiment to rescale, relative to the scaling file.
    pub base: PathBuf,
    /// Grid sizes `[rows, cols]`, run in this order.
    pub sizes: Vec<[usize; 2]>,
    /// Methods to run at each size (`"decomposition"`, `"lp"`, `"auto"`), in this order.
    pub methods: Vec<String>,
    /// Do not run the `lp` method on LPs with more variables than this (the count is taken from an earlier
    /// method's run at the same size, or the previous size's).
    #[serde(default = "default_lp_max")]
    pub lp_max_variables: u64,
}

fn default_lp_max() -> u64 {
    100_000
}

/// One run of the table.
#[derive(Debug, Clone)]
struct Row {
    /// Grid rows and columns.
    pub size: (usize, usize),
    /// The method.
    pub method: String,
    /// The run's report (None when the run was skipped or failed).
    pub report: Option<Report>,
    /// Why it was skipped or failed.
    pub note: String,
    /// Whether the run was started (it has a folder `RxC_METHOD`).
    pub ran: bool,
}

/// Reads the scaling file (through the planner's bounded reader); errors name the file and the key.
fn load(path: &Path) -> Result<ScalingConfig, String> {
    let file = path.display();
    let text =
        planner::experiment::read_text(path, planner::experiment::MAX_EXPERIMENT_BYTES).map_err(|e| e.to_string())?;
    let cfg: ScalingFile = toml::from_str(&text).map_err(|e| format!("{file}: {}", e.message().trim()))?;
    let cfg = cfg.scaling;
    if cfg.sizes.iter().any(|s| s[0] == 0 || s[1] == 0) {
        return Err(format!("{file}: scaling.sizes: every size needs rows and columns >= 1"));
    }
    if let Some(m) = cfg.methods.iter().find(|m| !["lp", "decomposition", "auto"].contains(&m.as_str())) {
        return Err(format!("{file}: scaling.methods: '{m}' is not a method; expected lp, decomposition or auto"));
    }
    Ok(cfg)
}

/// Runs every size and method as a child process of this executable, writing each run into `dir/RxC_METHOD`.
fn run_all(config: &Path, cfg: &ScalingConfig, dir: &Path, mut progress: impl FnMut(&str)) -> Vec<Row> {
    let base = config.parent().unwrap_or(Path::new(".")).join(&cfg.base);
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("lcmdp"));
    let mut rows = Vec::new();
    let mut known_vars: Option<f64> = None;
    for &[r, c] in &cfg.sizes {
        let mut vars_here: Option<f64> = None;
        for m in &cfg.methods {
            let size = (r, c);
            let vars = vars_here.or(known_vars);
            if m == "lp" && vars.is_some_and(|v| v > cfg.lp_max_variables as f64) {
                let note = format!("skipped: more than {} LP variables", cfg.lp_max_variables);
                progress(&format!("{r} x {c} {m}: {note}"));
                rows.push(Row { size, method: m.clone(), report: None, note, ran: false });
                continue;
            }
            let out = dir.join(format!("{r}x{c}_{m}"));
            progress(&format!("{r} x {c} {m}: running"));
            // The child's error lines are captured and relayed as the child's, not printed as our own.
            let child = Command::new(&exe)
                .arg("run")
                .arg(&base)
                .args(["--size", &format!("{r},{c}"), "--method", m, "--no-figures", "--no-policy", "--quiet", "--out"])
                .arg(&out)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .output();
            // The child's report only if the child finished (its COMPLETE lists it): a run that failed before
            // writing leaves an earlier run's report in its folder.
            let finished = read_text(&out.join(crate::output::COMPLETE), MAX_REPORT_BYTES)
                .is_ok_and(|list| list.lines().any(|l| l.trim() == "report.json"));
            let report = finished
                .then(|| read_text(&out.join("report.json"), MAX_REPORT_BYTES).ok())
                .flatten()
                .and_then(|t| serde_json::from_str::<Report>(&t).ok());
            let exit = |s: &std::process::ExitStatus| match s.code() {
                Some(c) => format!("exit {c}"),
                None => "killed by a signal".to_string(),
            };
            let note = match (&child, &report) {
                (Ok(o), Some(_)) if o.status.success() => String::new(),
                (Ok(o), Some(_)) => exit(&o.status),
                (Ok(o), None) => {
                    let text = String::from_utf8_lossy(&o.stderr);
                    let last = text.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim();
                    progress(&format!("{r} x {c} {m}: the run failed ({}): {last}", exit(&o.status)));
                    format!("failed ({}), no report", exit(&o.status))
                }
                (Err(e), _) => {
                    format!("could not start: {e}")
                }
            };
            if let Some(rep) = &report {
                vars_here = Some(rep.lp.variables as f64);
            }
            if let Some(rep) = &report {
                progress(&format!(
                    "{r} x {c} {m}: solve {:.3} s, total {:.3} s, peak {:.0} MB",
                    rep.timings.solve,
                    total_seconds(rep),
                    rep.memory.peak_rss_mb.unwrap_or(f64::NAN)
                ));
            }
            rows.push(Row { size, method: m.clone(), report, note, ran: true });
        }
        known_vars = vars_here.or(known_vars);
    }
    rows
}

/// Model, DFA, product, pruning, solve, evaluation and simulation seconds added up.
fn total_seconds(rep: &Report) -> f64 {
    planner::Stage::ALL.iter().map(|&s| rep.timings.get(s)).sum()
}

fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

/// The CSV of the runs (one line per run; empty cells for skipped runs).
fn csv(rows: &[Row]) -> String {
    let mut out = String::from(
        "rows,cols,method,product_states,lp_variables,model_s,product_s,prune_s,solve_s,evaluation_s,simulation_s,\
         total_s,peak_rss_mb,objective,lower_bound,gap,certified,iterations,columns,sim_steps_per_s,note\n",
    );
    for row in rows {
        let (r, c) = row.size;
        let _ = write!(out, "{r},{c},{}", row.method);
        match &row.report {
            Some(rep) => {
                let t = &rep.timings;
                let cert = rep.certificate.as_ref();
                let _ = write!(
                    out,
                    ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    rep.product.states_built,
                    rep.lp.variables,
                    t.model,
                    t.product,
                    t.prune,
                    t.solve,
                    t.evaluation,
                    t.simulation,
                    total_seconds(rep),
                    opt(rep.memory.peak_rss_mb),
                    opt(rep.lp.objective),
                    opt(cert.and_then(|c| c.lower_bound)),
                    opt(cert.and_then(|c| c.gap)),
                    opt(cert.map(|c| c.certified)),
                    rep.lp.iterations,
                    opt(rep.lp.decomposition.as_ref().map(|d| d.columns)),
                    opt(rep.simulation.as_ref().map(|s| s.steps_per_second)),
                    row.note
                );
            }
            None => {
                let _ = write!(out, "{}{}", ",".repeat(18), row.note);
            }
        }
        out.push('\n');
    }
    out
}

/// The Markdown table.
fn markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| grid | method | LP variables | product s | prune s | solve s | evaluation s | simulation s | total s | \
         peak MB | objective | certified gap |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for row in rows {
        let (r, c) = row.size;
        match &row.report {
            Some(rep) => {
                let t = &rep.timings;
                let _ = writeln!(
                    out,
                    "| {r} x {c} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} |",
                    row.method,
                    rep.lp.variables,
                    t.product,
                    t.prune,
                    t.solve,
                    t.evaluation,
                    t.simulation,
                    total_seconds(rep),
                    rep.memory.peak_rss_mb.map_or("-".into(), |v| format!("{v:.0}")),
                    rep.lp.objective.map_or("-".into(), |v| format!("{v:.6}")),
                    rep.certificate.as_ref().and_then(|c| c.gap).map_or("-".into(), |v| format!("{v:.1e}")),
                );
            }
            None => {
                let _ = writeln!(out, "| {r} x {c} | {} | {} |||||||||", row.method, row.note);
            }
        }
    }
    out
}

/// `lcmdp scaling CONFIG [--out DIR] [--quiet]`: runs everything, writes `DIR/scaling.{md,csv}` and the
/// log-log plot `DIR/scaling.{png,svg}` (solve time against LP variables, per method).
///
/// # Errors
/// A bad scaling file or output folder, outputs that cannot be written, or [`Error::Internal`] after the
/// outputs when some run failed without a report (a bug of that run).
pub(crate) fn run(args: ScalingArgs) -> Result<Outcome, Error> {
    let cfg = load(&args.config).and_then(|cfg| check_base(&args.config, &cfg).map(|()| cfg)).map_err(Error::Input)?;
    // The output folder is made, checked and locked before the runs; the tables and plots are staged and moved
    // into place at the end, `COMPLETE` last. Each run writes its own subfolder, all-or-nothing as well.
    let dir = args.out.clone().unwrap_or_else(|| default_out_dir(&args.config));
    let output = Output::begin(&dir)?;
    let rows = run_all(&args.config, &cfg, &dir, |line| {
        if !args.quiet {
            eprintln!("scaling: {line}");
        }
    });
    // The runs' folders are this run's files too (listed in COMPLETE); an earlier run's other folders go.
    for row in &rows {
        let name = format!("{}x{}_{}", row.size.0, row.size.1, row.method);
        if row.ran && dir.join(&name).is_dir() {
            output.adopt(&name);
        }
    }
    write_outputs(&rows, &cfg, &output)?;
    output.commit()?;
    if !args.quiet {
        print_stdout(&format!(
            "{}written: scaling.md, scaling.csv, scaling.png, scaling.svg in {}\n",
            markdown(&rows),
            dir.display()
        ));
    }
    if rows.iter().any(|r| r.report.is_none() && !r.note.starts_with("skipped")) {
        return Err(Error::Internal(
            "some runs failed without a report (see their lines above); each is a bug to report".into(),
        ));
    }
    Ok(outcome(&rows))
}

/// Exit 5 when some run's answer is uncertified (as that run's own exit), else 0: a scaling table measures runs,
/// and an infeasible one (a budget too small at some size) is reported as such, but an uncertified answer is
/// never passed as exit 0.
fn outcome(rows: &[Row]) -> Outcome {
    let uncertified: Vec<String> = rows
        .iter()
        .filter(|r| r.report.as_ref().is_some_and(|rep| rep.outcome == planner::Outcome::Uncertified))
        .map(|r| format!("{}x{}_{}", r.size.0, r.size.1, r.method))
        .collect();
    if uncertified.is_empty() {
        return Outcome::Success;
    }
    eprintln!(
        "warning: {} of {} runs returned an uncertified answer (their reports say why): {}",
        uncertified.len(),
        rows.len(),
        uncertified.join(", ")
    );
    Outcome::Uncertified
}

/// Checks the base experiment before any run: it loads, is a terrain experiment, and rescales to every size.
fn check_base(config: &Path, cfg: &ScalingConfig) -> Result<(), String> {
    let file = config.display();
    let base = config.parent().unwrap_or(Path::new(".")).join(&cfg.base);
    let exp = planner::Experiment::load(&base).map_err(|e| format!("{file}: scaling.base: {e}"))?;
    for (i, &[r, c]) in cfg.sizes.iter().enumerate() {
        planner::rescale(&mut exp.clone(), r, c, true).map_err(|e| format!("{file}: scaling.sizes[{i}]: {e}"))?;
    }
    Ok(())
}

/// Writes `scaling.md`, `scaling.csv` and the log-log plot `scaling.{png,svg}` into the staging folder.
fn write_outputs(rows: &[Row], cfg: &ScalingConfig, output: &Output) -> Result<(), Error> {
    output.write("scaling.md", markdown(rows).as_bytes())?;
    output.write("scaling.csv", csv(rows).as_bytes())?;
    let mut series: Vec<(&str, Vec<(f64, f64)>)> = Vec::new();
    for m in &cfg.methods {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| &r.method == m)
            .filter_map(|r| r.report.as_ref())
            .map(|rep| (rep.lp.variables as f64, rep.timings.solve))
            .filter(|&(x, y)| x > 0.0 && y > 0.0)
            .collect();
        if !points.is_empty() {
            series.push((m.as_str(), points));
        }
    }
    if !series.is_empty() {
        figures::plot_loglog(
            "Solve time against LP size",
            "LP variables (pruned product choices)",
            "solve time (s)",
            &series,
            &output.stage().join("scaling"),
        )
        .map_err(|e| Error::write(&output.dir().join("scaling.png"), &e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("lcmdp-scaling-{name}-{}.toml", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn scaling_file_errors_name_the_key() {
        let p = write("method", "[scaling]\nbase = \"paper.toml\"\nsizes = [[10, 10]]\nmethods = [\"simplex\"]\n");
        let e = load(&p).unwrap_err();
        assert!(e.contains("scaling.methods") && e.contains("'simplex'"), "{e}");
        let p = write("size", "[scaling]\nbase = \"paper.toml\"\nsizes = [[0, 10]]\nmethods = [\"lp\"]\n");
        assert!(load(&p).unwrap_err().contains("scaling.sizes"));
        let p = write("key", "[scaling]\nbase = \"paper.toml\"\nsizes = []\nmethods = []\nrepeat = 3\n");
        assert!(load(&p).unwrap_err().contains("repeat"));
        for name in ["method", "size", "key"] {
            let _ = std::fs::remove_file(
                std::env::temp_dir().join(format!("lcmdp-scaling-{name}-{}.toml", std::process::id())),
            );
        }
    }

    /// The fork's report, with the numbers the table reads set by hand.
    fn report() -> Report {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/fork.toml");
        let mut exp = planner::Experiment::load(&path).unwrap();
        exp.simulation.trajectories = 10;
        let mut rep = planner::plan(&exp).unwrap().report();
        rep.lp.variables = 1000;
        rep.lp.objective = Some(2.5);
        rep.lp.iterations = 3;
        let work = |sweeps| planner::report::WorkReport { sweeps, seconds: 0.25 };
        rep.lp.decomposition = Some(planner::report::DecompositionReport {
            columns: 4,
            sweeps: 7,
            profile: planner::report::ProfileReport {
                seeds: work(1),
                pricing: work(2),
                columns: work(3),
                mixture: work(1),
            },
        });
        rep.timings = planner::Timings {
            model: 0.5,
            automata: 0.0,
            product: 0.25,
            prune: 0.125,
            solve: 1.0,
            evaluation: 0.0625,
            simulation: 0.0625,
        };
        rep.memory.peak_rss_mb = Some(12.0);
        let c = rep.certificate.as_mut().unwrap();
        (c.gap, c.lower_bound, c.certified) = (Some(1e-9), Some(2.5), true);
        rep
    }

    #[test]
    fn table_cells_come_from_the_report() {
        let rep = report();
        let rows = vec![
            Row { size: (10, 10), method: "decomposition".into(), report: Some(rep), note: String::new(), ran: true },
            Row {
                size: (10, 10),
                method: "lp".into(),
                report: None,
                note: "skipped: more than 5 LP variables".into(),
                ran: false,
            },
        ];
        // Total = 0.5 + 0.25 + 0.125 + 1 + 0.0625 + 0.0625 = 2.
        let md = markdown(&rows);
        assert!(
            md.contains("| 10 x 10 | decomposition | 1000 | 0.250 | 0.125 | 1.000 | 0.062 | 0.062 | 2.000 | 12 |"),
            "{md}"
        );
        assert!(md.contains("| 10 x 10 | lp | skipped: more than 5 LP variables |"), "{md}");
        let csv = csv(&rows);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
        assert_eq!(lines[0].split(',').count(), lines[2].split(',').count());
        assert!(lines[1].contains(",2,12,2.5,2.5,0.000000001,true,3,4,"), "{}", lines[1]);
    }

    /// One uncertified run makes the command exit 5; certified, infeasible and skipped runs exit 0.
    #[test]
    fn an_uncertified_run_is_not_exit_0() {
        let row = |outcome: Option<planner::Outcome>| {
            let report = outcome.map(|o| Report { outcome: o, ..report() });
            Row { size: (10, 10), method: "lp".into(), report, note: String::new(), ran: true }
        };
        let ok = vec![row(Some(planner::Outcome::Certified)), row(Some(planner::Outcome::Infeasible)), row(None)];
        assert_eq!(outcome(&ok), Outcome::Success);
        let mut bad = ok;
        bad.push(row(Some(planner::Outcome::Uncertified)));
        assert_eq!(outcome(&bad), Outcome::Uncertified);
    }
}
