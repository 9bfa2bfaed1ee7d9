//! The `lcmdp` binary: exit codes, report keys, and one-line errors that name the file and line or field.

use std::path::Path;
use std::process::Command;

use crate::common::Dir;

/// The fork of `hand.rs` as a DRN file: from 0, `short` reaches goal 1 (label B, spec fails) at risk 1;
/// `long` goes through 2 (C) to goal 3 (D, spec holds) at risk 2 + 3. Length 1 per step.
const FORK_DRN: &str = "\
// the fork: randomising between short and long is optimal
@type: MDP
@parameters

@reward_models
risk length
@nr_states
4
@nr_choices
5
@model
state 0 init A
\taction short [1, 1]
\t\t1 : 1
\taction long [2, 1]
\t\t2 : 1
state 1 goal B
\taction stay [0, 0]
\t\t1 : 1
state 2 C
\taction go [3, 1]
\t\t3 : 1
state 3 goal D
\taction stay [0, 0]
\t\t3 : 1
";

const FORK_TOML: &str = r#"
[model]
drn = "fork.drn"

[spec]
language = "(A+B+C)*D(D+C)*"
min_probability = 0.7

[objective]
minimize = "risk"

[[bound]]
cost = "length"
max = 140.0

[simulation]
trajectories = 2000
seed = 7
"#;

/// Runs `lcmdp run FILE --quiet`; returns (exit code, stderr).
/// The committed JSON Schema of report.json.
fn schema() -> serde_json::Value {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/report.schema.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Reads a report.json and validates it against the committed schema.
pub(crate) fn read_report(file: &Path) -> serde_json::Value {
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    let errors = testkit::schema::validate(&schema(), &report);
    assert!(errors.is_empty(), "{}: does not match docs/report.schema.json: {errors:?}", file.display());
    assert_eq!(report["schema_version"], 1);
    report
}

/// The committed schema is the one generated from the report types: a change of the types must come with a
/// regenerated `docs/report.schema.json` (`cargo run -- schema > docs/report.schema.json`).
#[test]
fn committed_schema_is_the_generated_one() {
    assert_eq!(
        schema(),
        planner::report::schema(),
        "docs/report.schema.json is stale: run `cargo run -- schema > docs/report.schema.json`"
    );
}

fn run(toml: &Path) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lcmdp")).arg("run").arg(toml).arg("--quiet").output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Expects exit 2 and a single `error: ...` line containing every fragment.
fn expect_input_error(name: &str, toml: &str, drn: &str, fragments: &[&str]) {
    let d = Dir::new(name);
    d.write("fork.drn", drn);
    let t = d.write("exp.toml", toml);
    let (code, err) = run(&t);
    assert_eq!(code, 2, "{name}: exit code, stderr: {err}");
    assert_eq!(err.lines().count(), 1, "{name}: one line expected: {err}");
    assert!(err.starts_with("error: "), "{name}: {err}");
    for f in fragments {
        assert!(err.contains(f), "{name}: '{f}' missing from: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn optimal_run_writes_the_report() {
    let d = Dir::new("cli-ok");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", FORK_TOML);
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    // Closed form of the fork (hand.rs): risk 1 + 4 * 0.7 = 3.8, length 1.7, Pr(spec) = 0.7, spec dual 4.
    let num = |p: &str| report.pointer(p).and_then(|v| v.as_f64()).unwrap_or_else(|| panic!("{p} missing"));
    assert_eq!(report.pointer("/lp/status").unwrap(), "optimal");
    assert!((num("/lp/objective") - 3.8).abs() < 1e-6);
    assert!((num("/lp/costs/length") - 1.7).abs() < 1e-6);
    assert!((num("/lp/specs/spec/probability") - 0.7).abs() < 1e-6);
    assert!((num("/evaluation/costs/risk") - 3.8).abs() < 1e-6);
    assert!((num("/evaluation/specs/spec/probability") - 0.7).abs() < 1e-6);
    assert!(num("/lp/duals/bounds/length").abs() < 1e-6, "the length bound is slack");
    assert!((num("/lp/duals/specs/spec").abs() - 4.0).abs() < 1e-4);
    assert_eq!(num("/prune/variables_unpruned"), 3.0 * 3.0); // 3 DFA states x 3 choices of non-goal states
    assert_eq!(num("/prune/variables_pruned"), 3.0);
    assert_eq!(num("/simulation/trajectories"), 2000.0);
    let ci = report.pointer("/simulation/costs/risk/ci95").unwrap().as_array().unwrap();
    assert_eq!(ci.len(), 2);
    for key in ["model", "automata", "product", "prune", "solve", "evaluation", "simulation"] {
        assert!(report.pointer(&format!("/timings/{key}")).is_some(), "timings.{key}");
    }
    let satisfied = report.pointer("/simulation/specs/spec/satisfied").unwrap().as_u64().unwrap() as f64;
    // 2000 draws of a 0.7 coin: 1400 +- 4.5 sd (sd = 20.5).
    assert!((satisfied - 1400.0).abs() < 4.5 * 20.5, "{satisfied}");
}

#[test]
fn infeasible_run_exits_1_with_a_report() {
    let d = Dir::new("cli-infeasible");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", &FORK_TOML.replace("max = 140.0", "max = 1.6"));
    let (code, err) = run(&t);
    assert_eq!(code, 1, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    assert_eq!(report.pointer("/lp/status").unwrap(), "infeasible");
    let diag = report.pointer("/lp/diagnosis/message").unwrap().as_str().unwrap();
    assert!(diag.contains("0.6"), "{diag}");
    // The typed diagnosis: the spec cannot reach 0.7 under the length bound 1.6; the best is 0.6 (pi(long) =
    // 0.6 gives length 1.6).
    assert_eq!(report.pointer("/lp/diagnosis/kind").unwrap(), "infeasible");
    let v = report.pointer("/lp/diagnosis/violations").unwrap().as_array().unwrap();
    assert_eq!(v.len(), 1, "{v:?}");
    assert_eq!((v[0]["constraint"].as_str(), v[0]["name"].as_str()), (Some("spec"), Some("spec")));
    assert!((v[0]["required"].as_f64().unwrap() - 0.7).abs() < 1e-12);
    assert!((v[0]["best"].as_f64().unwrap() - 0.6).abs() < 1e-6, "{v:?}");
}

#[test]
fn bad_toml_names_the_line() {
    expect_input_error(
        "syntax",
        &FORK_TOML.replace("minimize = \"risk\"", "minimize = risk"),
        FORK_DRN,
        &["exp.toml:10:"],
    );
}

#[test]
fn misspelt_key_is_an_error() {
    expect_input_error("unknown", &FORK_TOML.replace("minimize", "minimise"), FORK_DRN, &["exp.toml:10:", "minimise"]);
}

#[test]
fn both_spec_forms_is_an_error() {
    let toml = FORK_TOML.replace("language = ", "regex = \"D*\"\nlanguage = ");
    expect_input_error("both", &toml, FORK_DRN, &["exp.toml", "spec", "only one of"]);
}

#[test]
fn probability_out_of_range() {
    let toml = FORK_TOML.replace("min_probability = 0.7", "min_probability = 1.5");
    expect_input_error("prob", &toml, FORK_DRN, &["spec.min_probability", "1.5"]);
}

#[test]
fn unknown_cost_names_the_field() {
    let toml = FORK_TOML.replace("cost = \"length\"", "cost = \"energy\"");
    expect_input_error("cost", &toml, FORK_DRN, &["bound[0].cost", "energy", "risk, length"]);
}

#[test]
fn missing_model_file() {
    let toml = FORK_TOML.replace("fork.drn", "nowhere.drn");
    expect_input_error("missing", &toml, FORK_DRN, &["nowhere.drn"]);
}

#[test]
fn drn_row_sum_names_the_line() {
    let drn = FORK_DRN.replace("\t\t2 : 1", "\t\t2 : 0.9");
    expect_input_error("rowsum", FORK_TOML, &drn, &["fork.drn", "0.9"]);
}

#[test]
fn spec_letter_not_in_model() {
    let toml = FORK_TOML.replace("(A+B+C)*D(D+C)*", "(A+B+C)*E");
    expect_input_error("letter", &toml, FORK_DRN, &["spec", "'E'"]);
}

#[test]
fn state_without_region_letter() {
    let drn = FORK_DRN.replace("state 2 C", "state 2");
    expect_input_error("noletter", FORK_TOML, &drn, &["fork.drn", "state 2", "no region letter"]);
}

#[test]
fn regex_plus_is_not_union() {
    // In the regex form `A+` is "one or more A": A+(B|CD) accepts both words of the fork, A B (short) and
    // A C D (long), so the spec holds whatever the policy and the cheapest action wins: risk 1. Read as the
    // language form, `+` would be union and the pattern would not even parse the same way.
    let d = Dir::new("cli-regexplus");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", &FORK_TOML.replace("language = \"(A+B+C)*D(D+C)*\"", "regex = \"A+(B|CD)\""));
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    assert!((report.pointer("/lp/objective").unwrap().as_f64().unwrap() - 1.0).abs() < 1e-6);
}

#[test]
fn ltl_spec_gives_the_regex_optimum() {
    // The paper's spec in LTL on the finite word: (A|B|C) until D, and from then on always D or C. Same
    // language as (A+B+C)*D(D+C)*, so the fork's closed form applies: risk 1 + 4 * 0.7 = 3.8.
    let d = Dir::new("cli-ltl");
    d.write("fork.drn", FORK_DRN);
    let toml = FORK_TOML.replace("language = \"(A+B+C)*D(D+C)*\"", "ltl = \"(A | B | C) U (D & G (D | C))\"");
    let t = d.write("exp.toml", &toml);
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    assert!((report.pointer("/lp/objective").unwrap().as_f64().unwrap() - 3.8).abs() < 1e-6);
    assert_eq!(report.pointer("/automata/spec/states").unwrap(), 3);
}

#[test]
fn ltl_errors_name_the_column_and_the_proposition() {
    let toml = FORK_TOML.replace("language = \"(A+B+C)*D(D+C)*\"", "ltl = \"F (D & \"");
    expect_input_error("ltlsyntax", &toml, FORK_DRN, &["exp.toml", "spec", "column"]);
    let toml = FORK_TOML.replace("language = \"(A+B+C)*D(D+C)*\"", "ltl = \"F sample\"");
    expect_input_error("ltlprop", &toml, FORK_DRN, &["exp.toml", "spec", "'sample'", "goal"]);
}

#[test]
fn several_specs_are_reported_by_name() {
    // Fork with the paper's spec >= 0.7 and "the word ends in B" >= 0.2: pi(long) = 0.7 as before, the
    // second spec holds with probability 0.3 (hand.rs derives it).
    let d = Dir::new("cli-multi");
    d.write("fork.drn", FORK_DRN);
    let toml = FORK_TOML.replace(
        "[spec]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7\n",
        "[[spec]]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7\nname = \"paper\"\n\n\
         [[spec]]\nregex = \".*B\"\nmin_probability = 0.2\nname = \"short\"\n",
    );
    assert!(toml.contains("[[spec]]"));
    let t = d.write("exp.toml", &toml);
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    let num = |p: &str| report.pointer(p).and_then(|v| v.as_f64()).unwrap_or_else(|| panic!("{p} missing"));
    assert!((num("/lp/objective") - 3.8).abs() < 1e-6);
    assert!((num("/lp/specs/paper/probability") - 0.7).abs() < 1e-6);
    assert!((num("/lp/specs/short/probability") - 0.3).abs() < 1e-6);
    assert!((num("/evaluation/specs/short/probability") - 0.3).abs() < 1e-6);
    assert!((num("/lp/duals/specs/paper") - 4.0).abs() < 1e-4);
    assert!(num("/lp/duals/specs/short").abs() < 1e-5);
    assert_eq!(num("/product/states_full"), 4.0 * 3.0 * 2.0); // 4 states x 3 x 2 DFA states
    let short = report.pointer("/simulation/specs/short/satisfied").unwrap().as_u64().unwrap() as f64;
    // 2000 draws at 0.3: 600 +- 4.5 sd (sd = 20.5).
    assert!((short - 600.0).abs() < 4.5 * 20.5, "{short}");
}

#[test]
fn duplicate_spec_names_are_an_error() {
    let toml = FORK_TOML.replace(
        "[spec]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7\n",
        "[[spec]]\nregex = \"A.*\"\nmin_probability = 0.1\nname = \"x\"\n[[spec]]\nregex = \"A.*\"\nmin_probability = 0.1\nname = \"x\"\n",
    );
    expect_input_error("dupname", &toml, FORK_DRN, &["spec[1].name", "'x'"]);
}

/// A 3 x 3 terrain with a label raster: flat ground (every move fails with p_min = 0.01), start top right,
/// goal bottom left; codes 1 -> A and 2 -> D make the left column and the bottom row D. A route that reaches
/// D and stays there reads A*D+; only a failed move from D back into A breaks the task, which happens with
/// probability well below 0.1, so Pr >= 0.9 is feasible and the expected length is 4 moves plus retries.
#[test]
fn terrain_with_a_label_raster() {
    let d = Dir::new("cli-raster");
    let header = "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 100\nNODATA_value -9999\n";
    d.write("map.asc", &format!("{header}10 10 10\n10 10 10\n10 10 10\n"));
    d.write("labels.asc", &format!("{header}2 1 1\n2 1 1\n2 2 2\n"));
    let toml = r#"
[terrain]
map = "map.asc"
start = { row = 0, col = 2 }
goal = { row = 2, col = 0 }
label_raster = "labels.asc"
label_codes = { 1 = "A", 2 = "D" }

[spec]
regex = "A*D+"
min_probability = 0.9

[objective]
minimize = "length"

[figures]
enabled = false
"#;
    let t = d.write("exp.toml", toml);
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    assert_eq!(report.pointer("/model/states").unwrap(), 9);
    // Four moves at least (Manhattan distance), and failed moves only add to it.
    let length = report.pointer("/lp/costs/length").unwrap().as_f64().unwrap();
    assert!((4.0 - 1e-9..4.5).contains(&length), "{length}");
    // A code that the table does not know is an input error naming the raster cell.
    d.write("labels.asc", &format!("{header}2 1 1\n2 7 1\n2 2 2\n"));
    let (code, err) = run(&t);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("row 1, column 1") && err.contains("7"), "{err}");
}

/// Runs `lcmdp run FILE --quiet` with extra arguments; returns (exit code, stderr).
fn run_with(toml: &Path, args: &[&str]) -> (i32, String) {
    let out =
        Command::new(env!("CARGO_BIN_EXE_lcmdp")).arg("run").arg(toml).arg("--quiet").args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn decomposition_gives_the_fork_optimum_with_a_certificate() {
    // The fork's closed form (hand.rs): risk 3.8 at Pr(spec) = 0.7, spec dual 4; the decomposition mixes the
    // `short` and `long` policies 0.3 / 0.7 and must land on the same numbers, certified.
    let d = Dir::new("cli-decomposition");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", &format!("{FORK_TOML}\n[solver]\nmethod = \"decomposition\"\n"));
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    let num = |p: &str| report.pointer(p).and_then(|v| v.as_f64()).unwrap_or_else(|| panic!("{p} missing"));
    assert_eq!(report.pointer("/lp/method").unwrap(), "decomposition");
    assert!((num("/lp/objective") - 3.8).abs() < 1e-9);
    assert!((num("/evaluation/costs/risk") - 3.8).abs() < 1e-9);
    assert!((num("/lp/duals/specs/spec") - 4.0).abs() < 1e-6);
    assert!((num("/certificate/lower_bound") - 3.8).abs() < 1e-6);
    assert!(num("/certificate/gap") <= 1e-6);
    assert_eq!(report.pointer("/certificate/certified").unwrap(), true);
    assert!(num("/memory/peak_rss_mb").is_finite() || report.pointer("/memory/peak_rss_mb").unwrap().is_null());
    // `--method lp` on the same file: the LP's answer, certified by the same Lagrangian bound.
    let (code, err) = run_with(&t, &["--method", "lp"]);
    assert_eq!(code, 0, "{err}");
    let report = read_report(&d.0.join("exp/report.json"));
    assert_eq!(report.pointer("/lp/method").unwrap(), "lp");
    assert_eq!(report.pointer("/certificate/certified").unwrap(), true);
}

#[test]
fn bad_command_line_overrides_are_one_line_errors() {
    let d = Dir::new("cli-overrides");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", FORK_TOML);
    let (code, err) = run_with(&t, &["--method", "simplex"]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim(), "error: --method: 'simplex' is not a method; expected lp, decomposition or auto");
    // --size rescales terrain experiments only.
    let (code, err) = run_with(&t, &["--size", "10,10"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.starts_with("error: --size:") && err.contains("[model]"), "{err}");
    let out =
        Command::new(env!("CARGO_BIN_EXE_lcmdp")).args(["run"]).arg(&t).args(["--size", "10x10"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected ROWS,COLS"));
}

#[test]
fn solver_settings_are_checked() {
    expect_input_error(
        "gap",
        &format!("{FORK_TOML}\n[solver]\ngap_tolerance = 0.0\n"),
        FORK_DRN,
        &["exp.toml", "solver.gap_tolerance", "not in (0, 1)"],
    );
    expect_input_error(
        "method",
        &format!("{FORK_TOML}\n[solver]\nmethod = \"simplex\"\n"),
        FORK_DRN,
        &["exp.toml", "method", "simplex"],
    );
    expect_input_error(
        "sweeps",
        &format!("{FORK_TOML}\n[solver]\nmax_sweeps = 0\n"),
        FORK_DRN,
        &["solver.max_sweeps", "expected a number >= 1"],
    );
}

/// Every shipped experiment runs from the committed files alone and writes a report that matches the schema,
/// certified, with the optimum another solver found: the fork's closed form 3.8 (hand.rs), and HiGHS 1.16's
/// optima of the exported LPs for the paper experiment (564.2449319) and the two-task one (565.0144076),
/// docs/results.md ("Another solver on the same LP"); HiGHS's simplex and our solvers agree to ~1e-7 there.
#[test]
fn shipped_experiments_run_from_the_committed_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = Dir::new("cli-shipped");
    for (name, optimum, figures) in
        [("fork", 3.8, false), ("paper", 564.2449319, true), ("two_tasks", 565.0144076, false)]
    {
        let out = d.0.join(name);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_lcmdp"));
        cmd.arg("run").arg(root.join("configs").join(format!("{name}.toml"))).arg("--out").arg(&out).arg("--quiet");
        if !figures {
            cmd.arg("--no-figures");
        }
        let o = cmd.output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let report = read_report(&out.join("report.json"));
        let objective = report.pointer("/lp/objective").unwrap().as_f64().unwrap();
        assert!((objective - optimum).abs() <= 1e-6 * optimum, "{name}: {objective} vs {optimum}");
        assert_eq!(report.pointer("/certificate/certified").unwrap(), true, "{name}");
        if figures {
            for f in ["terrain.png", "risk.png", "regions.png", "trajectories.png"] {
                assert!(out.join(f).metadata().unwrap().len() > 1000, "{name}: {f}");
            }
        }
    }
}

/// The shipped sweep and scaling files run from the committed files, each at one small size: their own
/// settings and base, with `sizes` replaced by `[[12, 12]]` (a scaling run also with every method it lists).
#[test]
fn shipped_sweep_and_scaling_run_at_one_small_size() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = Dir::new("cli-shipped-tables");
    for (command, file, table, outputs) in [
        ("sweep", "pruning.toml", "sweep", &["small.md", "small.csv", "small.png", "small_variables.png"][..]),
        ("scaling", "scaling.toml", "scaling", &["scaling.md", "scaling.csv", "scaling.png"][..]),
    ] {
        let text = std::fs::read_to_string(root.join("configs").join(file)).unwrap();
        let mut value: toml::Table = toml::from_str(&text).unwrap();
        let t = value[table].as_table_mut().unwrap();
        let base = root.join("configs").join(t["base"].as_str().unwrap());
        t.insert("base".into(), toml::Value::String(base.display().to_string()));
        t.insert("sizes".into(), toml::Value::try_from(vec![vec![12, 12]]).unwrap());
        let cfg = d.write("small.toml", &toml::to_string(&value).unwrap());
        let out = d.0.join(command);
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
            .arg(command)
            .arg(&cfg)
            .arg("--quiet")
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{command}: {}", String::from_utf8_lossy(&o.stderr));
        let complete = std::fs::read_to_string(out.join("COMPLETE")).unwrap();
        for f in outputs {
            assert!(complete.lines().any(|l| l == *f), "{command}: {f} not in COMPLETE: {complete}");
            assert!(out.join(f).metadata().unwrap().len() > 100, "{command}: {f}");
        }
        let md = std::fs::read_to_string(out.join(outputs[0])).unwrap();
        assert!(md.contains("12 x 12"), "{command}: {md}");
    }
}

/// The policy leaves the planner and comes back: `lcmdp run` writes policy.json and policy.csv, and
/// `lcmdp replay` on them (no solve) reproduces the report's exact evaluation to 1e-9; its own step-by-step
/// simulation of the controller lands within 4.5 standard errors of the exact probabilities. On the fork, the
/// paper experiment and the two-spec experiment.
#[test]
fn the_policy_file_replays_to_the_reported_evaluation() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = Dir::new("cli-replay");
    for name in ["fork", "paper", "two_tasks"] {
        let exp = root.join("configs").join(format!("{name}.toml"));
        let out = d.0.join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
            .arg("run")
            .arg(&exp)
            .args(["--no-figures", "--quiet", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(out.join("policy.csv")).unwrap();
        assert!(csv.starts_with("state,memory,action,choice,probability,fallback\n"), "{name}");
        let replay = out.join("replay.json");
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
            .arg("replay")
            .arg(&exp)
            .arg(out.join("policy.json"))
            .args(["--trajectories", "2000", "--quiet", "--out"])
            .arg(&replay)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let report = read_report(&out.join("report.json"));
        let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&replay).unwrap()).unwrap();
        let (ours, theirs) = (&report["evaluation"], &r["evaluation"]);
        for (k, v) in ours["costs"].as_object().unwrap() {
            let (a, b) = (v.as_f64().unwrap(), theirs["costs"][k].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{name}: cost {k}: report {a}, replay {b}");
        }
        for (k, v) in ours["specs"].as_object().unwrap() {
            let (a, b) = (v["probability"].as_f64().unwrap(), theirs["specs"][k]["probability"].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9, "{name}: spec {k}: report {a}, replay {b}");
            let sim = r["simulation"]["specs"][k]["probability"].as_f64().unwrap();
            let se = (a * (1.0 - a) / 2000.0).sqrt();
            assert!((sim - a).abs() <= 4.5 * se + 1e-12, "{name}: spec {k}: simulated {sim}, exact {a}");
        }
        assert_eq!(r["simulation"]["off_policy"], 0, "{name}");
        // The decomposition's answer is also a mixture of deterministic plans (plans.json): evaluated one by
        // one and weighted they give the randomized policy's numbers, in the report and on replay.
        if name == "fork" {
            assert!(report["mixture"].is_null() && !out.join("plans.json").exists(), "the LP method has no mixture");
            continue;
        }
        assert!(report["mixture"]["max_difference"].as_f64().unwrap() <= 1e-9, "{name}: {}", report["mixture"]);
        let replay = out.join("replay_plans.json");
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
            .arg("replay")
            .arg(&exp)
            .arg(out.join("plans.json"))
            .args(["--trajectories", "2000", "--quiet", "--out"])
            .arg(&replay)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&replay).unwrap()).unwrap();
        for (k, v) in ours["specs"].as_object().unwrap() {
            let (a, b) =
                (v["probability"].as_f64().unwrap(), r["evaluation"]["specs"][k]["probability"].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9, "{name}: plans: spec {k}: report {a}, replay {b}");
            let sim = r["simulation"]["specs"][k]["probability"].as_f64().unwrap();
            let se = (a * (1.0 - a) / 2000.0).sqrt();
            assert!((sim - a).abs() <= 4.5 * se + 1e-12, "{name}: plans: spec {k}: simulated {sim}, exact {a}");
        }
        for (k, v) in ours["costs"].as_object().unwrap() {
            let (a, b) = (v.as_f64().unwrap(), r["evaluation"]["costs"][k].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{name}: plans: cost {k}: report {a}, replay {b}");
        }
    }
}

/// Bad policy files are one-line errors with exit 2: another model, a truncated file, another version, a file
/// of another format.
#[test]
fn bad_policy_files_are_one_line_errors() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = Dir::new("cli-badpolicy");
    let fork = root.join("configs/fork.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
        .arg("run")
        .arg(&fork)
        .args(["--quiet", "--out"])
        .arg(d.0.join("fork"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    let good = std::fs::read_to_string(d.0.join("fork/policy.json")).unwrap();
    let replay = |exp: &Path, policy: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp")).arg("replay").arg(exp).arg(policy).output().unwrap();
        (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let cases: [(&str, String, &Path, &[&str]); 4] = [
        ("truncated", good[..good.len() / 2].to_string(), &fork, &["truncated.json:1:", "EOF"]),
        (
            "version",
            good.replace("\"version\":2", "\"version\":4"),
            &fork,
            &["version 4 is not supported", "versions 1 to 3"],
        ),
        ("format", good.replace("lcmdp-policy", "prism-strategy"), &fork, &["format.json", "not a policy file"]),
        (
            "model",
            good.clone(),
            &root.join("configs/paper.toml"),
            &["model.json", "model: the policy is for a model of", "this one has 2550"],
        ),
    ];
    for (name, text, exp, words) in cases {
        let file = d.write(&format!("{name}.json"), &text);
        let (code, err) = replay(exp, &file);
        assert_eq!(code, 2, "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(err.starts_with("error: "), "{name}: {err}");
        for w in words {
            assert!(err.contains(w), "{name}: '{w}' not in {err}");
        }
    }
}

/// Sizes that would not fit in memory and unusable output folders are one-line errors (exit 2) before any
/// work; an experiment file without the `.toml` extension gets `<name>_out` as its default folder, not itself.
#[test]
fn limits_and_output_folders_are_checked_first() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = Dir::new("cli-limits");
    d.write("fork.drn", FORK_DRN);
    let paper = root.join("configs/paper.toml");
    let (code, err) = run_with(&paper, &["--size", "100000,100000", "--out", &d.0.join("big").display().to_string()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--size") && err.contains("limit of 25000000 cells"), "{err}");
    let t = d.write("many.toml", &FORK_TOML.replace("trajectories = 2000", "trajectories = 1000000000000"));
    let (code, err) = run(&t);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("simulation.trajectories") && err.contains("limit"), "{err}");
    // --out names an existing file: refused before solving, the file untouched.
    let t = d.write("exp.toml", FORK_TOML);
    let file = d.write("taken", "keep me");
    let (code, err) = run_with(&t, &["--out", &file.display().to_string()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--out") && err.contains("it is a file"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
    // No extension: the results go to `noext_out/`.
    let t = d.write("noext", FORK_TOML);
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(&t).unwrap(), FORK_TOML, "the experiment file is left alone");
    read_report(&d.0.join("noext_out/report.json"));
}

/// Outputs are all-or-nothing: a finished run lists its files in `COMPLETE`, written last; no staging folder
/// or lock is left behind; a folder locked by a live process (here pid 1) is refused before any work, and a
/// lock left by a process that no longer exists is taken over.
#[test]
fn outputs_are_published_together_and_locked() {
    let d = Dir::new("cli-publish");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", FORK_TOML);
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    let out = d.0.join("exp");
    let listed = std::fs::read_to_string(out.join("COMPLETE")).unwrap();
    let listed: Vec<&str> = listed.lines().collect();
    assert_eq!(listed, ["policy.csv", "policy.json", "report.json"], "the LP method writes no plans.json");
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["COMPLETE", "policy.csv", "policy.json", "report.json"]);
    // A live lock holder.
    std::fs::write(out.join(".lcmdp.lock"), "1").unwrap();
    let (code, err) = run(&t);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another lcmdp run (process 1)"), "{err}");
    assert!(out.join("COMPLETE").exists(), "a refused run leaves the previous results alone");
    // A stale lock (no such process).
    std::fs::write(out.join(".lcmdp.lock"), "4000000000").unwrap();
    let (code, err) = run(&t);
    assert_eq!(code, 0, "{err}");
    assert!(!out.join(".lcmdp.lock").exists() && out.join("COMPLETE").exists());
}

/// `lcmdp ARGS` in `dir` with stdout on `/dev/full` (`full`) or closed: (exit code, stderr).
fn with_bad_stdout(dir: &Path, args: &[&str], full: bool) -> (i32, String) {
    let mut cmd = Command::new("sh");
    let redirect = if full { ">/dev/full" } else { ">&-" };
    cmd.arg("-c").arg(format!("exec \"$0\" \"$@\" {redirect}")).arg(env!("CARGO_BIN_EXE_lcmdp")).args(args);
    let o = cmd.current_dir(dir).output().unwrap();
    (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A full or closed stdout is exit 4, a line naming stdout, after the command's files are written: `run`,
/// `replay` (with `--out`), `schema`, `tradeoff`, `sweep`. With `--quiet` nothing is printed and nothing fails.
#[test]
fn a_full_or_closed_stdout_exits_4_after_the_files() {
    let d = Dir::new("cli-stdout");
    d.write("fork.drn", FORK_DRN);
    d.write("exp.toml", FORK_TOML);
    d.write("map.asc", &crate::bad_inputs::map_asc());
    d.write("terrain.toml", crate::bad_inputs::TERRAIN_TOML);
    d.write("sweep.toml", "[sweep]\nbase = \"terrain.toml\"\nsizes = [[6, 6]]\n");
    for full in [true, false] {
        let tag = if full { "full" } else { "closed" };
        let cases: [(&[&str], &str); 5] = [
            (&["run", "exp.toml", "--out", "run"], "run/COMPLETE"),
            (
                &["replay", "exp.toml", "quiet/policy.json", "--trajectories", "10", "--out", "replay.json"],
                "replay.json",
            ),
            (&["schema"], ""),
            (
                &["tradeoff", "exp.toml", "--vary", "bound.length", "--from", "1", "--to", "2", "--out", "tradeoff"],
                "tradeoff/COMPLETE",
            ),
            (&["sweep", "sweep.toml", "--out", "sweep"], "sweep/COMPLETE"),
        ];
        // The policy to replay, written quietly.
        let (code, err) = with_bad_stdout(&d.0, &["run", "exp.toml", "--quiet", "--out", "quiet"], full);
        assert_eq!(code, 0, "{tag}: --quiet prints nothing: {err}");
        for (args, file) in cases {
            let _ = std::fs::remove_file(d.0.join("replay.json"));
            let (code, err) = with_bad_stdout(&d.0, args, full);
            assert_eq!(code, 4, "{tag}: {args:?}: {err}");
            // The last line (sweep reports its sizes on stderr first), the only error.
            let last = err.lines().last().unwrap_or("");
            assert!(last.starts_with("error: stdout: cannot write: "), "{tag}: {args:?}: {err}");
            assert_eq!(err.matches("error:").count(), 1, "{tag}: {args:?}: {err}");
            assert!(file.is_empty() || d.0.join(file).exists(), "{tag}: {args:?}: {file} is not written");
        }
    }
}

/// Names of the entries of `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

/// A run into a folder that holds an earlier run's files leaves only its own: the files its `COMPLETE` listed
/// and files with the names `lcmdp` writes go; other files, the run's inputs, and what an earlier list names
/// outside the folder stay. The lists of runs that did not finish are kept until a run commits.
#[test]
fn a_run_leaves_only_its_own_files() {
    let d = Dir::new("cli-stale");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", FORK_TOML);
    let inf = d.write("inf.toml", &FORK_TOML.replace("max = 140.0", "max = 1.6"));
    let out = d.0.join("out");
    let o = out.display().to_string();
    let (code, err) = run_with(&t, &["--export-lp", "--export-model", "--out", &o]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(entries(&out), ["COMPLETE", "lp.mps", "model.drn", "policy.csv", "policy.json", "report.json"]);
    // An infeasible run writes its report only: the earlier policy and exports go.
    let (code, err) = run_with(&inf, &["--out", &o]);
    assert_eq!(code, 1, "{err}");
    assert_eq!(entries(&out), ["COMPLETE", "report.json"]);
    assert_eq!(std::fs::read_to_string(out.join("COMPLETE")).unwrap(), "report.json\n");
    // A folder without COMPLETE (an older lcmdp, or a killed run): the known names go, other files stay.
    std::fs::remove_file(out.join("COMPLETE")).unwrap();
    for f in ["policy.json", "plans.json", "lp.mps", "policy-3.json", "notes.txt", "model.drn"] {
        std::fs::write(out.join(f), "x").unwrap();
    }
    let (code, err) = run_with(&inf, &["--out", &o]);
    assert_eq!(code, 1, "{err}");
    assert_eq!(entries(&out), ["COMPLETE", "model.drn", "notes.txt", "report.json"]);
    // A failed run (bad input after the folder is locked is not possible; a killed one is) keeps the earlier
    // list: simulated by a list left in `.lcmdp.previous`.
    std::fs::write(out.join("extra.dat"), "x").unwrap();
    std::fs::write(out.join(".lcmdp.previous"), "extra.dat\n../exp.toml\n").unwrap();
    let (code, err) = run_with(&t, &["--out", &o]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(entries(&out), ["COMPLETE", "model.drn", "notes.txt", "policy.csv", "policy.json", "report.json"]);
    assert_eq!(std::fs::read_to_string(&t).unwrap(), FORK_TOML, "a name with a path is not removed");
    // Into the experiment's own folder, with a list naming the inputs: the inputs stay.
    std::fs::write(d.0.join("COMPLETE"), "exp.toml\nfork.drn\ninf.toml\n").unwrap();
    let (code, err) = run_with(&t, &["--out", &d.0.display().to_string()]);
    assert_eq!(code, 0, "{err}");
    for f in ["exp.toml", "fork.drn"] {
        assert!(d.0.join(f).exists(), "the input {f} was removed");
    }
    assert!(!d.0.join("inf.toml").exists(), "an earlier run's listed file (not an input of this run) goes");
}

/// `lcmdp scaling` lists its runs' folders in COMPLETE; a later scaling into the same folder removes the runs
/// of sizes it does not run, and never reads a report that a failed run left.
#[test]
fn a_scaling_run_leaves_only_its_own_runs() {
    let d = Dir::new("cli-stale-scaling");
    d.write("map.asc", &crate::bad_inputs::map_asc());
    d.write("terrain.toml", crate::bad_inputs::TERRAIN_TOML);
    let scaling = |sizes: &str| {
        d.write("s.toml", &format!("[scaling]\nbase = \"terrain.toml\"\nsizes = {sizes}\nmethods = [\"lp\"]\n"));
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
            .args(["scaling", "s.toml", "--quiet", "--out", "out"])
            .current_dir(&d.0)
            .output()
            .unwrap();
        (o.status.code().unwrap_or(-1), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (code, err) = scaling("[[6, 6], [7, 7]]");
    assert_eq!(code, 0, "{err}");
    let complete = std::fs::read_to_string(d.0.join("out/COMPLETE")).unwrap();
    assert!(complete.lines().any(|l| l == "6x6_lp") && complete.lines().any(|l| l == "7x7_lp"), "{complete}");
    let (code, err) = scaling("[[7, 7]]");
    assert_eq!(code, 0, "{err}");
    assert!(!d.0.join("out/6x6_lp").exists() && d.0.join("out/7x7_lp/report.json").exists());
}

/// `replay --out` never replaces an input, under any name: a symbolic link or a hard link to the policy, the
/// experiment or the model is refused before anything is written, and the files are unchanged.
#[cfg(unix)]
#[test]
fn replay_out_is_never_an_input() {
    let d = Dir::new("cli-replay-out");
    d.write("fork.drn", FORK_DRN);
    let t = d.write("exp.toml", FORK_TOML);
    let (code, err) = run_with(&t, &["--out", &d.0.join("out").display().to_string()]);
    assert_eq!(code, 0, "{err}");
    let policy = d.0.join("out/policy.json");
    let before = std::fs::read(&policy).unwrap();
    std::os::unix::fs::symlink(&policy, d.0.join("sym.json")).unwrap();
    std::fs::hard_link(&policy, d.0.join("hard.json")).unwrap();
    std::fs::hard_link(d.0.join("fork.drn"), d.0.join("model-link")).unwrap();
    std::os::unix::fs::symlink(&t, d.0.join("exp-link")).unwrap();
    for out in ["sym.json", "hard.json", "model-link", "exp-link", "out/../out/policy.json"] {
        let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
            .args(["replay", "exp.toml", "out/policy.json", "--quiet", "--out", out])
            .current_dir(&d.0)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{out}: {err}");
        assert!(err.contains("--out: the same file as"), "{out}: {err}");
    }
    assert_eq!(std::fs::read(&policy).unwrap(), before);
    assert_eq!(std::fs::read_to_string(&t).unwrap(), FORK_TOML);
    assert_eq!(std::fs::read_to_string(d.0.join("fork.drn")).unwrap(), FORK_DRN);
}
