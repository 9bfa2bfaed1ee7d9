//! `lcmdp sweep`: the pruning table of the paper. The measurement is `planner::sweep`; this module writes
//! the table (Markdown, CSV) and the log-log plots of LP solve time against LP variables.

use std::fmt::Write as _;
use std::path::PathBuf;

use lp_solver::LpStatus;
use planner::sweep::{OBJECTIVE_TOLERANCE, SizeResult, Solve, Solved, SweepConfig, load, run_sweep, status_key};

use super::default_out_dir;
use crate::error::{Error, Outcome};
use crate::output::{Output, print_stdout};

/// The flags of `lcmdp sweep`.
#[derive(Debug, clap::Args)]
pub(crate) struct SweepArgs {
    /// The sweep file (TOML, a `[sweep]` table).
    config: PathBuf,
    /// Output folder (default: beside the sweep file, named after it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long)]
    quiet: bool,
}

/// The CSV header of [`csv`].
const CSV_HEADER: &str = "rows,cols,model_states,model_choices,dfa_states,variables_np,variables_reachable,\
variables_wp,variables_paper_rule,status_np,status_wp,lp_seconds_np,lp_seconds_wp,solve_seconds_np,solve_seconds_wp,iterations_np,\
iterations_wp,objective_np,objective_wp,objectives_agree,product_prune_seconds_wp,full_product_seconds_np";

/// The table as CSV: [`CSV_HEADER`], then one line per size. A skipped LP has status `skipped` and empty
/// numbers; `objectives_agree` is `true`, `false` or empty (not both solved).
fn csv(rows: &[SizeResult]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    let status = |s: &Solve| match s {
        Solve::Skipped { .. } => "skipped".to_string(),
        Solve::Done(d) => status_key(d.status).to_string(),
    };
    let num = |s: &Solve, f: fn(&Solved) -> String| s.done().map(f).unwrap_or_default();
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.6},{}",
            r.rows,
            r.cols,
            r.states,
            r.choices,
            r.dfa_states,
            r.np_variables,
            r.reachable_variables,
            r.wp_variables,
            r.paper_variables,
            status(&r.np),
            status(&r.wp),
            num(&r.np, |d| format!("{:.6}", d.lp_seconds)),
            num(&r.wp, |d| format!("{:.6}", d.lp_seconds)),
            num(&r.np, |d| format!("{:.6}", d.solve_seconds)),
            num(&r.wp, |d| format!("{:.6}", d.solve_seconds)),
            num(&r.np, |d| d.iterations.to_string()),
            num(&r.wp, |d| d.iterations.to_string()),
            num(&r.np, |d| format!("{:.9}", d.objective)),
            num(&r.wp, |d| format!("{:.9}", d.objective)),
            r.objectives_agree().map(|a| a.to_string()).unwrap_or_default(),
            r.product_prune_seconds,
            r.full_product_seconds.map(|s| format!("{s:.6}")).unwrap_or_default(),
        );
    }
    out
}

/// Thousands separators: `1234567` -> `1,234,567`.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

/// The cell of a solve time: seconds, or why there is none.
fn time_cell(s: &Solve, limit: f64) -> String {
    match s {
        Solve::Skipped { limit } => format!("not run (> {} variables)", grouped(*limit)),
        Solve::Done(d) if d.status == LpStatus::MaxTime => format!("time limit ({limit:.0} s)"),
        Solve::Done(d) if d.status == LpStatus::Optimal => format!("{:.2}", d.lp_seconds),
        // clarabel reports AlmostSolved when it stops (for example at the time limit) with an iterate that
        // meets its reduced tolerances.
        Solve::Done(d) if d.status == LpStatus::AlmostOptimal && d.solve_seconds >= limit => {
            format!("{:.2} (time limit, reduced accuracy)", d.lp_seconds)
        }
        Solve::Done(d) => format!("{:.2} ({})", d.lp_seconds, d.status),
    }
}

fn objective_cell(s: &Solve) -> String {
    match s.done() {
        Some(d) if d.status.is_optimal() => format!("{:.6}", d.objective),
        Some(d) => d.status.to_string(),
        None => "-".into(),
    }
}

/// The table as Markdown: one row per size, then notes on what was skipped and how the columns are measured.
fn markdown(rows: &[SizeResult], cfg: &SweepConfig) -> String {
    let mut out = String::new();
    out.push_str(
        "| grid | model states | LP variables NP | LP variables WP | WP / NP variables | paper's rule | LP time NP (s) \
         | LP time WP (s) | WP / NP time | objective NP | objective WP | agree | product + prune WP (s) |\n",
    );
    out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|---:|\n");
    for r in rows {
        let ratio = match (r.np.done(), r.wp.done()) {
            (Some(a), Some(b)) if a.status.is_optimal() && b.status.is_optimal() && a.lp_seconds > 0.0 => {
                format!("{:.2}", b.lp_seconds / a.lp_seconds)
            }
            _ => "-".into(),
        };
        let agree = match r.objectives_agree() {
            Some(true) => "yes",
            Some(false) => "**NO**",
            None => "-",
        };
        let _ = writeln!(
            out,
            "| {} x {} | {} | {} | {} | {:.2} | {} | {} | {} | {} | {} | {} | {} | {:.2} |",
            r.rows,
            r.cols,
            grouped(r.states as u64),
            grouped(r.np_variables),
            grouped(r.wp_variables as u64),
            r.wp_variables as f64 / r.np_variables.max(1) as f64,
            grouped(r.paper_variables as u64),
            time_cell(&r.np, cfg.solve_time_limit),
            time_cell(&r.wp, cfg.solve_time_limit),
            ratio,
            objective_cell(&r.np),
            objective_cell(&r.wp),
            agree,
            r.product_prune_seconds,
        );
    }
    out.push('\n');
    let _ = writeln!(
        out,
        "NP: the LP over the full product |S| x |Q| (every choice of every product state). WP: the LP over the \
         reachable product after exact pruning (same optimum). Paper's rule: the variables the paper's pruning rule \
         keeps (counted only; that rule can change the optimum). LP time: assembling and solving the LP (wall \
         clock); the CSV also has the solver's own time. The no-pruning LP is not run above {} variables, no LP \
         above {} variables; each solve stops after {:.0} s. `agree`: the two objectives differ by at most {:e} \
         relative.",
        grouped(cfg.unpruned_max_variables),
        grouped(cfg.pruned_max_variables),
        cfg.solve_time_limit,
        OBJECTIVE_TOLERANCE
    );
    out
}

/// The paper's table (Feyzabadi & Carpin): LP variables without and with pruning, solve seconds without and
/// with pruning.
const PAPER_TABLE: [(u64, u64, f64, f64); 4] =
    [(1527, 887, 54.16, 10.9), (2035, 1322, 87.43, 21.18), (2960, 2015, 178.74, 41.73), (4182, 2935, 372.57, 83.21)];

/// Writes `STEM.md`, `STEM.csv`, `STEM.png`/`.svg` (LP time against LP variables, ours and the paper's) and
/// `STEM_variables.png`/`.svg` (LP variables against grid cells) into the output folder's staging folder.
///
/// # Errors
/// [`Error::Write`] naming the file that cannot be written or drawn.
fn write_outputs(rows: &[SizeResult], cfg: &SweepConfig, output: &Output, stem: &str) -> Result<(), Error> {
    output.write(&format!("{stem}.md"), markdown(rows, cfg).as_bytes())?;
    output.write(&format!("{stem}.csv"), csv(rows).as_bytes())?;
    let plot_error = |name: String| move |e: figures::Error| Error::write(&output.dir().join(name), &e);

    let solved = |f: fn(&SizeResult) -> (&Solve, f64)| -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| {
                let (s, x) = f(r);
                s.done().filter(|d| d.status.is_optimal() && d.lp_seconds > 0.0).map(|d| (x, d.lp_seconds))
            })
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    };
    let np = solved(|r| (&r.np, r.np_variables as f64));
    let wp = solved(|r| (&r.wp, r.wp_variables as f64));
    let paper_np: Vec<(f64, f64)> = PAPER_TABLE.iter().map(|p| (p.0 as f64, p.2)).collect();
    let paper_wp: Vec<(f64, f64)> = PAPER_TABLE.iter().map(|p| (p.1 as f64, p.3)).collect();
    let series = [
        ("no pruning (NP)", np),
        ("exact pruning (WP)", wp),
        ("paper, no pruning (other machine)", paper_np),
        ("paper, with pruning (other machine)", paper_wp),
    ];
    figures::plot_loglog(
        "LP solve time against LP size",
        "LP variables",
        "LP time (s)",
        &series,
        &output.stage().join(stem),
    )
    .map_err(plot_error(format!("{stem}.png")))?;

    let mut by_cells: Vec<&SizeResult> = rows.iter().collect();
    by_cells.sort_by_key(|r| r.rows * r.cols);
    let np_vars = by_cells.iter().map(|r| ((r.rows * r.cols) as f64, r.np_variables as f64)).collect();
    let wp_vars = by_cells.iter().map(|r| ((r.rows * r.cols) as f64, r.wp_variables as f64)).collect();
    figures::plot_loglog(
        "LP variables against grid size",
        "grid cells",
        "LP variables",
        &[("no pruning (NP)", np_vars), ("exact pruning (WP)", wp_vars)],
        &output.stage().join(format!("{stem}_variables")),
    )
    .map_err(plot_error(format!("{stem}_variables.png")))?;
    Ok(())
}

/// `lcmdp sweep CONFIG [--out DIR] [--quiet]`: runs the sweep, writes the outputs into `DIR` (default: beside
/// the config file, named after it) and prints a line per step to stderr unless `--quiet`.
/// [`Outcome::NotOptimal`] if some NP and WP objectives disagree.
///
/// # Errors
/// A bad config or output folder, a failure while running (a bug), or outputs that cannot be written.
pub(crate) fn run(args: SweepArgs) -> Result<Outcome, Error> {
    let cfg = load(&args.config)?;
    // The output folder is made, checked and locked before the work starts; the files are staged and moved
    // into place at the end, `COMPLETE` last (as for `lcmdp run`).
    let dir = args.out.clone().unwrap_or_else(|| default_out_dir(&args.config));
    let output = Output::begin(&dir)?;
    let rows = run_sweep(&args.config, &cfg, |line| {
        if !args.quiet {
            eprintln!("sweep: {line}");
        }
    })?;
    let stem = args.config.file_stem().map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    write_outputs(&rows, &cfg, &output, &stem)?;
    let files = output.commit()?;
    if !args.quiet {
        let names: Vec<String> =
            files.iter().filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect();
        print_stdout(&format!("{}written: {} in {}\n", markdown(&rows, &cfg), names.join(", "), dir.display()));
    }
    if rows.iter().any(|r| r.objectives_agree() == Some(false)) {
        eprintln!("warning: the NP and WP objectives differ by more than {OBJECTIVE_TOLERANCE:e} at some size");
        return Ok(Outcome::NotOptimal);
    }
    Ok(Outcome::Success)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solved(status: LpStatus, objective: f64, seconds: f64) -> Solve {
        Solve::Done(Solved {
            status,
            objective,
            lp_seconds: seconds,
            solve_seconds: seconds,
            iterations: 9,
            variables: 7,
        })
    }

    fn row(np: Solve, wp: Solve) -> SizeResult {
        SizeResult {
            rows: 12,
            cols: 12,
            states: 144,
            choices: 526,
            dfa_states: 3,
            np_variables: 1578,
            reachable_variables: 1200,
            wp_variables: 1111,
            paper_variables: 900,
            product_prune_seconds: 0.001,
            full_product_seconds: Some(0.002),
            np,
            wp,
        }
    }

    #[test]
    fn agreement_of_objectives() {
        let opt = |v| solved(LpStatus::Optimal, v, 1.0);
        // Relative to max(1, |a|, |b|): 1e-7 apart on 100 agrees, 1e-3 apart does not; tiny values use 1.
        assert_eq!(row(opt(100.0), opt(100.0 + 1e-5)).objectives_agree(), Some(true));
        assert_eq!(row(opt(100.0), opt(100.1)).objectives_agree(), Some(false));
        assert_eq!(row(opt(0.0), opt(5e-7)).objectives_agree(), Some(true));
        let inf = solved(LpStatus::Infeasible, f64::NAN, 1.0);
        assert_eq!(row(inf.clone(), inf.clone()).objectives_agree(), Some(true));
        assert_eq!(row(inf, opt(1.0)).objectives_agree(), Some(false));
        assert_eq!(row(Solve::Skipped { limit: 10 }, opt(1.0)).objectives_agree(), None);
        assert_eq!(row(solved(LpStatus::MaxTime, 3.0, 600.0), opt(1.0)).objectives_agree(), None);
    }

    #[test]
    fn csv_and_markdown_cells() {
        let cfg = SweepConfig {
            base: "b.toml".into(),
            sizes: vec![[12, 12]],
            unpruned_max_variables: 250_000,
            pruned_max_variables: 2_000_000,
            solve_time_limit: 600.0,
            scale_bounds: false,
        };
        let rows = [
            row(solved(LpStatus::Optimal, 51.5, 2.0), solved(LpStatus::Optimal, 51.5, 0.5)),
            row(Solve::Skipped { limit: 250_000 }, solved(LpStatus::MaxTime, 7.0, 601.0)),
        ];
        let text = csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header.len(), 22);
        for line in &lines[1..] {
            assert_eq!(line.split(',').count(), header.len(), "{line}");
        }
        let field = |line: &str, name: &str| {
            let k = header.iter().position(|h| *h == name).unwrap();
            line.split(',').nth(k).unwrap().to_string()
        };
        assert_eq!(field(lines[1], "objective_np"), "51.500000000");
        assert_eq!(field(lines[1], "objectives_agree"), "true");
        assert_eq!(field(lines[2], "status_np"), "skipped");
        assert_eq!(field(lines[2], "lp_seconds_np"), "");
        assert_eq!(field(lines[2], "status_wp"), "max_time");
        let md = markdown(&rows, &cfg);
        // WP / NP variables 1111 / 1578 = 0.70; times 0.5 / 2.0 = 0.25.
        assert!(
            md.contains(
                "| 12 x 12 | 144 | 1,578 | 1,111 | 0.70 | 900 | 2.00 | 0.50 | 0.25 | 51.500000 | 51.500000 | yes |"
            ),
            "{md}"
        );
        assert!(md.contains("| not run (> 250,000 variables) | time limit (600 s) | - |"), "{md}");
        // clarabel may stop at the time limit with a reduced-accuracy answer: the cell says both.
        let late = [row(Solve::Skipped { limit: 9 }, solved(LpStatus::AlmostOptimal, 7.0, 601.0))];
        assert!(markdown(&late, &cfg).contains("| 601.00 (time limit, reduced accuracy) |"));
        assert!(csv(&late).contains(",skipped,almost_optimal,"));
        assert_eq!(grouped(1_076_394), "1,076,394");
        assert_eq!(grouped(999), "999");
    }
}
