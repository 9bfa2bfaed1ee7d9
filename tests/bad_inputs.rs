//! Bad input, table-driven: every case runs the `lcmdp` binary on a bad experiment file, DRN model, .asc map,
//! spec (regex, language, LTL), command line, sweep, scaling or policy file, and checks its exit code and the
//! words its one `error:` line must contain (the file and the field or line, and what was expected). Each run
//! is limited to 8 GB of address space (`ulimit -v 8000000`) and 60 seconds: a crash, a hang or an allocation
//! from an untrusted size fails the case.
//!
//! The table with the messages as printed is committed as `docs/bad_inputs.md`; this test fails when the two
//! differ (regenerate it with `LCMDP_BLESS=1 cargo test --release --test tests bad_inputs`).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

// The families added for the trust issue, each in its own file (all share the helpers below).
mod collect;
mod geojson;
mod geotiff;
mod replay;
mod run;
mod tradeoff;

/// One bad input.
pub(crate) struct Case {
    /// What is fed: experiment, DRN, .asc, regex, language, LTL, command line, sweep, scaling, replay.
    pub(crate) family: &'static str,
    /// A short name (also the case's folder).
    pub(crate) name: &'static str,
    /// Files written into the case's folder before the run (after the fixtures), relative to it.
    pub(crate) files: Vec<(&'static str, Vec<u8>)>,
    /// The command line after `lcmdp`, run in the case's folder.
    pub(crate) args: Vec<String>,
    /// The exit code expected.
    pub(crate) exit: i32,
    /// Words the error line must contain.
    pub(crate) words: &'static [&'static str],
}

pub(crate) const FORK_DRN: &str = include_str!("../configs/models/fork.drn");

pub(crate) const FORK_TOML: &str = r#"[model]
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
trajectories = 200
seed = 1
"#;

/// A 6 x 6 elevation map (metres; cell size 90 m) rising to the east.
pub(crate) fn map_asc() -> String {
    let mut s = String::from("ncols 6\nnrows 6\nxllcorner 0\nyllcorner 0\ncellsize 90\nNODATA_value -9999\n");
    for r in 0..6 {
        let row: Vec<String> = (0..6).map(|c| format!("{}", 100 + 10 * c + r)).collect();
        s += &(row.join(" ") + "\n");
    }
    s
}

pub(crate) const TERRAIN_TOML: &str = r#"[terrain]
map = "map.asc"
size = { rows = 6, cols = 6 }
start = { row = 0, col = 5 }
goal = { row = 5, col = 0 }
default_region = "A"

[[terrain.region]]
letter = "B"
rows = [0, 3]
cols = [0, 3]

[terrain.risk]
p_min = 0.01
gain = 2.0
p_max = 0.9
risk_scale = 50.0

[spec]
language = "(A+B)*"
min_probability = 0.5

[objective]
minimize = "risk"

[[bound]]
cost = "length"
max = 100.0

[simulation]
trajectories = 100
seed = 1
"#;

pub(crate) fn text(s: &str) -> Vec<u8> {
    s.as_bytes().to_vec()
}

/// The fork experiment with `from` replaced by `to` (which must occur).
pub(crate) fn fork(from: &str, to: &str) -> Vec<u8> {
    assert!(FORK_TOML.contains(from), "{from}");
    text(&FORK_TOML.replacen(from, to, 1))
}

/// The terrain experiment with `from` replaced by `to`.
pub(crate) fn terrain(from: &str, to: &str) -> Vec<u8> {
    assert!(TERRAIN_TOML.contains(from), "{from}");
    text(&TERRAIN_TOML.replacen(from, to, 1))
}

/// The fork DRN with `from` replaced by `to`.
pub(crate) fn drn(from: &str, to: &str) -> Vec<u8> {
    assert!(FORK_DRN.contains(from), "{from}");
    text(&FORK_DRN.replacen(from, to, 1))
}

pub(crate) fn args(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// `run exp.toml --quiet --no-figures --out out`.
pub(crate) fn run_exp() -> Vec<String> {
    args(&["run", "exp.toml", "--quiet", "--no-figures", "--out", "out"])
}

pub(crate) fn case(
    family: &'static str,
    name: &'static str,
    files: Vec<(&'static str, Vec<u8>)>,
    args: Vec<String>,
    exit: i32,
    words: &'static [&'static str],
) -> Case {
    Case { family, name, files, args, exit, words }
}

fn cases() -> Vec<Case> {
    let e = |name, toml: Vec<u8>, words| case("experiment", name, vec![("exp.toml", toml)], run_exp(), 2, words);
    let d = |name, model: Vec<u8>, words| case("DRN", name, vec![("fork.drn", model)], run_exp(), 2, words);
    let a = |name, map: Vec<u8>, words| {
        case(".asc", name, vec![("map.asc", map), ("exp.toml", text(TERRAIN_TOML))], run_exp(), 2, words)
    };
    let t = |family, name, toml: Vec<u8>, words| case(family, name, vec![("exp.toml", toml)], run_exp(), 2, words);
    let spec = |family, name, line: &str, words| t(family, name, fork("language = \"(A+B+C)*D(D+C)*\"", line), words);
    let cli = |name, a: &[&str], exit, words| case("command line", name, vec![], args(a), exit, words);
    let header = "ncols 6\nnrows 6\nxllcorner 0\nyllcorner 0\ncellsize 90\nNODATA_value -9999\n";
    let mut big = String::from(FORK_TOML);
    while big.len() <= 1 << 20 {
        big += "# padding to make the experiment file larger than its limit of 1 MiB\n";
    }
    let nested = format!("{}A{}", "(".repeat(300), ")".repeat(300));
    let flat: Vec<String> = (0..300).map(|_| "(A | B | C | D)".to_string()).collect();
    vec![
        // The experiment file.
        e("not_toml", text("[model\ndrn = 1\n"), &["exp.toml:1", "expected"]),
        e("misspelt_key", fork("min_probability", "min_probabilty"), &["exp.toml", "unknown field `min_probabilty`"]),
        e("no_model", text(&FORK_TOML.replace("[model]\ndrn = \"fork.drn\"\n", "")), &["exp.toml", "[model]"]),
        e("model_and_terrain", text(&format!("{FORK_TOML}\n{}", &TERRAIN_TOML[..TERRAIN_TOML.find("[spec]").unwrap()])), &["exp.toml", "[model]", "[terrain]"]),
        e("two_spec_forms", fork("min_probability = 0.7", "regex = \"A*\"\nmin_probability = 0.7"), &["exp.toml", "spec"]),
        e("no_spec_form", fork("language = \"(A+B+C)*D(D+C)*\"\n", ""), &["exp.toml", "spec"]),
        e("probability_above_1", fork("0.7", "1.5"), &["exp.toml", "spec.min_probability", "[0, 1]"]),
        e("probability_nan", fork("0.7", "nan"), &["exp.toml", "spec.min_probability"]),
        e("objective_unknown_cost", fork("minimize = \"risk\"", "minimize = \"rsk\""), &["exp.toml", "objective", "no cost named 'rsk'", "risk, length"]),
        e("bound_unknown_cost", fork("cost = \"length\"", "cost = \"time\""), &["exp.toml", "bound[0].cost", "no cost named 'time'"]),
        e("bound_twice", fork("max = 140.0", "max = 140.0\n\n[[bound]]\ncost = \"length\"\nmax = 100.0"), &["exp.toml", "bound[1].cost", "already bounded by bound[0]"]),
        e("bound_infinite", fork("max = 140.0", "max = inf"), &["exp.toml", "bound[0].max"]),
        // Chance bounds and budgets (issue 25).
        e("chance_unknown_cost", fork("[simulation]", "[[chance]]\ncost = \"time\"\nbudget = 2\nmin_probability = 0.5\n\n[simulation]"), &["exp.toml", "chance[0].cost", "no cost named 'time'"]),
        case("experiment", "chance_non_integer_cost", vec![("exp.toml", fork("[simulation]", "[[chance]]\ncost = \"risk\"\nbudget = 2\nmin_probability = 0.5\n\n[simulation]")), ("fork.drn", text(&FORK_DRN.replace("short [1, 1]", "short [1.5, 1]")))], run_exp(), 2, &["exp.toml", "chance[0].cost", "cost 'risk' is not integer-valued", "1.5 on action 'short' of state 0", "resolution = R"]),
        e("chance_budget_negative", fork("[simulation]", "[[chance]]\ncost = \"length\"\nbudget = -1\nmin_probability = 0.5\n\n[simulation]"), &["exp.toml", "chance[0].budget", ">= 0"]),
        e("chance_budget_too_large", fork("[simulation]", "[[chance]]\ncost = \"length\"\nbudget = 1e12\nmin_probability = 0.5\n\n[simulation]"), &["exp.toml", "chance[0].budget", "more than the limit of 1048576"]),
        e("chance_resolution_tiny", fork("[simulation]", "[[chance]]\ncost = \"length\"\nbudget = 2\nresolution = 1e-9\nmin_probability = 0.5\n\n[simulation]"), &["exp.toml", "chance[0].budget", "units of 0.000000001", "coarser `resolution`"]),
        e("chance_resolution_zero", fork("[simulation]", "[[chance]]\ncost = \"length\"\nbudget = 2\nresolution = 0\nmin_probability = 0.5\n\n[simulation]"), &["exp.toml", "chance[0].resolution", "> 0"]),
        e("chance_probability_above_1", fork("[simulation]", "[[chance]]\ncost = \"length\"\nbudget = 2\nmin_probability = 1.5\n\n[simulation]"), &["exp.toml", "chance[0].min_probability", "[0, 1]"]),
        e("chance_name_of_a_spec", fork("[simulation]", "[[chance]]\ncost = \"length\"\nbudget = 2\nmin_probability = 0.5\nname = \"spec\"\n\n[simulation]"), &["exp.toml", "chance[0].name", "'spec'"]),
        e("chance_unknown_key", fork("[simulation]", "[[chance]]\ncost = \"length\"\nmax = 2\nmin_probability = 0.5\n\n[simulation]"), &["exp.toml", "unknown field `max`"]),
        case("experiment", "within_non_integer_cost", vec![("exp.toml", fork("min_probability = 0.7", "min_probability = 0.7\nwithin = { cost = \"risk\", budget = 4 }")), ("fork.drn", text(&FORK_DRN.replace("short [1, 1]", "short [1.5, 1]")))], run_exp(), 2, &["exp.toml", "spec.within.cost", "not integer-valued", "resolution"]),
        e("within_budget_nan", fork("min_probability = 0.7", "min_probability = 0.7\nwithin = { cost = \"length\", budget = nan }"), &["exp.toml", "spec.within.budget"]),
        case("experiment", "bound_negative_is_infeasible", vec![("exp.toml", fork("max = 140.0", "max = -1.0"))], run_exp(), 1, &[]),
        e("trajectories_1e12", fork("trajectories = 200", "trajectories = 1000000000000"), &["exp.toml", "simulation.trajectories", "limit"]),
        e("max_iter_0", fork("[simulation]", "[solver]\nmax_iter = 0\n\n[simulation]"), &["exp.toml", "solver.max_iter", ">= 1"]),
        e("max_sweeps_0", fork("[simulation]", "[solver]\nmax_sweeps = 0\n\n[simulation]"), &["exp.toml", "solver.max_sweeps"]),
        e("tolerance_0", fork("[simulation]", "[solver]\ntolerance = 0.0\n\n[simulation]"), &["exp.toml", "solver.tolerance"]),
        e("unknown_method", fork("[simulation]", "[solver]\nmethod = \"simplex\"\n\n[simulation]"), &["exp.toml:16", "unknown variant `simplex`", "expected one of"]),
        e("decomposition_maximises", text(&FORK_TOML.replace("minimize", "maximize").replace("[simulation]", "[solver]\nmethod = \"decomposition\"\n\n[simulation]")), &["exp.toml", "solver.method", "minimises only"]),
        e("unknown_prune_mode", fork("[simulation]", "[prune]\nmode = \"fast\"\n\n[simulation]"), &["exp.toml:16", "unknown variant `fast`", "expected one of"]),
        e("duplicate_spec_names", text(&FORK_TOML.replace("[spec]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7\n", "[[spec]]\nname = \"t\"\nregex = \"A.*\"\nmin_probability = 0.1\n\n[[spec]]\nname = \"t\"\nregex = \".*D\"\nmin_probability = 0.1\n")), &["exp.toml", "spec[1].name", "'t'"]),
        e("too_large", text(&big), &["exp.toml", "limit"]),
        e("not_utf8", vec![b'[', 0xff, 0xfe, b']', b'\n'], &["exp.toml"]),
        case("experiment", "missing_file", vec![], args(&["run", "nope.toml", "--quiet"]), 2, &["nope.toml", "No such file"]),
        case("experiment", "a_folder", vec![("dir/x", text(""))], args(&["run", "dir", "--quiet"]), 2, &["dir", "regular file"]),
        case("experiment", "dev_zero", vec![], args(&["run", "/dev/zero", "--quiet"]), 2, &["/dev/zero", "regular file"]),
        // The DRN model.
        case("DRN", "missing", vec![("exp.toml", fork("fork.drn", "none.drn"))], run_exp(), 2, &["exp.toml", "model.drn", "none.drn", "No such file"]),
        case("DRN", "dev_zero", vec![("exp.toml", fork("fork.drn", "/dev/zero"))], run_exp(), 2, &["exp.toml", "model.drn", "/dev/zero", "regular file"]),
        d("row_sum", drn("\t\t2 : 1", "\t\t2 : 0.9"), &["model.drn", "fork.drn", "sum to 0.9", "expected 1"]),
        d("negative_probability", drn("\t\t2 : 1", "\t\t2 : -1"), &["model.drn", "fork.drn:"]),
        d("nan_probability", drn("\t\t2 : 1", "\t\t2 : nan"), &["model.drn", "fork.drn:"]),
        d("huge_nr_states", drn("@nr_states\n4", "@nr_states\n4000000000"), &["model.drn", "fork.drn:"]),
        d("nr_states_not_a_number", drn("@nr_states\n4", "@nr_states\nfour"), &["model.drn", "fork.drn:"]),
        d("ctmc", drn("@type: MDP", "@type: CTMC"), &["model.drn", "fork.drn:", "CTMC"]),
        d("truncated", text(&FORK_DRN[..FORK_DRN.find("state 2").unwrap()]), &["model.drn", "fork.drn"]),
        d("target_out_of_range", drn("\t\t3 : 1", "\t\t9 : 1"), &["model.drn", "fork.drn:", "9"]),
        d("missing_reward", drn("action short [1, 1]", "action short [1]"), &["model.drn", "fork.drn:"]),
        d("nan_reward", drn("action short [1, 1]", "action short [nan, 1]"), &["model.drn", "fork.drn:"]),
        d("no_initial_state", drn("state 0 init A", "state 0 A"), &["model.drn", "fork.drn", "init"]),
        d("binary", vec![0u8, 159, 146, 150, 0, 1, 2, 255], &["model.drn", "fork.drn"]),
        case("DRN", "goal_label", vec![("exp.toml", fork("drn = \"fork.drn\"", "drn = \"fork.drn\"\ngoal_label = \"target\""))], run_exp(), 2, &["exp.toml", "model.goal_label", "'target'"]),
        d("unavoidable_trap", text(&FORK_DRN.replace("action short [1, 1]\n\t\t1 : 1", "action short [1, 1]\n\t\t1 : 0.9\n\t\t2 : 0.1").replace("action go [3, 1]\n\t\t3 : 1", "action go [3, 1]\n\t\t2 : 1")), &["fork.drn", "no policy reaches a goal state with probability 1", "state 2"]),
        // The .asc map.
        case(".asc", "missing", vec![("exp.toml", terrain("map.asc", "none.asc"))], run_exp(), 2, &["none.asc", "No such file"]),
        case(".asc", "dev_zero", vec![("exp.toml", terrain("map.asc", "/dev/zero"))], run_exp(), 2, &["/dev/zero", "regular file"]),
        a("huge_header", text(&(header.replace("ncols 6\nnrows 6", "ncols 100000\nnrows 100000") + "1 2 3\n")), &["map.asc", "100000"]),
        a("header_4e9", text(&(header.replace("ncols 6\nnrows 6", "ncols 4000000000\nnrows 4000000000") + "1 2 3\n")), &["map.asc"]),
        a("bad_header", text(&header.replace("ncols 6", "ncols six")), &["map.asc:1"]),
        a("too_few_values", text(&(header.to_string() + "1 2 3\n")), &["map.asc"]),
        a("not_a_number", text(&map_asc().replacen("100 ", "x ", 1)), &["map.asc:7", "x"]),
        a("all_nodata", text(&(header.to_string() + &"-9999 ".repeat(36))), &["exp.toml", "start cell", "no data"]),
        t(".asc", "size_zero", terrain("size = { rows = 6, cols = 6 }", "size = { rows = 0, cols = 6 }"), &["exp.toml", "terrain.size"]),
        t(".asc", "size_huge", terrain("size = { rows = 6, cols = 6 }", "size = { rows = 100000, cols = 100000 }"), &["exp.toml", "terrain.size", "limit of 25000000 cells"]),
        t(".asc", "start_outside", terrain("start = { row = 0, col = 5 }", "start = { row = 0, col = 50 }"), &["exp.toml", "terrain", "start"]),
        t(".asc", "goal_outside", terrain("goal = { row = 5, col = 0 }", "goal = { row = 50, col = 0 }"), &["exp.toml", "terrain", "goal"]),
        t(".asc", "region_letter_two_chars", terrain("letter = \"B\"", "letter = \"BB\""), &["exp.toml"]),
        t(".asc", "risk_scale_1e308", terrain("risk_scale = 50.0", "risk_scale = 1e308"), &["exp.toml", "terrain.risk", "risk_scale is 1e308", "1e100"]),
        t(".asc", "p_max_1", terrain("p_max = 0.9", "p_max = 1.0"), &["exp.toml", "terrain.risk", "p_max is 1"]),
        // The specs.
        spec("regex", "unbalanced", "regex = \"(A|B\"", &["exp.toml", "spec"]),
        spec("regex", "unknown_letter", "regex = \"E*\"", &["exp.toml", "spec", "letter 'E'", "A, B, C, D"]),
        spec("regex", "huge_repetition", "regex = \"A{100000}\"", &["exp.toml", "spec", "1000"]),
        spec("regex", "class_matches_nothing", "regex = \"[EF]*\"", &["exp.toml", "spec", "matches no letter"]),
        spec("language", "unbalanced", "language = \"(A+\"", &["exp.toml", "spec"]),
        spec("language", "unknown_letter", "language = \"AE\"", &["exp.toml", "spec", "letter 'E'"]),
        spec("regex", "bare_label_name", "regex = \".*goal\"", &["exp.toml", "spec", "`goal` bare", "write {goal}"]),
        spec("regex", "named_with_class", "regex = \"[AB]*{D}\"", &["exp.toml", "spec", "column 1", "classes"]),
        spec("language", "named_unknown", "language = \"{p1_leader}*D\"", &["exp.toml", "spec", "proposition 'p1_leader'"]),
        spec("language", "named_unclosed", "language = '(A+\"all delivered)*D'", &["exp.toml", "spec", "column 4", "not closed"]),
        spec("language", "named_bare_digits", "language = \"{A}p1_leader\"", &["exp.toml", "spec", "`p1_leader` is not a run of letters", "{p1_leader}"]),
        spec("LTL", "unfinished", "ltl = \"F (A &\"", &["exp.toml", "spec"]),
        spec("LTL", "unknown_proposition", "ltl = \"F E\"", &["exp.toml", "spec", "proposition 'E'"]),
        spec("LTL", "operator_letter", "ltl = \"F & D\"", &["exp.toml", "spec"]),
        spec("LTL", "nested_300_deep", &format!("ltl = \"{nested}\""), &["exp.toml", "spec", "256"]),
        case("LTL", "flat_300_terms_solve", vec![("exp.toml", fork("language = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7", &format!("ltl = \"{}\"\nmin_probability = 0.0", flat.join(" & "))))], run_exp(), 0, &[]),
        // The command line.
        cli("size_zero", &["run", "exp.toml", "--size", "0,5"], 2, &["--size", "ROWS,COLS"]),
        cli("size_words", &["run", "exp.toml", "--size", "big"], 2, &["--size", "ROWS,COLS"]),
        cli("size_2_62", &["run", "paper.toml", "--size", "4611686018427387904,2", "--quiet", "--out", "out"], 2, &["--size", "limit of 25000000 cells"]),
        cli("size_on_drn", &["run", "exp.toml", "--size", "10,10", "--quiet", "--out", "out"], 2, &["--size", "exp.toml", "[terrain]"]),
        cli("size_region_vanishes", &["run", "paper.toml", "--size", "3,3", "--quiet", "--no-figures", "--out", "out"], 2, &["paper.toml", "spec", "letter 'C'", "3 x 3 grid", "--size"]),
        cli("unknown_method", &["run", "exp.toml", "--method", "simplex"], 2, &["--method", "simplex"]),
        case("command line", "out_is_a_file", vec![("taken", text("keep"))], args(&["run", "exp.toml", "--quiet", "--out", "taken"]), 2, &["taken", "--out", "it is a file"]),
        case("command line", "out_under_a_file", vec![("taken", text("keep"))], args(&["run", "exp.toml", "--quiet", "--out", "taken/sub"]), 2, &["taken/sub", "--out"]),
        cli("unknown_command", &["plan", "exp.toml"], 2, &["unrecognized subcommand 'plan'"]),
        cli("run_without_file", &["run"], 2, &["required", "<EXPERIMENT>"]),
        // lcmdp sweep.
        case("sweep", "base_missing", vec![("s.toml", text("[sweep]\nbase = \"none.toml\"\nsizes = [[10, 10]]\n"))], args(&["sweep", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "sweep.base", "none.toml", "No such file"]),
        case("sweep", "base_is_drn", vec![("s.toml", text("[sweep]\nbase = \"exp.toml\"\nsizes = [[10, 10]]\n"))], args(&["sweep", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "sweep.sizes[0]", "exp.toml", "[terrain]"]),
        case("sweep", "size_huge", vec![("s.toml", text("[sweep]\nbase = \"terrain.toml\"\nsizes = [[4611686018427387904, 3]]\n"))], args(&["sweep", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "sweep.sizes[0]", "terrain.size", "limit"]),
        case("sweep", "unknown_key", vec![("s.toml", text("[sweep]\nbase = \"terrain.toml\"\nsizes = [[10, 10]]\nsizez = 1\n"))], args(&["sweep", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "sizez"]),
        // lcmdp scaling.
        case("scaling", "base_missing", vec![("s.toml", text("[scaling]\nbase = \"none.toml\"\nsizes = [[10, 10]]\nmethods = [\"lp\"]\n"))], args(&["scaling", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "scaling.base", "none.toml"]),
        case("scaling", "base_is_drn", vec![("s.toml", text("[scaling]\nbase = \"exp.toml\"\nsizes = [[10, 10]]\nmethods = [\"lp\"]\n"))], args(&["scaling", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "scaling.sizes[0]", "[terrain]"]),
        case("scaling", "size_huge", vec![("s.toml", text("[scaling]\nbase = \"terrain.toml\"\nsizes = [[100000, 100000]]\nmethods = [\"lp\"]\n"))], args(&["scaling", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "scaling.sizes[0]", "limit"]),
        case("scaling", "unknown_method", vec![("s.toml", text("[scaling]\nbase = \"terrain.toml\"\nsizes = [[10, 10]]\nmethods = [\"simplex\"]\n"))], args(&["scaling", "s.toml", "--quiet", "--out", "out"]), 2, &["s.toml", "scaling.methods", "simplex"]),
        // lcmdp replay.
        case("replay", "policy_missing", vec![], args(&["replay", "exp.toml", "none.json", "--quiet"]), 2, &["none.json", "No such file"]),
        case("replay", "policy_not_json", vec![("p.json", text("not json"))], args(&["replay", "exp.toml", "p.json", "--quiet"]), 2, &["p.json"]),
        case("replay", "policy_of_another_model", vec![], args(&["replay", "exp.toml", "terrain_out/policy.json", "--quiet"]), 2, &["terrain_out/policy.json", "model"]),
        case("replay", "policy_truncated", vec![], args(&["replay", "exp.toml", "half.json", "--quiet"]), 2, &["half.json"]),
        case("replay", "trajectories_1e12", vec![], args(&["replay", "exp.toml", "fork_out/policy.json", "--trajectories", "1000000000000", "--quiet"]), 2, &["--trajectories", "limit"]),
    ]
    .into_iter()
    .chain(run::cases())
    .chain(geojson::cases())
    .chain(geotiff::cases())
    .chain(replay::cases())
    .chain(tradeoff::cases())
    .chain(collect::cases())
    .collect()
}

/// Runs `lcmdp ARGS` in `dir` under `ulimit -v 8000000`, killed after 60 s; returns (exit code, stderr).
fn lcmdp(dir: &Path, args: &[String]) -> (i32, String, Duration) {
    let mut cmd = Command::new("sh");
    cmd.arg("-c").arg("ulimit -v 8000000 && exec \"$0\" \"$@\"").arg(env!("CARGO_BIN_EXE_lcmdp")).args(args);
    let mut child = cmd.current_dir(dir).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let start = Instant::now();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).ok();
        s
    });
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let elapsed = start.elapsed();
    (status.code().unwrap_or(-1), reader.join().unwrap(), elapsed)
}

#[test]
fn bad_inputs_exit_with_one_line_that_names_the_place() {
    let root = std::env::temp_dir().join(format!("lcmdp-bad-inputs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Fixtures: the fork and a small terrain, their policies, and a policy file cut in half.
    let fixtures = root.join("fixtures");
    std::fs::create_dir_all(&fixtures).unwrap();
    let write = |dir: &Path, name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    };
    write(&fixtures, "fork.drn", FORK_DRN.as_bytes());
    write(&fixtures, "exp.toml", FORK_TOML.as_bytes());
    write(&fixtures, "map.asc", map_asc().as_bytes());
    write(&fixtures, "terrain.toml", TERRAIN_TOML.as_bytes());
    let paper = std::fs::read_to_string(repo.join("configs/paper.toml")).unwrap();
    write(&fixtures, "paper.toml", paper.replace("maps/", &format!("{}/configs/maps/", repo.display())).as_bytes());
    for (exp, out) in [("exp.toml", "fork_out"), ("terrain.toml", "terrain_out")] {
        let (code, err, _) = lcmdp(&fixtures, &args(&["run", exp, "--quiet", "--no-figures", "--out", out]));
        assert_eq!(code, 0, "fixture {exp}: {err}");
    }
    let policy = std::fs::read(fixtures.join("fork_out/policy.json")).unwrap();
    write(&fixtures, "half.json", &policy[..policy.len() / 2]);

    let cases = cases();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let mut table = String::from(
        "# Bad inputs and what the planner says\n\n\
         Generated by `tests/bad_inputs.rs` (`LCMDP_BLESS=1 cargo test --release --test tests bad_inputs` rewrites it; the test \
         fails when this file and the messages differ). Every case runs `lcmdp` in a folder holding the fork \
         (`exp.toml`, `fork.drn`), a 6 x 6 terrain (`terrain.toml`, `map.asc`) and the case's own files, under \
         `ulimit -v 8000000` and a 60-second limit. Exit codes: 0 optimal, 1 infeasible / not solved (with a \
         report), 2 bad input, 3 an internal failure (a bug), 4 an output that cannot be written.\n\n\
         | family | case | command | exit | message |\n|---|---|---|---|---|\n",
    );
    let mut failures = Vec::new();
    for c in &cases {
        let dir = root.join(c.family.replace([' ', '.'], "_")).join(c.name);
        copy_dir(&fixtures, &dir);
        for (name, bytes) in &c.files {
            write(&dir, name, bytes);
        }
        let (code, err, elapsed) = lcmdp(&dir, &c.args);
        let line = err.trim_end().replace(&format!("{}/", repo.display()), "");
        let mut why = Vec::new();
        if code != c.exit {
            why.push(format!("exit {code}, expected {}", c.exit));
        }
        if c.exit == 2 && !(err.starts_with("error: ") || err.starts_with("error:")) {
            why.push("no `error:` line".to_string());
        }
        if c.exit == 2 && err.trim_end().lines().count() != 1 && !c.family.starts_with("command") {
            why.push("more than one line".to_string());
        }
        if err.contains("panicked") || elapsed > Duration::from_secs(59) {
            why.push(format!("panic or hang ({:.1} s)", elapsed.as_secs_f64()));
        }
        for w in c.words {
            if !err.contains(w) {
                why.push(format!("'{w}' missing"));
            }
        }
        if !why.is_empty() {
            failures.push(format!("{} / {}: {}\n    stderr: {}", c.family, c.name, why.join("; "), err.trim_end()));
        }
        let shown = line.lines().next().unwrap_or("").replace('|', "\\|");
        let shown = if shown.chars().count() > 400 {
            format!("{}...", shown.chars().take(400).collect::<String>())
        } else {
            shown
        };
        table += &format!("| {} | {} | `lcmdp {}` | {} | {} |\n", c.family, c.name, short_args(&c.args), code, shown);
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
    let doc = repo.join("docs/bad_inputs.md");
    if std::env::var_os("LCMDP_BLESS").is_some() {
        std::fs::write(&doc, &table).unwrap();
    }
    let committed = std::fs::read_to_string(&doc).unwrap_or_default();
    assert!(
        committed == table,
        "docs/bad_inputs.md is stale: run `LCMDP_BLESS=1 cargo test --release --test tests bad_inputs`"
    );
}

/// The command line as shown in the table (long arguments cut).
fn short_args(args: &[String]) -> String {
    let shown: Vec<String> =
        args.iter()
            .map(|a| {
                if a.chars().count() > 40 {
                    format!("{}...", a.chars().take(40).collect::<String>())
                } else {
                    a.clone()
                }
            })
            .collect();
    shown.join(" ").replace('|', "\\|")
}

fn copy_dir(from: &Path, to: &PathBuf) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}
