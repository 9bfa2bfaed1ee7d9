//! Trade-off curves: the exact curve against brute-force solves on a fine grid of random models, and the
//! `lcmdp tradeoff` / `--emit-jobs` / `lcmdp collect` commands end to end on the detour (configs/detour.toml,
//! whose curves are derived by hand in `planner::tradeoff`'s tests and in the file's header).

use std::path::{Path, PathBuf};
use std::process::Command;

use planner::tradeoff::{self, Parameter};
use planner::{Experiment, PruneMode, Silent, SpecForm};

use crate::common::{Dir, PAPER, experiment};
use crate::properties::random_model;

/// The exact curve of `key` on `[from, to]` against full, independent `planner::plan` runs at 41 points:
/// every optimal grid value lies on the curve within the tolerance, every infeasible grid point is outside
/// its feasible part (a point closer than 1e-6 to the boundary may be either). Returns the breakpoints.
fn against_grid(exp: &Experiment, key: &str, from: f64, to: f64, what: &str) -> usize {
    let p = Parameter::parse(key).unwrap();
    let c = tradeoff::curve(exp, &p, from, to, &Silent, &mut |_| {}).unwrap();
    assert!(c.warnings.is_empty(), "{what}: {:?}", c.warnings);
    let slot = exp.slot(&p).unwrap();
    for k in 0..=40 {
        let x = from + (to - from) * k as f64 / 40.0;
        let mut e = exp.clone();
        e.set_value(slot, x);
        let plan = planner::plan(&e).unwrap();
        let near_boundary = c.boundary.as_ref().is_some_and(|b| (b.at - x).abs() <= 1e-6);
        match (plan.is_optimal(), c.value_at(x)) {
            (true, Some(v)) => {
                let tol = 1e-6 * v.abs().max(1.0);
                assert!(
                    (plan.solution.objective - v).abs() <= tol,
                    "{what}: at {x} solved {} curve {v}\n{c:#?}",
                    plan.solution.objective
                );
            }
            (false, None) => assert!(plan.solution.status.is_infeasible(), "{what}: at {x}: {}", plan.solution.status),
            _ if near_boundary => {}
            (solved, curve) => {
                panic!("{what}: at {x}: solved {solved} ({}), curve {curve:?}\n{c:#?}", plan.solution.status)
            }
        }
    }
    c.breakpoints.len()
}

/// On random models (a length budget and a task probability of the paper's spec), every one of 41 brute-force
/// grid values lies on the exact curve; over the seeds, the curves have breakpoints to find.
#[test]
fn curves_match_brute_force_on_random_models() {
    let (mut with_kinks, mut tried) = (0, 0);
    for seed in 0..40u64 {
        let m = random_model(seed);
        let (risk, length) = (m.cost_id("risk").unwrap(), m.cost_id("length").unwrap());
        let lang = SpecForm::Language(PAPER.into());
        // The risk-optimal plan's expected length without a budget, and the largest task probability.
        let free = experiment(&m, &[("task", lang.clone(), 0.0)], risk, &[(length, 1e6)], PruneMode::Exact);
        // (A model whose free optimum the exact evaluation rejects is skipped: that is not this test's subject.)
        let Ok(plan) = planner::plan(&free) else { continue };
        if !plan.is_optimal() {
            continue;
        }
        let slack_length = plan.solution.costs[length.as_usize()];
        if slack_length.is_nan() || slack_length <= 1.5 {
            continue;
        }
        tried += 1;
        let mut exp = experiment(&m, &[("task", lang, 0.2)], risk, &[(length, slack_length)], PruneMode::Exact);
        let what = format!("seed {seed}\n{}", lcmdp::drn::to_drn_string(&m));
        let a = against_grid(&exp, "bound.length", 0.5, 1.3 * slack_length, &format!("length, {what}"));
        exp.bounds[0].max = 0.8 * slack_length;
        let b = against_grid(&exp, "spec.task.min_probability", 0.0, 1.0, &format!("task, {what}"));
        if a + b > 0 {
            with_kinks += 1;
        }
        if tried == 6 {
            break;
        }
    }
    assert!(tried >= 4 && with_kinks >= 2, "{tried} models tried, {with_kinks} with breakpoints");
}

fn detour() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/detour.toml")
}

fn lcmdp(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lcmdp")).args(args).output().unwrap();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code().unwrap_or(-1), text(&out.stdout), text(&out.stderr))
}

/// Runs every line of `jobs/jobs.txt` in `jobs` sequentially (as GNU parallel or a Slurm array would), each
/// ending optimal (0) or infeasible (1), then `lcmdp collect jobs` (exit 0); returns collected/tradeoff.csv.
fn run_and_collect(jobs: &Path) -> String {
    for line in std::fs::read_to_string(jobs.join("jobs.txt")).unwrap().lines() {
        let status = Command::new("sh")
            .arg("-c")
            .arg(line)
            .current_dir(jobs)
            .env("LCMDP", env!("CARGO_BIN_EXE_lcmdp"))
            .status()
            .unwrap();
        assert!(matches!(status.code(), Some(0 | 1)), "{line}: {status}");
    }
    let (code, stdout, err) = lcmdp(&["collect", jobs.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}{err}");
    std::fs::read_to_string(jobs.join("collected/tradeoff.csv")).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(1.0)
}

/// `lcmdp tradeoff` on the detour finds the hand-derived curves (see configs/detour.toml): against the task
/// probability at length budget 1.9 one breakpoint at 0.3 (risk 1.15, slopes 0.5 and 5.75) and the boundary
/// 0.9; against the length budget one breakpoint at 3.1 (risk 1.35, slopes -1.75 and 0) and the boundary 1.7.
#[test]
fn tradeoff_command_finds_the_hand_derived_breakpoints() {
    let d = Dir::new("tradeoff-cmd");
    let exp = detour();
    let out = d.0.join("p");
    let args = ["tradeoff", exp.to_str().unwrap(), "--vary", "spec.task.min_probability", "--from", "0", "--to", "1"];
    let (code, stdout, err) = lcmdp(&[&args[..], &["--out", out.to_str().unwrap(), "--policies"]].concat());
    assert_eq!(code, 0, "{stdout}{err}");
    for f in ["tradeoff.csv", "tradeoff.json", "tradeoff.png", "tradeoff.svg", "COMPLETE", "policy-0.json"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tradeoff.json")).unwrap()).unwrap();
    let c = &json["curve"];
    assert_eq!(c["breakpoints"].as_array().unwrap().len(), 1, "{c:#}");
    let bp = &c["breakpoints"][0];
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    assert!(close(num(&bp["x"]), 0.3) && close(num(&bp["value"]), 1.15), "{bp}");
    assert!(close(num(&bp["left_slope"]), 0.5) && close(num(&bp["right_slope"]), 5.75), "{bp}");
    assert!(close(num(&c["boundary"]["at"]), 0.9), "{c:#}");
    assert!(close(num(&c["base_value"]), 3.45), "{c:#}");
    let csv = std::fs::read_to_string(out.join("tradeoff.csv")).unwrap();
    assert!(
        csv.starts_with("spec.task.min_probability,kind,status,value,left_slope,right_slope,gap,certified\n"),
        "{csv}"
    );
    assert!(csv.lines().any(|l| l.contains(",breakpoint,optimal,")), "{csv}");

    // The file's [tradeoff] table: the length budget over [1, 5], no flags; then the same cold.
    for cold in [false, true] {
        let out = d.0.join(format!("b{cold}"));
        let mut args = vec!["tradeoff", exp.to_str().unwrap(), "--out", out.to_str().unwrap()];
        if cold {
            args.push("--cold");
        }
        let (code, stdout, err) = lcmdp(&args);
        assert_eq!(code, 0, "{stdout}{err}");
        assert!(stdout.contains("over bound.length in [1, 5]"), "{stdout}");
        assert!(stdout.contains(if cold { "(cold)" } else { "(warm started)" }), "{stdout}");
        assert!(stdout.contains("breakpoint 3.1: risk 1.35, slope -1.75 left, 0 right"), "{stdout}");
        assert!(stdout.contains("feasibility boundary: bound.length = 1.7 (min_cost)"), "{stdout}");
    }

    // Two parameters: a row per probability, each an exact curve of the budget.
    let out = d.0.join("s");
    let (code, stdout, err) = lcmdp(&[
        "tradeoff",
        exp.to_str().unwrap(),
        "--vary",
        "bound.length",
        "--from",
        "1",
        "--to",
        "5",
        "--vary2",
        "spec.task.min_probability",
        "--from2",
        "0",
        "--to2",
        "1",
        "--steps2",
        "5",
        "--steps",
        "9",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    let csv = std::fs::read_to_string(out.join("tradeoff.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains(",grid,")).count(), 45, "{csv}");
    // At p = 0.75, b = 2: 0.25 short, and l + f = 0.75 with length 1.75 + 2f = 2, so f = 0.125: risk 4 - 3.5f.
    let at = csv.lines().find(|l| l.starts_with("0.75,2,grid,")).unwrap();
    assert!(close(at.split(',').nth(4).unwrap().parse().unwrap(), 3.5625), "{at}");
    assert!(out.join("tradeoff.png").exists());
}

/// Bad input exits 2 with one line naming the flag and what exists.
#[test]
fn tradeoff_bad_input() {
    let exp = detour();
    let e = exp.to_str().unwrap();
    for (args, fragment) in [
        (
            vec!["--vary", "bound.foo", "--from", "1", "--to", "2"],
            "--vary bound.foo: no bound on cost 'foo' (bounded: length)",
        ),
        (vec!["--vary", "spec.nope", "--from", "0", "--to", "1"], "no spec named 'nope' (specs: task)"),
        (
            vec!["--vary", "length", "--from", "0", "--to", "1"],
            "expected bound.<cost>, spec.<name>.min_probability, chance",
        ),
        (vec!["--vary", "spec.task", "--from", "0.5", "--to", "1.5"], "expected values in [0, 1]"),
        (vec!["--vary", "bound.length", "--from", "3", "--to", "2"], "--from 3 --to 2: expected finite numbers"),
        // The table's interval belongs to the table's parameter.
        (vec!["--vary", "spec.task"], "--from: expected a number with --vary spec.task"),
    ] {
        let (code, _, err) = lcmdp(&[&["tradeoff", e][..], &args].concat());
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("error: ") && err.contains(fragment), "{args:?}: {err}");
    }
}

/// A `[tradeoff]` table with a bad field is refused when the file is read, naming the field; without a table
/// `lcmdp tradeoff` asks for `--vary`.
#[test]
fn tradeoff_table_bad_input() {
    let d = Dir::new("tradeoff-table");
    let base = std::fs::read_to_string(detour()).unwrap();
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/models/detour.drn");
    let base = base.replace("models/detour.drn", models.to_str().unwrap());
    let (head, _) = base.split_once("[tradeoff]").unwrap();
    for (table, fragment) in [
        ("vary = \"bound.foo\"\nfrom = 1.0\nto = 2.0", "tradeoff.vary: no bound on cost 'foo' (bounded: length)"),
        ("vary = \"spec.task\"\nfrom = 0.0\nto = 2.0", "tradeoff.from: [0, 2]: expected finite numbers"),
        ("vary = \"bound.length\"\nfrom = 1.0\nto = 2.0\nvary2 = \"spec.task\"", "give vary2, from2 and to2"),
        ("vary = \"bound.length\"\nfrom = 1.0\nto = 2.0\nstep = 3", "unknown field `step`"),
        ("vary = \"bound.length\"\nfrom = 1.0\nto = 2.0\nsteps = 1", "tradeoff.steps: 1: expected at least 2"),
    ] {
        let file = d.0.join("t.toml");
        std::fs::write(&file, format!("{head}[tradeoff]\n{table}\n")).unwrap();
        let (code, _, err) = lcmdp(&["tradeoff", file.to_str().unwrap(), "--out", d.0.join("o").to_str().unwrap()]);
        assert_eq!(code, 2, "{table}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(fragment), "{table}: {err}");
    }
    let file = d.0.join("none.toml");
    std::fs::write(&file, head).unwrap();
    let (code, _, err) = lcmdp(&["tradeoff", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--vary: not given, and") && err.contains("has no [tradeoff] table"), "{err}");
}

/// `--emit-jobs` writes one experiment per point and a job list; running the list sequentially (as GNU
/// parallel or a Slurm array would, one `lcmdp run` per line) and `lcmdp collect` give the exact curve's values.
#[test]
fn emit_jobs_run_and_collect_round_trip() {
    let d = Dir::new("tradeoff-jobs");
    let exp = detour();
    let jobs = d.0.join("jobs");
    let (code, stdout, err) = lcmdp(&[
        "tradeoff",
        exp.to_str().unwrap(),
        "--vary",
        "spec.task.min_probability",
        "--from",
        "0",
        "--to",
        "1",
        "--steps",
        "6",
        "--emit-jobs",
        jobs.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("6 jobs in"), "{stdout}");
    let list = std::fs::read_to_string(jobs.join("jobs.txt")).unwrap();
    assert_eq!(list.lines().count(), 6);
    assert!(std::fs::read_to_string(jobs.join("slurm.sh")).unwrap().contains("#SBATCH --array=0-5"));
    // Before any run, collect reports the missing points.
    let (code, _, err) = lcmdp(&["collect", jobs.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("6 of 6 points have no finished report"), "{err}");
    // 0 optimal, 1 infeasible (p = 1 is above the boundary 0.9).
    let csv = run_and_collect(&jobs);
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 6, "{csv}");
    // The hand-derived curve at p = 0, 0.2, ..., 1 (length budget 1.9): 1 + 0.5p up to 0.3, 5.75p - 0.575
    // up to 0.9, infeasible above.
    let expect = |p: f64| {
        if p <= 0.3 {
            Some(1.0 + 0.5 * p)
        } else if p <= 0.9 {
            Some(5.75 * p - 0.575)
        } else {
            None
        }
    };
    for r in &rows {
        let p: f64 = r[0].parse().unwrap();
        match expect(p) {
            Some(v) => assert!(r[2] == "optimal" && close(r[3].parse().unwrap(), v), "{r:?}"),
            None => assert_eq!(r[2], "infeasible", "{r:?}"),
        }
    }
    assert!(jobs.join("collected/tradeoff.png").exists());
}

/// The curve of tradeoff.json as JSON.
fn curve_json(out: &Path) -> serde_json::Value {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tradeoff.json")).unwrap()).unwrap();
    json["curve"].clone()
}

/// Huge and whole-float ranges of the detour's length budget give the true curve (one breakpoint at 3.1, the
/// boundary 1.7, flat at 1.35 to the end), quickly, with the figure drawn. Before, `--to 1e9` gave breakpoints
/// at 2.63 and 3.56 and `--to 1.7e308` one at 1.6e299, all certified, and `--from -1.7e308 --to 1.7e308` hung
/// in the plot.
#[test]
fn huge_budget_ranges_give_the_true_curve() {
    let d = Dir::new("tradeoff-huge");
    let exp = detour();
    for (k, (from, to)) in [("1", "1e9"), ("1", "1.7e308"), ("-1.7e308", "1.7e308"), ("0", "1e300")].iter().enumerate()
    {
        let out = d.0.join(format!("r{k}"));
        let t = std::time::Instant::now();
        let (code, stdout, err) = lcmdp(&[
            "tradeoff",
            exp.to_str().unwrap(),
            "--vary",
            "bound.length",
            "--from",
            from,
            "--to",
            to,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "[{from}, {to}]: {stdout}{err}");
        assert!(t.elapsed().as_secs() < 30, "[{from}, {to}]: {:?}", t.elapsed());
        let c = curve_json(&out);
        let bps = c["breakpoints"].as_array().unwrap();
        assert_eq!(bps.len(), 1, "[{from}, {to}]: {c:#}");
        let num = |v: &serde_json::Value| v.as_f64().unwrap();
        assert!(close(num(&bps[0]["x"]), 3.1) && close(num(&bps[0]["left_slope"]), -1.75), "{c:#}");
        assert!(close(num(&c["slack"]), 3.1) && close(num(&c["boundary"]["at"]), 1.7), "{c:#}");
        let last = c["vertices"].as_array().unwrap().last().unwrap().clone();
        assert!(num(&last[0]) == to.parse::<f64>().unwrap() && close(num(&last[1]), 1.35), "{c:#}");
        assert!(stdout.contains("breakpoint 3.1: risk 1.35, slope -1.75 left, 0 right"), "{stdout}");
        assert!(out.join("tradeoff.png").exists() && out.join("tradeoff.svg").exists());
    }
}

/// Spec and cost names with `.` and `,`: `--vary` finds them, and every table (tradeoff.csv of a curve and of
/// a surface, the collected CSV) quotes the key, so a CSV reader sees the columns as written.
#[test]
fn names_with_dots_and_commas_work_in_every_table() {
    let d = Dir::new("tradeoff-names");
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/models/detour.drn");
    let drn = std::fs::read_to_string(models).unwrap().replace("risk length", "risk len,gth");
    std::fs::write(d.0.join("d.drn"), drn).unwrap();
    let toml = std::fs::read_to_string(detour())
        .unwrap()
        .replace("models/detour.drn", "d.drn")
        .replace("cost = \"length\"", "cost = \"len,gth\"")
        .replace("vary = \"bound.length\"", "vary = \"bound.len,gth\"")
        .replace("name = \"task\"", "name = \"t.a,b\"");
    let exp = d.0.join("d.toml");
    std::fs::write(&exp, toml).unwrap();
    let e = exp.to_str().unwrap();
    let header = |file: &Path| -> Vec<String> {
        let mut r = csv::Reader::from_path(file).unwrap();
        let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        for row in r.records() {
            assert_eq!(row.unwrap().len(), h.len(), "{}", file.display());
        }
        h
    };
    // The file's table, then --vary of the spec.
    let out = d.0.join("b");
    let (code, stdout, err) = lcmdp(&["tradeoff", e, "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert_eq!(header(&out.join("tradeoff.csv"))[0], "bound.len,gth");
    assert!(std::fs::read_to_string(out.join("tradeoff.csv")).unwrap().starts_with("\"bound.len,gth\",kind,"));
    let out = d.0.join("p");
    let (code, stdout, err) =
        lcmdp(&["tradeoff", e, "--vary", "spec.t.a,b", "--from", "0", "--to", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("breakpoint 0.3: risk 1.15"), "{stdout}");
    assert_eq!(header(&out.join("tradeoff.csv"))[0], "spec.t.a,b.min_probability");
    // A surface over both.
    let out = d.0.join("s");
    let (code, stdout, err) = lcmdp(&[
        "tradeoff",
        e,
        "--vary2",
        "spec.t.a,b",
        "--from2",
        "0",
        "--to2",
        "1",
        "--steps2",
        "3",
        "--steps",
        "5",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert_eq!(header(&out.join("tradeoff.csv"))[..2], ["spec.t.a,b.min_probability", "bound.len,gth"]);
    // Emitted, run and collected: the slopes come from the duals of the spec by its name.
    let jobs = d.0.join("jobs");
    let (code, stdout, err) = lcmdp(&[
        "tradeoff",
        e,
        "--vary",
        "spec.t.a,b.min_probability",
        "--from",
        "0",
        "--to",
        "0.8",
        "--steps",
        "3",
        "--emit-jobs",
        jobs.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    for line in std::fs::read_to_string(jobs.join("jobs.txt")).unwrap().lines() {
        let status = Command::new("sh")
            .arg("-c")
            .arg(line)
            .current_dir(&jobs)
            .env("LCMDP", env!("CARGO_BIN_EXE_lcmdp"))
            .status()
            .unwrap();
        assert_eq!(status.code(), Some(0), "{line}");
    }
    let (code, stdout, err) = lcmdp(&["collect", jobs.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{stdout}{err}");
    let file = jobs.join("collected/tradeoff.csv");
    assert_eq!(header(&file)[0], "spec.t.a,b.min_probability");
    let mut r = csv::Reader::from_path(&file).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    // At p = 0.4 (above the breakpoint 0.3) the slope is 5.75.
    assert!(close(rows[1][4].parse().unwrap(), 5.75), "{rows:?}");
}

/// `--policies` writes a policy at every vertex, and a later curve into the same folder leaves no policy file
/// of the earlier one (the folder holds its own run's files only: src/output.rs).
#[test]
fn policies_of_an_earlier_curve_do_not_stay() {
    let d = Dir::new("tradeoff-policies");
    let exp = detour();
    let out = d.0.join("o");
    let run = |from: &str, to: &str| {
        let (code, stdout, err) = lcmdp(&[
            "tradeoff",
            exp.to_str().unwrap(),
            "--vary",
            "bound.length",
            "--from",
            from,
            "--to",
            to,
            "--policies",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(code, 0, "{stdout}{err}");
        let mut files: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| f.starts_with("policy-"))
            .collect();
        files.sort();
        files
    };
    let first = run("1", "5");
    assert!(first.len() >= 4, "{first:?}");
    // Slack everywhere: two vertices, the same policy at both.
    assert_eq!(run("4", "5"), ["policy-0.json", "policy-1.json"]);
}

/// The value of an independent solve of `exp` with `slot` at `x`: `planner::plan` with clarabel's LP (not the
/// decomposition whose master the walk uses); `None` unless optimal.
fn lp_value(exp: &Experiment, slot: planner::Slot, x: f64) -> Option<f64> {
    let mut e = exp.clone();
    e.solver.method = planner::Method::Lp;
    e.set_value(slot, x);
    let plan = planner::plan(&e).unwrap();
    plan.is_optimal().then_some(plan.solution.objective)
}

/// The largest probability of the paper's task on `m` under no binding budget, by clarabel's LP: the diagnosis
/// of the (infeasible) solve at probability 1, or 1 where that solve is optimal; `None` where neither says.
fn max_task_probability(m: &lcmdp::Lcmdp) -> Option<f64> {
    let (risk, length) = (m.cost_id("risk").unwrap(), m.cost_id("length").unwrap());
    let lang = SpecForm::Language(PAPER.into());
    let sure = experiment(m, &[("task", lang, 1.0)], risk, &[(length, 1e6)], PruneMode::Exact);
    let plan = planner::plan(&sure).ok()?;
    if plan.is_optimal() {
        return Some(1.0);
    }
    plan.solution.diagnosis.as_ref()?.max_reach_probability.first().copied().flatten()
}

/// The basis walk's pieces (`lcmdp tradeoff` of a minimising task by the decomposition) against independent LP
/// solves on random models: three interior points of every piece lie on its line, and finite differences over
/// a quarter of each neighbouring piece (just left and just right of a breakpoint) give its two slopes. The
/// LP's own accuracy (about 1e-8 of the value) bounds what a difference over `h` can tell apart: `4e-8 / h`
/// relative, so breakpoints with a neighbour narrower than 4e-3 are checked on their values only. The task's
/// probability is half the largest the model allows (clarabel's, [`max_task_probability`]), so that both
/// curves have a feasible part; models whose task is (nearly) unreachable (below 0.02: 38 of the 60 seeds, most
/// of them at 0) or whose free optimum is short (length 1.5 or less) are skipped. Seeds 0 to 59, measured: 30
/// curves, every one walked (none falls back to the sandwich; at most 1 is allowed), 13 breakpoints' slopes
/// checked (at least 10 asserted), 0.8 s in release.
#[test]
fn walk_pieces_agree_with_independent_lp_solves() {
    let (mut walked, mut slopes_checked) = (0, 0);
    let mut fallbacks: Vec<String> = Vec::new();
    for seed in 0..60u64 {
        let m = random_model(seed);
        let (risk, length) = (m.cost_id("risk").unwrap(), m.cost_id("length").unwrap());
        let lang = SpecForm::Language(PAPER.into());
        let Some(pmax) = max_task_probability(&m).filter(|&p| p >= 0.02) else { continue };
        let task = 0.5 * pmax;
        let free = experiment(&m, &[("task", lang.clone(), task)], risk, &[(length, 1e6)], PruneMode::Exact);
        let Ok(plan) = planner::plan(&free) else { continue };
        let slack_length = plan.solution.costs[length.as_usize()];
        if !plan.is_optimal() || slack_length.is_nan() || slack_length <= 1.5 {
            continue;
        }
        let mut exp = experiment(&m, &[("task", lang, task)], risk, &[(length, slack_length)], PruneMode::Exact);
        exp.solver.method = planner::Method::Decomposition;
        exp.solver.gap_tolerance = 1e-9;
        for (key, from, to) in [("bound.length", 0.5, 1.3 * slack_length), ("spec.task.min_probability", 0.0, 1.0)] {
            // (The probability curve at the free optimum's length: feasible at 0, binding further up.)
            let what = format!("seed {seed}, {key}");
            let p = Parameter::parse(key).unwrap();
            let slot = exp.slot(&p).unwrap();
            let c = tradeoff::curve(&exp, &p, from, to, &Silent, &mut |_| {}).unwrap();
            if c.method != "basis_walk" {
                fallbacks.push(format!("{what}: {} ({:?})", c.method, c.fallback));
                continue;
            }
            walked += 1;
            assert!(c.warnings.is_empty() && c.unsolved.is_empty(), "{what}: {:?} {:?}", c.warnings, c.boundary);
            let near = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0);
            for (i, q) in c.pieces.iter().enumerate() {
                assert!(q.gap.is_some(), "{what}: piece {i} not certified");
                for f in [0.25, 0.5, 0.75] {
                    let x = q.from + f * (q.to - q.from);
                    let line = q.value_from + q.slope * (x - q.from);
                    let v = lp_value(&exp, slot, x).unwrap_or_else(|| panic!("{what}: no LP optimum at {x}"));
                    assert!(near(v, line, 1e-6), "{what}: piece {i} at {x}: LP {v}, line {line}\n{:#?}", c.pieces);
                }
            }
            // Every breakpoint left after the certified merging claims a kink within an interval around it.
            for b in &c.breakpoints {
                let w = b.within.unwrap_or_else(|| panic!("{what}: breakpoint {} without a kink interval", b.x));
                assert!(w[0] <= b.x && b.x <= w[1], "{what}: {b:?}");
            }
            for w in c.pieces.windows(2) {
                let (l, r) = (&w[0], &w[1]);
                let h = 0.25 * (l.to - l.from).min(r.to - r.from);
                if h < 1e-3 {
                    continue;
                }
                let x = l.to;
                let at = lp_value(&exp, slot, x).unwrap();
                let left = (at - lp_value(&exp, slot, x - h).unwrap()) / h;
                let right = (lp_value(&exp, slot, x + h).unwrap() - at) / h;
                let tol = 4e-8 * at.abs().max(1.0) / h;
                assert!(
                    (left - l.slope).abs() <= tol * 10.0,
                    "{what}: at {x}: left difference {left}, slope {}",
                    l.slope
                );
                assert!(
                    (right - r.slope).abs() <= tol * 10.0,
                    "{what}: at {x}: right difference {right}, slope {}",
                    r.slope
                );
                slopes_checked += 1;
            }
        }
    }
    assert!(fallbacks.len() <= 1, "{walked} walked curves; fell back: {fallbacks:#?}");
    assert!(
        walked >= 28 && slopes_checked >= 10,
        "{walked} walked curves, {slopes_checked} breakpoints' slopes checked"
    );
}

/// A chance bound's budget through `--emit-jobs` and `lcmdp collect`: the detour without its length bound,
/// task >= 0.7 and P(length <= budget) >= 0.9 (tests/chance.rs derives it by hand: infeasible below 2, 3.45 on
/// [2, 4), 1.35 from 4). The job files move the budget and keep the chance bound's name, so that collect finds
/// it in every report.
#[test]
fn chance_budget_jobs_round_trip() {
    let d = Dir::new("tradeoff-chance-jobs");
    let drn = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/models/detour.drn");
    let exp = d.write(
        "exp.toml",
        &format!(
            "[model]\ndrn = {:?}\ngoal_label = \"goal\"\n\n[spec]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = \
             0.7\nname = \"task\"\n\n[objective]\nminimize = \"risk\"\n\n[[chance]]\ncost = \"length\"\nbudget = \
             2\nmin_probability = 0.9\n\n[solver]\nmethod = \"lp\"\n\n[simulation]\ntrajectories = 0\n",
            drn.to_str().unwrap()
        ),
    );
    let jobs = d.0.join("jobs");
    let (code, stdout, err) = lcmdp(&[
        "tradeoff",
        exp.to_str().unwrap(),
        "--vary",
        "chance.length<=2.budget",
        "--from",
        "1",
        "--to",
        "4",
        "--steps",
        "4",
        "--emit-jobs",
        jobs.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    let csv = run_and_collect(&jobs);
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4, "{csv}");
    for (r, want) in rows.iter().zip([None, Some(3.45), Some(3.45), Some(1.35)]) {
        match want {
            Some(v) => assert!(r[2] == "optimal" && close(r[3].parse().unwrap(), v), "{r:?}"),
            None => assert_eq!(r[2], "infeasible", "{r:?}"),
        }
    }
}
