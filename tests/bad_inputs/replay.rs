//! Bad inputs of `lcmdp replay` and the policy files (the table of [`super`]): policy and plans files that do
//! not fit the model or the specs, or that mean something else than what was planned (every error names the
//! file and the field), an improper policy (bad input, not an internal failure), an `--out` that is one of the
//! inputs, a policy file an earlier run left in a run's folder.

use super::{Case, FORK_TOML, args, case, text};

/// The fork's policy file (version 2) with `rules` (a JSON array) as its rules.
fn policy(rules: &str) -> Vec<u8> {
    text(&header("lcmdp-policy", 2, "fnv1a64:ae5abf4355c3dcfe", ALPHABET, &format!("\"rules\":{rules}")))
}

/// The fork's plans file (version 2) with `plans` (a JSON array of `{weight, rules}`).
fn plans(plans: &str) -> Vec<u8> {
    text(&header("lcmdp-plans", 2, "fnv1a64:ae5abf4355c3dcfe", ALPHABET, &format!("\"plans\":{plans}")))
}

const ALPHABET: &str = r#"[["init","A"],["goal","B"],["C"],["goal","D"]]"#;

/// The DFA of `(A+B+C)*D(D+C)*` over the fork's four symbols.
const SPECS: &str = r#"[{"name":"spec","syntax":"language","text":"(A+B+C)*D(D+C)*","min_probability":0.7,"initial":0,"accepting":[false,true,false],"next":[[0,0,0,1],[2,2,1,1],[2,2,2,2]]}]"#;

fn header(format: &str, version: u32, hash: &str, alphabet: &str, rest: &str) -> String {
    format!(
        r#"{{"format":"{format}","version":{version},"model":{{"states":4,"choices":3,"transitions":3,"hash":"{hash}"}},"alphabet":{alphabet},"specs":{SPECS},{rest}}}"#
    )
}

/// The fork's two rules: state 0 mixes short and long, state 2 goes.
const RULE_0: &str = r#"{"state":0,"memory":[0],"actions":[{"action":"short","choice":0,"probability":0.3},{"action":"long","choice":1,"probability":0.7}],"fallback":false}"#;
const RULE_2: &str =
    r#"{"state":2,"memory":[0],"actions":[{"action":"go","choice":0,"probability":1.0}],"fallback":false}"#;

/// The rules with rule 0 replaced by `rule`.
fn with_rule_0(rule: &str) -> Vec<u8> {
    policy(&format!("[{rule},{RULE_2}]"))
}

/// A model with a loop: state 0 may stay (forever) or go to the goal.
const LOOP_DRN: &str = "@type: MDP\n@parameters\n\n@reward_models\nrisk length\n@nr_states\n2\n@nr_choices\n3\n@model\n\
state 0 init A\n\taction stay [1, 1]\n\t\t0 : 1\n\taction go [1, 1]\n\t\t1 : 1\n\
state 1 goal B\n\taction stay [0, 0]\n\t\t1 : 1\n";

const LOOP_TOML: &str = "[model]\ndrn = \"loop.drn\"\n\n[spec]\nregex = \".*\"\nmin_probability = 0.0\n\n\
[objective]\nminimize = \"risk\"\n\n[simulation]\ntrajectories = 10\nseed = 1\n";

/// The loop model's files and a policy (or plans) file `p.json` holding `doc`.
fn looping(doc: String) -> Vec<(&'static str, Vec<u8>)> {
    vec![("loop.drn", text(LOOP_DRN)), ("loop.toml", text(LOOP_TOML)), ("p.json", text(&doc))]
}

fn loop_header(format: &str, rest: &str) -> String {
    format!(
        r#"{{"format":"{format}","version":2,"model":{{"states":2,"choices":2,"transitions":2,"hash":"fnv1a64:0ff3eed4abb37782"}},"alphabet":[["init","A"],["goal","B"]],"specs":[{{"name":"spec","syntax":"regex","text":".*","min_probability":0.0,"initial":0,"accepting":[true],"next":[[0,0]]}}],{rest}}}"#
    )
}

const STAY: &str =
    r#"[{"state":0,"memory":[0],"actions":[{"action":"stay","choice":0,"probability":1.0}],"fallback":false}]"#;
const GO: &str =
    r#"[{"state":0,"memory":[0],"actions":[{"action":"go","choice":1,"probability":1.0}],"fallback":false}]"#;

pub(super) fn cases() -> Vec<Case> {
    let replay = |p: &str| args(&["replay", "exp.toml", p, "--quiet", "--trajectories", "10"]);
    // A policy file `p.json` replayed on the fork.
    let p =
        |name, doc: Vec<u8>, exit, words| case("replay", name, vec![("p.json", doc)], replay("p.json"), exit, words);
    let out = |name, to: &str, words| {
        case(
            "replay",
            name,
            vec![],
            args(&["replay", "exp.toml", "fork_out/policy.json", "--quiet", "--out", to]),
            2,
            words,
        )
    };
    vec![
        // The hand-written files are the fork's own: replayed as they are, they are accepted.
        p("hand_written_policy_is_accepted", policy(&format!("[{RULE_0},{RULE_2}]")), 0, &[]),
        p(
            "hand_written_plans_are_accepted",
            plans(&format!(
                r#"[{{"weight":1.0,"rules":[{},{RULE_2}]}}]"#,
                RULE_0.replace(r#"{"action":"short","choice":0,"probability":0.3},"#, "").replace("0.7", "1.0")
            )),
            0,
            &[],
        ),
        // An improper policy (it stays forever in state 0): bad input naming the file, the rule, the state.
        case(
            "replay",
            "improper_policy",
            looping(loop_header("lcmdp-policy", &format!("\"rules\":{STAY}"))),
            args(&["replay", "loop.toml", "p.json", "--quiet"]),
            2,
            &["p.json: rules[0]", "never reaches a goal from state 0 with memory [0]"],
        ),
        case(
            "replay",
            "improper_plan",
            looping(loop_header(
                "lcmdp-plans",
                &format!(r#""plans":[{{"weight":0.5,"rules":{GO}}},{{"weight":0.5,"rules":{STAY}}}]"#),
            )),
            args(&["replay", "loop.toml", "p.json", "--quiet"]),
            2,
            &["p.json: plans[1].rules[0]", "never reaches a goal from state 0"],
        ),
        // The rules.
        p(
            "rule_on_a_goal_state",
            policy(&format!(
                r#"[{RULE_0},{RULE_2},{{"state":1,"memory":[1],"actions":[{{"action":"stay","choice":0,"probability":1.0}}],"fallback":false}}]"#
            )),
            2,
            &["p.json: rules[2]", "state 1 is a goal state"],
        ),
        p("rule_missing", policy(&format!("[{RULE_0}]")), 2, &["p.json: rules", "no rule for state 2 with memory [0]"]),
        p(
            "rule_twice",
            policy(&format!("[{RULE_0},{RULE_2},{RULE_0}]")),
            2,
            &["p.json: rules[2]", "a second rule for state 0 with memory [0]"],
        ),
        p(
            "rule_moved_to_another_memory",
            with_rule_0(&RULE_0.replace("\"memory\":[0]", "\"memory\":[2]")),
            2,
            &["p.json: rules", "no rule for state 0 with memory [0]"],
        ),
        p(
            "state_out_of_range",
            with_rule_0(&RULE_0.replace("\"state\":0", "\"state\":99")),
            2,
            &["p.json: rules[0]", "state 99 is not a state of the model"],
        ),
        p(
            "state_negative",
            with_rule_0(&RULE_0.replace("\"state\":0", "\"state\":-1")),
            2,
            &["p.json:1", "invalid value"],
        ),
        p(
            "memory_out_of_range",
            with_rule_0(&RULE_0.replace("\"memory\":[0]", "\"memory\":[7]")),
            2,
            &["p.json: rules[0]", "memory [7] is not a tuple of DFA states"],
        ),
        p(
            "memory_too_long",
            with_rule_0(&RULE_0.replace("\"memory\":[0]", "\"memory\":[0,0]")),
            2,
            &["p.json: rules[0]", "memory [0, 0]"],
        ),
        p(
            "choice_twice",
            with_rule_0(&RULE_0.replace("\"long\",\"choice\":1", "\"short\",\"choice\":0")),
            2,
            &["p.json: rules[0].actions[1]", "a second entry for choice"],
        ),
        p(
            "choice_out_of_range",
            with_rule_0(&RULE_0.replace("\"choice\":1", "\"choice\":5")),
            2,
            &["p.json: rules[0]", "state 0 has no choice 5 (2 choices)"],
        ),
        p(
            "choice_of_another_name",
            with_rule_0(&RULE_0.replace("\"long\"", "\"fly\"")),
            2,
            &["p.json: rules[0]", "choice 1 of state 0 is action 'long', not 'fly'"],
        ),
        p(
            "choice_missing_in_version_2",
            with_rule_0(&RULE_0.replace(",\"choice\":0", "")),
            2,
            &["p.json: rules[0].actions[0]", "missing `choice`"],
        ),
        p(
            "probabilities_sum_to_0_9",
            with_rule_0(&RULE_0.replace("0.7", "0.6")),
            2,
            &["p.json: rules[0]", "sum to 0.8999"],
        ),
        p(
            "probability_negative",
            with_rule_0(&RULE_0.replace("0.3", "-0.3").replace("0.7", "1.3")),
            2,
            &["p.json: rules[0]", "-0.3 is not a probability"],
        ),
        p(
            "no_actions",
            with_rule_0(r#"{"state":0,"memory":[0],"actions":[],"fallback":false}"#),
            2,
            &["p.json: rules[0]", "sum to 0, not 1"],
        ),
        // The header.
        p(
            "hash_changed",
            text(&header(
                "lcmdp-policy",
                2,
                "fnv1a64:0000000000000000",
                ALPHABET,
                &format!("\"rules\":[{RULE_0},{RULE_2}]"),
            )),
            2,
            &["p.json: model.hash", "another model"],
        ),
        p(
            "alphabet_changed",
            text(&header(
                "lcmdp-policy",
                2,
                "fnv1a64:ae5abf4355c3dcfe",
                r#"[["init","A"],["goal","B"],["C"],["goal","E"]]"#,
                &format!("\"rules\":[{RULE_0},{RULE_2}]"),
            )),
            2,
            &["p.json: alphabet[3]", "not the model's symbol 3"],
        ),
        p(
            "dfa_changed",
            text(
                &String::from_utf8(policy(&format!("[{RULE_0},{RULE_2}]"))).unwrap().replace("[2,2,1,1]", "[2,2,1,2]"),
            ),
            2,
            &["p.json: specs[0]", "not the experiment's spec 0"],
        ),
        p(
            "dfa_incomplete",
            text(&String::from_utf8(policy(&format!("[{RULE_0},{RULE_2}]"))).unwrap().replace("[2,2,1,1]", "[2,2,1]")),
            2,
            &["p.json: specs[0]", "not a complete table over 4 symbols"],
        ),
        p(
            "version_4",
            text(&header("lcmdp-policy", 4, "fnv1a64:ae5abf4355c3dcfe", ALPHABET, "\"rules\":[]")),
            2,
            &["p.json", "version 4 is not supported"],
        ),
        p(
            "unknown_key",
            text(&header(
                "lcmdp-policy",
                2,
                "fnv1a64:ae5abf4355c3dcfe",
                ALPHABET,
                &format!("\"rules\":[{RULE_0},{RULE_2}],\"extra\":1"),
            )),
            2,
            &["p.json:1", "unknown field `extra`"],
        ),
        p(
            "top_level_array",
            text(
                "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
            ),
            2,
            &["p.json:1"],
        ),
        case(
            "replay",
            "policy_is_a_folder",
            vec![("p.json/x", text(""))],
            replay("p.json"),
            2,
            &["p.json", "regular file"],
        ),
        // Plans files.
        p(
            "plans_weights_sum_to_0_5",
            plans(&format!(r#"[{{"weight":0.5,"rules":[{RULE_0},{RULE_2}]}}]"#)),
            2,
            &["p.json: plans", "the weights sum to 0.5, not 1"],
        ),
        p(
            "plans_weight_negative",
            plans(&format!(
                r#"[{{"weight":-1.0,"rules":[{RULE_0},{RULE_2}]}},{{"weight":2.0,"rules":[{RULE_0},{RULE_2}]}}]"#
            )),
            2,
            &["p.json: plans[0].weight", "-1 is not a probability"],
        ),
        p("plans_none", plans("[]"), 2, &["p.json: plans", "no plan"]),
        p(
            "plans_bad_rule",
            plans(&format!(r#"[{{"weight":0.5,"rules":[{RULE_0},{RULE_2}]}},{{"weight":0.5,"rules":[{RULE_0}]}}]"#)),
            2,
            &["p.json: plans[1].rules", "no rule for state 2"],
        ),
        p(
            "plans_dfa_changed",
            text(
                &String::from_utf8(plans(&format!(r#"[{{"weight":1.0,"rules":[{RULE_0},{RULE_2}]}}]"#)))
                    .unwrap()
                    .replace("[2,2,1,1]", "[2,2,1,2]"),
            ),
            2,
            &["p.json: plans[0].specs[0]", "not the experiment's spec 0"],
        ),
        // The specs of another experiment: the file and the field are named (no `<policy>`).
        case(
            "replay",
            "specs_of_another_experiment",
            vec![("other.toml", text(&FORK_TOML.replace("(A+B+C)*D(D+C)*", "(A+C)*(B+D)")))],
            args(&["replay", "other.toml", "fork_out/policy.json", "--quiet"]),
            2,
            &["fork_out/policy.json: specs[0]", "not the experiment's spec 0"],
        ),
        // --out: never one of the inputs, refused before anything is written.
        out("out_is_the_experiment", "exp.toml", &["exp.toml: --out", "the same file as exp.toml"]),
        out("out_is_the_policy", "fork_out/policy.json", &["--out", "the same file as fork_out/policy.json"]),
        out(
            "out_is_the_policy_by_another_path",
            "./fork_out/../fork_out/policy.json",
            &["--out", "the same file as fork_out/policy.json"],
        ),
        out("out_is_the_model", "fork.drn", &["fork.drn: --out", "the same file as", "fork.drn"]),
        case(
            "replay",
            "out_is_the_map",
            vec![],
            args(&["replay", "terrain.toml", "terrain_out/policy.json", "--quiet", "--out", "map.asc"]),
            2,
            &["map.asc: --out", "the same file as", "map.asc"],
        ),
        // A policy file that the folder's COMPLETE does not list: an earlier run's, left beside a later report.
        case(
            "replay",
            "policy_left_by_an_earlier_run",
            vec![("fork_out/COMPLETE", text("report.json\n"))],
            replay("fork_out/policy.json"),
            2,
            &["fork_out/policy.json", "its COMPLETE does not list it"],
        ),
        // Budget counters (version 3), replayed on the fork with P(length <= 1) >= 0.25: the hand-written file
        // is accepted; counters that are not the model's or the experiment's, in a version 2 file, or memory
        // values past *over* are refused naming the field.
        chance("chance_policy_is_accepted", chance_policy(3, COUNTER, CHANCE_RULES), 0, &[]),
        chance(
            "counters_in_a_version_2_file",
            chance_policy(2, COUNTER, CHANCE_RULES),
            2,
            &["p.json: counters", "budget counters in a version 2 file (version 3 adds them)"],
        ),
        chance(
            "counter_units_not_one_per_choice",
            chance_policy(3, &COUNTER.replace("\"units\":[1,1,1]", "\"units\":[1,1]"), CHANCE_RULES),
            2,
            &["p.json: counters[0].units", "2 entries, expected one per model choice (3)"],
        ),
        chance(
            "counter_to_goal_not_the_models",
            chance_policy(3, &COUNTER.replace("[1,0,1,0]", "[1,0,2,0]"), CHANCE_RULES),
            2,
            &["p.json: counters[0].to_goal", "entry 2 is 2, but the fewest units to a goal from state 2 are 1"],
        ),
        chance(
            "counter_budget_above_the_limit",
            chance_policy(3, &COUNTER.replace("\"budget\":1", "\"budget\":4000000"), CHANCE_RULES),
            2,
            &["p.json: counters[0].budget", "4000000 units, more than the limit of 1048576"],
        ),
        chance(
            "counter_not_the_experiments",
            chance_policy(3, &COUNTER.replace("\"budget\":1", "\"budget\":2"), &CHANCE_RULES.replace("[0,2]", "[0,1]")),
            2,
            &["p.json: counters[0]", "is not the experiment's counter 0", "same chance bounds"],
        ),
        chance(
            "counter_value_past_over",
            chance_policy(3, COUNTER, &CHANCE_RULES.replace("[0,2]", "[0,3]")),
            2,
            &["p.json: rules[1]", "memory [0, 3] is not a tuple of DFA states then counter values"],
        ),
        chance(
            "spec_within_a_missing_counter",
            text(&chance_doc(3, COUNTER, CHANCE_RULES).replacen("[2,2,2,2]]}", "[2,2,2,2]],\"within\":1}", 1)),
            2,
            &["p.json: specs[0].within", "counter 1, but the file has 1 counters"],
        ),
    ]
}

/// The fork with `P(length <= 1) >= 0.25` in place of its length bound.
fn chance_exp() -> Vec<u8> {
    super::fork(
        "[[bound]]\ncost = \"length\"\nmax = 140.0",
        "[[chance]]\ncost = \"length\"\nbudget = 1\nmin_probability = 0.25",
    )
}

/// A policy file `p.json` replayed on [`chance_exp`].
fn chance(name: &'static str, doc: Vec<u8>, exit: i32, words: &'static [&'static str]) -> Case {
    let files = vec![("exp.toml", chance_exp()), ("p.json", doc)];
    case("replay", name, files, args(&["replay", "exp.toml", "p.json", "--quiet", "--trajectories", "10"]), exit, words)
}

/// The fork's length counter with budget 1: every choice is one unit; from states 0 and 2 one move reaches a
/// goal.
const COUNTER: &str = r#"{"name":"length<=1","cost":"length","budget":1,"units":[1,1,1],"to_goal":[1,0,1,0]}"#;

/// The fork's plan under the chance bound: state 0 with the counter at 0, state 2 after `long` with the counter
/// over (1 unit spent, 1 more needed: 2 > 1).
const CHANCE_RULES: &str = r#"[{"state":0,"memory":[0,0],"actions":[{"action":"short","choice":0,"probability":0.3},{"action":"long","choice":1,"probability":0.7}],"fallback":false},{"state":2,"memory":[0,2],"actions":[{"action":"go","choice":0,"probability":1.0}],"fallback":false}]"#;

fn chance_doc(version: u32, counter: &str, rules: &str) -> String {
    header(
        "lcmdp-policy",
        version,
        "fnv1a64:ae5abf4355c3dcfe",
        ALPHABET,
        &format!("\"counters\":[{counter}],\"rules\":{rules}"),
    )
}

fn chance_policy(version: u32, counter: &str, rules: &str) -> Vec<u8> {
    text(&chance_doc(version, counter, rules))
}
