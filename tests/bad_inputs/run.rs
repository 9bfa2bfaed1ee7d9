//! Bad inputs of `lcmdp run` and the experiment file (the table of [`super`]): products too large for 64-bit
//! codes or beyond the size limit (refused before allocating, naming the specs and the sizes), and output
//! folders that hold an earlier run's files or lists.

use super::{Case, FORK_TOML, args, case, fork, run_exp, text};

/// The fork with `n` specs `.*C.*` (two DFA states each), with `extra` before `[simulation]`.
fn specs(n: usize, extra: &str) -> Vec<u8> {
    let one = "[spec]\nlanguage = \"(A+B+C)*D(D+C)*\"\nmin_probability = 0.7\n";
    let many: String =
        (0..n).map(|k| format!("[[spec]]\nname = \"s{k}\"\nregex = \".*C.*\"\nmin_probability = 0.0\n\n")).collect();
    text(&FORK_TOML.replace(one, &many).replace("[simulation]", &format!("{extra}[simulation]")))
}

/// A DRN model whose state 0 has 100 choices of 10 successors each (the goals 1 to 10), so that its full
/// product has many more transitions than states.
fn wide_drn() -> Vec<u8> {
    let mut s = String::from(
        "@type: MDP\n@parameters\n\n@reward_models\nrisk length\n@nr_states\n11\n@nr_choices\n110\n@model\nstate 0 init A\n",
    );
    for a in 0..100 {
        s += &format!("\taction a{a} [1, 1]\n");
        for t in 1..=10 {
            s += &format!("\t\t{t} : 0.1\n");
        }
    }
    for t in 1..=10 {
        s += &format!("state {t} goal D\n\taction stay [0, 0]\n\t\t{t} : 1\n");
    }
    text(&s)
}

pub(super) fn cases() -> Vec<Case> {
    let e = |name, toml: Vec<u8>, exit, words| case("product", name, vec![("exp.toml", toml)], run_exp(), exit, words);
    let none = "[prune]\nmode = \"none\"\n\n";
    let wide = |name, n: usize, words| {
        let toml = String::from_utf8(specs(n, none)).unwrap().replace("regex = \".*C.*\"", "regex = \".*D\"");
        case(
            "product",
            name,
            vec![("exp.toml", text(&toml.replace("fork.drn", "wide.drn"))), ("wide.drn", wide_drn())],
            run_exp(),
            2,
            words,
        )
    };
    let o = |name, files: Vec<(&'static str, Vec<u8>)>, a: &[&str], exit, words| {
        case("output folder", name, files, args(a), exit, words)
    };
    vec![
        // 63 and 64 two-state specs: the full product's state codes overflow 64 bits (a panic before).
        e(
            "specs_63",
            specs(63, ""),
            2,
            &[
                "product: the full product's states would be more than 2^64",
                "too many for the 64-bit codes",
                "4 model states x the DFA states of specs 0 to 62 (2 states each)",
            ],
        ),
        e("specs_64", specs(64, ""), 2, &["more than 2^64", "specs 0 to 63 (2 states each)"]),
        e("specs_63_without_pruning", specs(63, none), 2, &["more than 2^64", "specs 0 to 62"]),
        // 61 fit the codes; the reachable product is tiny and solves, the full one is beyond the limit.
        e("specs_61_solve", specs(61, ""), 0, &[]),
        e(
            "specs_61_without_pruning",
            specs(61, none),
            2,
            &[
                "product: the full product's state entries (states x (1 + specs)) would be more than 2^64, more than the limit of 1073741824",
                "specs 0 to 60 (2 states each)",
            ],
        ),
        e(
            "specs_28_without_pruning",
            specs(28, none),
            2,
            &[
                "full product's state entries (states x (1 + specs)) would be 31138512896, more than the limit of 1073741824",
                "4 model states x the DFA states of specs 0 to 27 (2 states each)",
            ],
        ),
        e("specs_10_without_pruning_solve", specs(10, none), 0, &[]),
        wide(
            "transitions_without_pruning",
            21,
            &[
                "product: the full product's transitions would be 2097152000, more than the limit of 1073741824",
                "11 model states x the DFA states of specs 0 to 20 (2 states each)",
            ],
        ),
        // The output folder: earlier lists that are not lists, or that name inputs or other folders, are
        // harmless (the run writes its own files; names with a path are ignored; inputs are kept).
        o(
            "earlier_list_is_binary",
            vec![("out/COMPLETE", vec![0xff, 0xfe, 0, 1, b'\n'])],
            &["run", "exp.toml", "--quiet", "--no-figures", "--out", "out"],
            0,
            &[],
        ),
        o(
            "earlier_list_names_paths",
            vec![("out/COMPLETE", text("../exp.toml\n/etc/passwd\n..\n.\n"))],
            &["run", "exp.toml", "--quiet", "--no-figures", "--out", "out"],
            0,
            &[],
        ),
        o(
            "earlier_list_names_the_inputs",
            vec![("COMPLETE", text("exp.toml\nfork.drn\nreport.json\n"))],
            &["run", "exp.toml", "--quiet", "--no-figures", "--out", "."],
            0,
            &[],
        ),
        o(
            "earlier_list_is_a_folder",
            vec![("out/COMPLETE/x", text(""))],
            &["run", "exp.toml", "--quiet", "--no-figures", "--out", "out"],
            2,
            &["out: --out: cannot write the results here"],
        ),
        o(
            "infeasible_over_an_optimal_run",
            vec![("inf.toml", fork("max = 140.0", "max = 1.0"))],
            &["run", "inf.toml", "--quiet", "--out", "fork_out"],
            1,
            &[],
        ),
    ]
}
