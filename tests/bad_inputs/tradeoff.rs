//! Bad inputs of `lcmdp tradeoff`: step counts, ranges, names (the table of [`super`]). A few cases exit 0:
//! ranges that used to hang, or give a wrong curve, and now give the true one.

use super::{Case, FORK_TOML, args, case, fork, text};

/// `tradeoff exp.toml ARGS --quiet --out out`.
fn tradeoff(a: &[&str]) -> Vec<String> {
    args(&[&["tradeoff", "exp.toml"][..], a, &["--quiet", "--out", "out"]].concat())
}

/// `tradeoff exp.toml --vary bound.length --from FROM --to TO ARGS --quiet --out out`.
fn budget(from: &str, to: &str, a: &[&str]) -> Vec<String> {
    tradeoff(&[&["--vary", "bound.length", "--from", from, "--to", to][..], a].concat())
}

/// The fork with two specs, `t` and `t.min_probability`: the key `spec.t.min_probability` names the second.
fn two_specs(table: &str) -> Vec<u8> {
    let specs = "[[spec]]\nname = \"t\"\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7\n\n[[spec]]\nname = \
                 \"t.min_probability\"\nregex = \".*\"\nmin_probability = 0.0\n";
    let with = FORK_TOML.replace("[spec]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7\n", specs);
    text(&format!("{with}{table}"))
}

/// The fork with its spec named `task`.
fn named() -> Vec<u8> {
    fork("min_probability = 0.7", "min_probability = 0.7\nname = \"task\"")
}

pub(super) fn cases() -> Vec<Case> {
    let t = |name, a: Vec<String>, exit, words| case("tradeoff", name, vec![("exp.toml", named())], a, exit, words);
    let surface = |from: &str, to: &str, steps: &str, steps2: &str, jobs: bool| {
        let mut a = vec!["--vary2", "spec.task", "--from2", "0", "--to2", "1", "--steps", steps, "--steps2", steps2];
        if jobs {
            a.extend(["--emit-jobs", "jobs"]);
        }
        budget(from, to, &a)
    };
    vec![
        // Step counts, bounded before anything is allocated.
        t(
            "steps_2_64",
            budget("1", "2", &["--steps", "18446744073709551615"]),
            2,
            &["--steps", "18446744073709551615", "limit of 10000"],
        ),
        t("steps_1", budget("1", "2", &["--steps", "1"]), 2, &["--steps", "1: expected at least 2"]),
        t("steps_negative", budget("1", "2", &["--steps=-3"]), 2, &["--steps", "-3"]),
        t(
            "steps_1e12_jobs",
            budget("1", "2", &["--steps", "1000000000000", "--emit-jobs", "jobs"]),
            2,
            &["--steps", "limit of 10000"],
        ),
        t("steps2_2_64", surface("1", "2", "5", "18446744073709551615", false), 2, &["--steps2", "limit of 10000"]),
        t(
            "grid_1e8_points",
            surface("1", "2", "10000", "10000", false),
            2,
            &["--steps2", "10000 x 10000 grid points", "limit of 1000000"],
        ),
        t(
            "jobs_20000_files",
            surface("1", "2", "200", "100", true),
            2,
            &["--steps2", "200 x 100 job files", "limit of 10000", "--emit-jobs"],
        ),
        t("jobs_10000_files_ok", surface("1", "2", "100", "100", false), 0, &[]),
        // Ranges: infinite or empty ones refused; huge budgets slack.
        t("to_inf", budget("1", "inf", &[]), 2, &["--from 1 --to inf", "finite"]),
        t(
            "from_minus_inf",
            tradeoff(&["--vary", "bound.length", "--from=-inf", "--to", "2"]),
            2,
            &["--from -inf --to 2", "finite"],
        ),
        t("to_nan", budget("1", "nan", &[]), 2, &["--to NaN", "finite"]),
        t("from_above_to", budget("5", "1", &[]), 2, &["--from 5 --to 1", "--from < --to"]),
        t(
            "probability_above_1",
            tradeoff(&["--vary", "spec.task", "--from", "0", "--to", "1.5"]),
            2,
            &["--from 0 --to 1.5", "[0, 1]"],
        ),
        t("budget_to_1e9_is_slack", budget("0", "1e9", &[]), 0, &[]),
        t("budget_to_1.7e308_is_slack", budget("0", "1.7e308", &[]), 0, &[]),
        t("budget_over_all_floats", budget("-1.7e308", "1.7e308", &[]), 0, &[]),
        t("budget_slack_everywhere", budget("1e300", "1.7e308", &["--policies"]), 0, &[]),
        t(
            "grid_too_wide_jobs",
            budget("-1.7e308", "1.7e308", &["--emit-jobs", "jobs"]),
            2,
            &["--from -1.7e308 --to 1.7e308", "grid over [-1.7e308, 1.7e308]", "too wide"],
        ),
        t(
            "grid_too_narrow_jobs",
            budget("1", "1.000000000000001", &["--emit-jobs", "jobs"]),
            2,
            &["--from 1 --to 1.000000000000001", "41 values", "not distinct"],
        ),
        t(
            "grid_too_narrow_for_steps",
            budget("1", "1.000000000001", &["--steps", "10000", "--emit-jobs", "jobs"]),
            2,
            &["--steps", "10000 values", "not distinct"],
        ),
        t("surface_too_wide", surface("-1.7e308", "1.7e308", "5", "3", false), 2, &["--steps", "too wide"]),
        t(
            "surface_rows_too_narrow",
            budget(
                "1",
                "2",
                &["--vary2", "spec.task", "--from2", "0.5", "--to2", "0.5000000000000001", "--steps2", "3"],
            ),
            2,
            &["--steps2", "3 values", "not distinct"],
        ),
        // Parameters and names.
        t(
            "unknown_bound",
            tradeoff(&["--vary", "bound.time", "--from", "1", "--to", "2"]),
            2,
            &["--vary bound.time", "no bound on cost 'time'", "length"],
        ),
        t(
            "not_a_parameter",
            tradeoff(&["--vary", "length", "--from", "1", "--to", "2"]),
            2,
            &["--vary", "expected bound.<cost>, spec.<name>.min_probability, chance.<name>.min_probability"],
        ),
        t(
            "unknown_chance_bound",
            tradeoff(&["--vary", "chance.length<=3.budget", "--from", "1", "--to", "2"]),
            2,
            &["--vary chance.length<=3.budget", "no chance bound named 'length<=3'", "chance bounds: none"],
        ),
        case(
            "tradeoff",
            "chance_probability_outside_0_1",
            vec![(
                "exp.toml",
                fork(
                    "[simulation]",
                    "[[chance]]\ncost = \"length\"\nbudget = 2\nmin_probability = 0.2\n\n[simulation]",
                ),
            )],
            tradeoff(&["--vary", "chance.length<=2", "--from", "0.5", "--to", "2"]),
            2,
            &["--from 0.5 --to 2", "chance.length<=2.min_probability is a probability"],
        ),
        t(
            "vary2_same",
            budget("1", "2", &["--vary2", "bound.length.max", "--from2", "1", "--to2", "2"]),
            2,
            &["--vary2", "must differ from --vary"],
        ),
        t("from2_without_vary2", budget("1", "2", &["--from2", "0"]), 2, &["--from2", "without --vary2"]),
        case(
            "tradeoff",
            "key_names_another_spec",
            vec![("exp.toml", two_specs(""))],
            tradeoff(&["--vary", "spec.t", "--from", "0", "--to", "1"]),
            2,
            &["--vary spec.t.min_probability", "names 't.min_probability'", "rename"],
        ),
        case(
            "tradeoff",
            "key_names_another_spec_in_table",
            vec![("exp.toml", two_specs("\n[tradeoff]\nvary = \"spec.t\"\nfrom = 0.0\nto = 1.0\n"))],
            args(&["run", "exp.toml", "--quiet", "--out", "out"]),
            2,
            &["exp.toml", "tradeoff.vary", "names 't.min_probability'"],
        ),
        case(
            "tradeoff",
            "spec_name_with_dot_and_comma",
            vec![("exp.toml", fork("min_probability = 0.7", "min_probability = 0.7\nname = \"t.a,b\""))],
            tradeoff(&["--vary", "spec.t.a,b", "--from", "0", "--to", "1"]),
            0,
            &[],
        ),
        case(
            "tradeoff",
            "table_steps_over_limit",
            vec![(
                "exp.toml",
                text(&format!(
                    "{FORK_TOML}\n[tradeoff]\nvary = \"bound.length\"\nfrom = 1.0\nto = 2.0\nsteps = 100000\n"
                )),
            )],
            args(&["run", "exp.toml", "--quiet", "--out", "out"]),
            2,
            &["exp.toml", "tradeoff.steps", "limit of 10000"],
        ),
        t("emit_jobs_into_a_file", budget("1", "2", &["--emit-jobs", "fork.drn"]), 2, &["fork.drn", "it is a file"]),
    ]
}
