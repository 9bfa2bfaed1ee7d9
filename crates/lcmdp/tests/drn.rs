//! Reading and writing Storm's DRN format: a hand-written file checked number by number, Storm-exported
//! shapes, one test per error message, a write -> read round trip on random models, and a no-panic fuzz test.

use crate::common;

use lcmdp::drn::{DrnOptions, parse_drn, read_drn, to_drn_string, write_drn};
use lcmdp::{ChoiceId, CostId, Error, Lcmdp, LcmdpBuilder, StateId};
use proptest::prelude::*;

fn parse(text: &str) -> Result<Lcmdp, Error> {
    parse_drn(text, "model.drn", &DrnOptions::default())
}

fn err(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn props(m: &Lcmdp, s: u32) -> Vec<String> {
    let mut v: Vec<String> = m.labels().state_props(StateId::from_u32(s)).map(str::to_string).collect();
    v.sort();
    v
}

/// Line numbers are written in the comments on the right (1-based, as error messages count them).
const HAND: &str = "\
// A hand-written model: comment lines are skipped.
@type: MDP
@value_type: double
@parameters

@reward_models
length risk
@nr_states
4
@nr_choices
5
@model
state 0 [0, 0.5] init A
\taction 0 [1, 2]
\t\t1 : 0.5
\t\t2 : 1/2
\taction up [1, 0]
\t\t0 : 0.25
\t\t3 : 3/4
state 1 [0, 0] B \"my label\"
\taction 0 [2, 0]
\t\t3 : 1
state 2 C
\taction right
\t\t3 : 1
state 3 [7, 7] B goal
\taction 0 [9, 9]
\t\t3 : 1
";

#[test]
fn hand_written_file_every_number() {
    let m = parse(HAND).unwrap();
    // 4 states; 5 actions in the file, minus the goal state's self-loop.
    assert_eq!((m.num_states(), m.num_choices(), m.num_transitions()), (4, 4, 6));
    assert_eq!(m.row_groups(), &[0, 2, 3, 4, 4]);
    assert_eq!(m.cost_names(), &["length", "risk"]);
    let (length, risk) = (CostId::new(0), CostId::new(1));
    // Choice 0: state 0, action '0': 1 : 0.5 and 2 : 1/2; costs = action [1, 2] + state [0, 0.5].
    assert_eq!(m.action_name(ChoiceId::new(0)), "0");
    assert_eq!(m.successors(ChoiceId::new(0)), (&[1u32, 2][..], &[0.5, 0.5][..]));
    assert_eq!((m.cost(ChoiceId::new(0), length), m.cost(ChoiceId::new(0), risk)), (1.0, 2.5));
    // Choice 1: state 0, action 'up': 0 : 0.25, 3 : 3/4; costs [1, 0] + [0, 0.5].
    assert_eq!(m.action_name(ChoiceId::new(1)), "up");
    assert_eq!(m.successors(ChoiceId::new(1)), (&[0u32, 3][..], &[0.25, 0.75][..]));
    assert_eq!((m.cost(ChoiceId::new(1), length), m.cost(ChoiceId::new(1), risk)), (1.0, 0.5));
    // Choice 2: state 1, action '0': 3 : 1, costs [2, 0] + [0, 0].
    assert_eq!(m.action_name(ChoiceId::new(2)), "0");
    assert_eq!(m.successors(ChoiceId::new(2)), (&[3u32][..], &[1.0][..]));
    assert_eq!((m.cost(ChoiceId::new(2), length), m.cost(ChoiceId::new(2), risk)), (2.0, 0.0));
    // Choice 3: state 2, action 'right' without brackets: zero costs.
    assert_eq!(m.action_name(ChoiceId::new(3)), "right");
    assert_eq!((m.cost(ChoiceId::new(3), length), m.cost(ChoiceId::new(3), risk)), (0.0, 0.0));
    // Action names are interned in first-seen order, goal actions excluded.
    assert_eq!(m.action_names(), &["0", "up", "right"]);
    assert_eq!(m.choice_actions().iter().map(|a| a.as_u32()).collect::<Vec<_>>(), [0, 1, 0, 2]);
    // Goal: state 3 only; initial: state 0 with mass 1.
    assert_eq!(m.goal_mask(), &[false, false, false, true]);
    assert_eq!(m.initial(), &[(StateId::new(0), 1.0)]);
    // Every label is a proposition (init and goal included), interned in first-seen order.
    assert_eq!(m.labels().props(), &["init", "A", "B", "my label", "C", "goal"]);
    assert_eq!(props(&m, 0), ["A", "init"]);
    assert_eq!(props(&m, 1), ["B", "my label"]);
    assert_eq!(props(&m, 2), ["C"]);
    assert_eq!(props(&m, 3), ["B", "goal"]);
    // Four distinct label sets, so four symbols.
    assert_eq!(m.labels().symbols().len(), 4);
}

#[test]
fn windows_line_endings_and_indented_comments() {
    let crlf = HAND.replace('\n', "\r\n").replace("state 2 C", "  // indented comment\r\nstate 2 C");
    let m = parse(&crlf).unwrap();
    assert_eq!(m.successors(ChoiceId::new(1)), (&[0u32, 3][..], &[0.25, 0.75][..]));
    assert_eq!(props(&m, 1), ["B", "my label"]);
}

/// The shape stormpy 2.0 exports (checked with `export_sparse_model_as_drn` on a small PRISM model): a
/// `// Original model type` comment, `@value_type`, a trailing space after the reward model names, state
/// rewards on every state, `__NOLABEL__` for choices without choice label.
#[test]
fn storm_export_shape() {
    let text = "// Exported by storm\n// Original model type: MDP\n@type: MDP\n@value_type: double\n@parameters\n\n\
                @reward_models\nrisk \n@nr_states\n3\n@nr_choices\n4\n@model\nstate 0 [0] init\n//[s=0]\n\
                \taction up [1.5]\n\t\t1 : 0.5\n\t\t2 : 0.5\n\taction down [0]\n\t\t2 : 1\nstate 1 [0.25] mylab\n\
                //[s=1]\n\taction __NOLABEL__ [0]\n\t\t1 : 0.5\n\t\t2 : 0.5\nstate 2 [0] goal\n//[s=2]\n\
                \taction __NOLABEL__ [0]\n\t\t2 : 1\n";
    let m = parse(text).unwrap();
    assert_eq!(m.cost_names(), &["risk"]);
    assert_eq!((m.num_states(), m.num_choices()), (3, 3));
    assert_eq!(m.action_names(), &["up", "down", "__NOLABEL__"]);
    // Costs: 1.5 + state reward 0; 0 + 0; 0 + state reward 0.25.
    let risk: Vec<f64> = (0..3).map(|c| m.cost(ChoiceId::from_u32(c), CostId::new(0))).collect();
    assert_eq!(risk, [1.5, 0.0, 0.25]);
}

/// A DTMC as Storm exports it (no @nr_choices needed, `action 0` per state), and one without action lines.
#[test]
fn dtmc_is_an_mdp_with_one_action_per_state() {
    let text = "@type: DTMC\n@parameters\n\n@reward_models\n\n@nr_states\n3\n@model\nstate 0 init\n\taction 0\n\
                \t\t1 : 0.833\n\t\t2 : 0.167\nstate 1\n\t\t2 : 1\nstate 2 goal\n\taction 0\n\t\t2 : 1\n";
    let m = parse(text).unwrap();
    assert_eq!((m.num_states(), m.num_choices()), (3, 2));
    assert!(m.cost_names().is_empty());
    assert_eq!(m.successors(ChoiceId::new(0)), (&[1u32, 2][..], &[0.833, 0.167][..]));
    // State 1 lists its transition directly under the state line: an implicit action named '0'.
    assert_eq!(m.action_name(ChoiceId::new(1)), "0");
    assert_eq!(m.successors(ChoiceId::new(1)), (&[2u32][..], &[1.0][..]));
}

#[test]
fn placeholders_rationals_duplicates_and_unsorted_targets() {
    let text = "@type: MDP\n@placeholders\n$half : 1/2\n$q : 0.25\n@reward_models\nc\n@nr_states\n3\n@model\n\
                state 0 [$q] init\n\taction a [$half]\n\t\t2 : $q\n\t\t1 : $half\n\t\t2 : 1/4\nstate 1\n\
                \taction b\n\t\t2 : 1\nstate 2 goal\n\taction c\n\t\t2 : 1\n";
    let m = parse(text).unwrap();
    // Targets are sorted and the two entries for state 2 merged: 1/4 + 1/4.
    assert_eq!(m.successors(ChoiceId::new(0)), (&[1u32, 2][..], &[0.5, 0.5][..]));
    // Cost: action 1/2 plus state 0.25.
    assert_eq!(m.cost(ChoiceId::new(0), CostId::new(0)), 0.75);
    // No bracket on state 1: zero cost.
    assert_eq!(m.cost(ChoiceId::new(1), CostId::new(0)), 0.0);
}

#[test]
fn rewards_without_names_are_named_as_storm_does() {
    let text = "@type: MDP\n@reward_models\n\n@nr_states\n2\n@model\nstate 0 init\n\taction a\n\t\t1 : 1\n\
                \taction b [3, 4]\n\t\t1 : 1\nstate 1 goal\n";
    let m = parse(text).unwrap();
    assert_eq!(m.cost_names(), &["rew0", "rew1"]);
    // Action 'a' came before the first bracket: zeros.
    assert_eq!((m.cost(ChoiceId::new(0), CostId::new(0)), m.cost(ChoiceId::new(1), CostId::new(1))), (0.0, 4.0));
}

#[test]
fn several_initial_states_get_a_uniform_distribution() {
    let text = HAND.replace("state 2 C", "state 2 C init").replace("state 1 [0, 0] B", "state 1 [0, 0] init B");
    let m = parse(&text).unwrap();
    let third = 1.0 / 3.0;
    assert_eq!(m.initial(), &[(StateId::new(0), third), (StateId::new(1), third), (StateId::new(2), third)]);
}

#[test]
fn custom_goal_label() {
    let text = HAND.replace("B goal", "B target");
    let opts = DrnOptions::with_goal_label("target");
    let m = parse_drn(&text, "model.drn", &opts).unwrap();
    assert_eq!(m.goal_mask(), &[false, false, false, true]);
    // With the default label there is no goal state.
    assert_eq!(err(&text), "model.drn: no state carries the goal label 'goal'");
}

// ---- writing ----

fn tiny_model() -> Lcmdp {
    let mut b = LcmdpBuilder::new(3, &["risk", "path length"]);
    b.add_choice(StateId::new(0), "go left", &[(StateId::new(1), 0.1), (StateId::new(2), 0.9)], &[0.5, 1.0]);
    b.add_choice(StateId::new(1), "", &[(StateId::new(2), 1.0)], &[0.0, 1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    b.add_label(StateId::new(0), "A").add_label(StateId::new(1), "init").add_label(StateId::new(2), "B");
    b.add_label(StateId::new(1), "a \"q\"");
    b.build().unwrap()
}

#[test]
fn writer_golden_output() {
    // Written by hand from the rules of `write_drn`: whitespace in names becomes '_', an empty action name
    // becomes __NOLABEL__, 'init' only on initial states, 'goal' added to the goal state, which gets a
    // zero-reward self-loop; @nr_choices counts it (2 + 1).
    let expected = "\
// Exported by lcmdp (Storm explicit DRN format)
// Goal states carry the label 'goal'; their self-loop is only there because Storm needs an action.
@type: MDP
@value_type: double
@parameters

@reward_models
risk path_length
@nr_states
3
@nr_choices
3
@model
state 0 A init
\taction go_left [0.5, 1]
\t\t1 : 0.1
\t\t2 : 0.9
state 1 \"a 'q'\"
\taction __NOLABEL__ [0, 1]
\t\t2 : 1
state 2 B goal
\taction __NOLABEL__ [0, 0]
\t\t2 : 1
";
    let model = tiny_model();
    assert_eq!(to_drn_string(&model), expected);
    let mut bytes = Vec::new();
    write_drn(&model, &mut bytes).unwrap();
    assert_eq!(String::from_utf8(bytes).unwrap(), expected);
    // Reading it back: the sanitised names, and the labels as written.
    let back = parse(expected).unwrap();
    assert_eq!(back.cost_names(), &["risk", "path_length"]);
    assert_eq!(back.action_name(ChoiceId::new(0)), "go_left");
    assert_eq!(props(&back, 1), ["a 'q'"]);
    assert_eq!(props(&back, 2), ["B", "goal"]);
}

#[test]
fn non_uniform_initial_distribution_is_written_as_its_support() {
    let mut b = LcmdpBuilder::new(3, &["c"]);
    b.add_choice(StateId::new(0), "a", &[(StateId::new(2), 1.0)], &[1.0]);
    b.add_choice(StateId::new(1), "a", &[(StateId::new(2), 1.0)], &[1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 0.25), (StateId::new(1), 0.75)]);
    let text = to_drn_string(&b.build().unwrap());
    assert!(text.contains("// Note: the initial distribution was not uniform"), "{text}");
    let back = parse(&text).unwrap();
    assert_eq!(back.initial(), &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)]);
}

#[test]
fn floats_round_trip_bit_for_bit() {
    // Values with long expansions and extreme magnitudes; `{}` prints the shortest string that reads back
    // to the same f64.
    let p = 1.0 / 3.0;
    let costs = [1e-300, 123456.789e200, std::f64::consts::PI];
    let mut b = LcmdpBuilder::new(2, &["a", "b", "c"]);
    b.add_choice(StateId::new(0), "x", &[(StateId::new(0), p), (StateId::new(1), 1.0 - p)], &costs);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    b.add_label(StateId::new(0), "A");
    let back = parse(&to_drn_string(&b.build().unwrap())).unwrap();
    assert_eq!(back.successors(ChoiceId::new(0)).1, &[p, 1.0 - p]);
    for (j, c) in costs.iter().enumerate() {
        assert_eq!(back.cost(ChoiceId::new(0), CostId::new(j)).to_bits(), c.to_bits());
    }
}

#[test]
fn read_drn_from_a_file_and_io_errors() {
    let dir = std::env::temp_dir().join(format!("lcmdp-drn-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hand.drn");
    std::fs::write(&path, HAND).unwrap();
    let m = read_drn(&path, &DrnOptions::default()).unwrap();
    assert_eq!(m.num_choices(), 4);

    // Not UTF-8: the byte 0xff sits on line 3.
    let bad = dir.join("bad.drn");
    std::fs::write(&bad, b"@type: MDP\n@parameters\n\xff\n").unwrap();
    let e = read_drn(&bad, &DrnOptions::default()).unwrap_err().to_string();
    assert_eq!(e, format!("{}:3: the file is not valid UTF-8 text", bad.display()));

    let missing = dir.join("missing.drn");
    let e = read_drn(&missing, &DrnOptions::default()).unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
    assert!(e.to_string().starts_with(&format!("{}: ", missing.display())), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---- one test per error message ----

/// A minimal valid file whose pieces the error tests replace. Lines: 1 @type, 2 @parameters, 3 empty,
/// 4 @reward_models, 5 names, 6 @nr_states, 7 "2", 8 @nr_choices, 9 "2", 10 @model, 11 state 0, 12 action,
/// 13 transition, 14 state 1, 15 action, 16 transition.
const BASE: &str = "@type: MDP\n@parameters\n\n@reward_models\nrisk\n@nr_states\n2\n@nr_choices\n2\n@model\n\
                    state 0 [0] init A\n\taction up [1]\n\t\t1 : 1\nstate 1 goal\n\taction 0 [0]\n\t\t1 : 1\n";

fn base_with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from}");
    BASE.replacen(from, to, 1)
}

#[test]
fn base_is_valid() {
    let m = parse(BASE).unwrap();
    assert_eq!((m.num_states(), m.num_choices()), (2, 1));
}

#[test]
fn error_unsupported_model_type() {
    assert_eq!(err(&base_with("MDP", "CTMC")), "model.drn:1: unsupported model type 'CTMC', expected MDP or DTMC");
}

#[test]
fn error_unsupported_value_type() {
    assert_eq!(
        err(&base_with("@parameters", "@value_type: parametric\n@parameters")),
        "model.drn:2: unsupported value type 'parametric', expected double or rational"
    );
}

#[test]
fn error_parameters() {
    assert_eq!(
        err(&base_with("@parameters\n\n", "@parameters\np q\n")),
        "model.drn:3: parametric models are not supported (parameters: p q), expected an empty line"
    );
}

#[test]
fn error_unknown_header_line() {
    assert!(err(&base_with("@parameters", "@nonsense")).starts_with("model.drn:2: unexpected header line '@nonsense'"));
}

#[test]
fn error_header_keyword_without_value() {
    assert_eq!(
        err(&base_with("risk\n", "")),
        "model.drn:5: expected a line of reward model names after '@reward_models', found '@nr_states'"
    );
    assert_eq!(
        err("@type: MDP\n@nr_states"),
        "model.drn:2: the file ends after '@nr_states', expected the number of states"
    );
}

#[test]
fn error_duplicate_header() {
    assert_eq!(err(&base_with("@parameters", "@type: MDP\n@parameters")), "model.drn:2: '@type' declared twice");
    assert_eq!(err(&base_with("risk\n", "risk risk\n")), "model.drn:5: reward model 'risk' declared twice");
}

#[test]
fn error_no_model_section() {
    assert_eq!(err("@type: MDP\n@nr_states\n2\n"), "model.drn:4: the file ends before '@model'");
    assert_eq!(
        err("@type: MDP\n@model\n"),
        "model.drn:2: '@model' before '@nr_states': the number of states must be declared first"
    );
    assert_eq!(
        err("@nr_states\n1\n@model\n"),
        "model.drn:3: '@model' before '@type': the model type must be declared first"
    );
}

#[test]
fn error_bad_counts_in_header() {
    assert_eq!(
        err(&base_with("@nr_states\n2", "@nr_states\ntwo")),
        "model.drn:7: expected the number of states, found 'two'"
    );
    assert_eq!(
        err(&base_with("@nr_states\n2", "@nr_states\n0")),
        "model.drn:7: @nr_states is 0, expected at least one state"
    );
    assert_eq!(
        err(&base_with("@nr_states\n2", "@nr_states\n99999999999")),
        "model.drn:7: 99999999999 states do not fit in u32 state ids"
    );
    assert_eq!(
        err(&base_with("@nr_choices\n2", "@nr_choices\n-1")),
        "model.drn:9: expected the number of choices, found '-1'"
    );
}

#[test]
fn error_state_ids_out_of_order_or_range() {
    assert_eq!(
        err(&base_with("state 1 goal", "state 3 goal")),
        "model.drn:14: state 3 is outside the model: @nr_states (line 7) declares 2 states"
    );
    let text = base_with("@nr_states\n2", "@nr_states\n3").replace("state 1 goal", "state 2 goal");
    assert_eq!(err(&text), "model.drn:14: state ids must be 0, 1, 2, ... in order: expected state 1, found 2");
    assert_eq!(
        err(&base_with("state 1 goal", "state x goal")),
        "model.drn:14: expected 'state ID', found state id 'x'"
    );
}

#[test]
fn error_labels_before_rewards() {
    // The order of the task's sketch ('state 0 init [0, 0] A') is rejected by Storm as well.
    assert_eq!(
        err(&base_with("state 0 [0] init A", "state 0 init [0] A")),
        "model.drn:11: found '[0]' among the labels: rewards come directly after the state id \
         ('state ID [rewards] labels...')"
    );
}

#[test]
fn error_bad_labels() {
    assert_eq!(err(&base_with("init A", "init \"A")), "model.drn:11: unterminated quoted label '\"A'");
    assert_eq!(
        err(&base_with("init A", "init A\"b")),
        "model.drn:11: label 'A\"b' contains a quotation mark (quote the whole label)"
    );
}

#[test]
fn error_reward_count_and_brackets() {
    assert_eq!(
        err(&base_with("action up [1]", "action up [1, 2]")),
        "model.drn:12: expected 1 reward values (one per reward model: risk), found 2 in '[1, 2]'"
    );
    assert_eq!(err(&base_with("action up [1]", "action up [1")), "model.drn:12: missing ']' after the rewards '[1'");
    assert_eq!(
        err(&base_with("action up [1]", "action up [one]")),
        "model.drn:12: reward 'one' is not a number (expected a decimal such as 0.25 or a rational such as 1/4)"
    );
}

#[test]
fn error_negative_or_nan_reward() {
    assert_eq!(
        err(&base_with("action up [1]", "action up [-1]")),
        "model.drn:12: reward 'risk' of action 'up' of state 0 is -1, expected a finite number >= 0"
    );
    assert_eq!(
        err(&base_with("state 0 [0]", "state 0 [NaN]")),
        "model.drn:11: reward 'risk' of state 0 is NaN, expected a finite number >= 0"
    );
    assert_eq!(
        err(&base_with("action up [1]", "action up [inf]")),
        "model.drn:12: reward 'risk' of action 'up' of state 0 is inf, expected a finite number >= 0"
    );
}

#[test]
fn error_action_syntax() {
    assert_eq!(
        err(&base_with("action up [1]", "action up [1] extra")),
        "model.drn:12: unexpected 'extra' after action 'up', expected 'action NAME [rewards]'"
    );
    assert_eq!(
        err(&base_with("action up [1]", "action")),
        "model.drn:12: expected 'action NAME [rewards]', found no action name"
    );
    assert_eq!(
        err(&base_with("state 0 [0] init A\n", "\taction up [1]\n\t\t1 : 1\nstate 0 [0] init A\n")),
        "model.drn:11: expected 'state ID' before the first 'action'"
    );
}

#[test]
fn error_transition_syntax() {
    assert_eq!(
        err(&base_with("\t\t1 : 1\ns", "\t\t1 1\ns")),
        "model.drn:13: expected 'TARGET : PROBABILITY', found '1 1'"
    );
    assert_eq!(
        err(&base_with("\t\t1 : 1\ns", "\t\tone : 1\ns")),
        "model.drn:13: expected 'TARGET : PROBABILITY' with a state id as target, found 'one : 1'"
    );
    assert_eq!(
        err(&base_with("\t\t1 : 1\ns", "\t\t5 : 1\ns")),
        "model.drn:13: target state 5 is outside the model: @nr_states (line 7) declares 2 states"
    );
    assert_eq!(
        err(&base_with("\t\t1 : 1\ns", "\t\t1 : x\ns")),
        "model.drn:13: probability 'x' is not a number (expected a decimal such as 0.25 or a rational such as 1/4)"
    );
    assert_eq!(
        err(&base_with("\t\t1 : 1\ns", "\t\t1 : $p\ns")),
        "model.drn:13: unknown placeholder '$p' (not defined in '@placeholders')"
    );
    assert_eq!(
        err(&base_with("\t\t1 : 1\ns", "\t\t1 : 1/0\ns")),
        "model.drn:13: probability '1/0' is not a number (expected a decimal such as 0.25 or a rational such as 1/4)"
    );
    assert_eq!(
        err(&base_with("@model\n", "@model\n\t\t1 : 1\n")),
        "model.drn:11: expected 'state ID' before transitions, found '1 : 1'"
    );
}

#[test]
fn error_transitions_before_action_in_an_mdp() {
    assert_eq!(
        err(&base_with("\taction up [1]\n", "")),
        "model.drn:12: expected 'action NAME' before the transitions of state 0"
    );
}

#[test]
fn error_negative_probability() {
    let text = base_with("\t\t1 : 1\ns", "\t\t0 : -0.5\n\t\t1 : 1.5\ns");
    assert_eq!(err(&text), "model.drn:13: probability -0.5 to state 0 of state 0 is not a finite number >= 0");
}

#[test]
fn error_row_sum_names_the_action_line() {
    let text = base_with("\t\t1 : 1\ns", "\t\t0 : 0.5\n\t\t1 : 0.4\ns");
    assert_eq!(
        err(&text),
        "model.drn:12: probabilities of action 'up' of state 0 sum to 0.9, expected 1 (tolerance 1e-9)"
    );
    // Within the tolerance is accepted (Storm writes 10 significant digits: 3 x 0.3333333333).
    let third = base_with("@nr_states\n2", "@nr_states\n4")
        .replace("\t\t1 : 1\ns", "\t\t1 : 0.3333333333\n\t\t2 : 0.3333333333\n\t\t3 : 0.3333333333\ns")
        .replace("@nr_choices\n2", "@nr_choices\n4")
        + "state 2 goal\n\taction 0 [0]\n\t\t2 : 1\nstate 3 goal\n\taction 0 [0]\n\t\t3 : 1\n";
    assert!(parse(&third).is_ok());
}

#[test]
fn error_action_without_transitions() {
    let text = base_with("\t\t1 : 1\ns", "s");
    assert_eq!(
        err(&text),
        "model.drn:12: probabilities of action 'up' of state 0 sum to 0, expected 1 (tolerance 1e-9) (it has no transitions)"
    );
}

#[test]
fn error_dtmc_with_two_actions() {
    let text = base_with("MDP", "DTMC").replace("\t\t1 : 1\ns", "\t\t1 : 1\n\taction b [0]\n\t\t1 : 1\ns");
    assert_eq!(err(&text), "model.drn:14: state 0 of a DTMC has a second action, expected one action per state");
}

#[test]
fn error_transient_state_without_action() {
    let text = base_with("\taction up [1]\n\t\t1 : 1\n", "");
    assert_eq!(
        err(&text.replace("@nr_choices\n2", "@nr_choices\n1")),
        "model.drn:11: state 0 has no action and is not a goal state (no label 'goal'); a trajectory would be stuck there"
    );
}

#[test]
fn error_state_and_choice_counts() {
    let text = base_with("@nr_states\n2", "@nr_states\n3");
    assert_eq!(err(&text), "model.drn:7: @nr_states declares 3 states but the file has 2");
    let text = base_with("@nr_choices\n2", "@nr_choices\n3");
    assert_eq!(err(&text), "model.drn:9: @nr_choices declares 3 choices but the file has 2");
    let text = base_with("@nr_choices\n2", "@nr_choices\n1");
    assert_eq!(err(&text), "model.drn:15: more actions than @nr_choices (line 9) declares (1)");
}

#[test]
fn error_header_line_in_the_body() {
    assert_eq!(err(&(BASE.to_string() + "@model\n")), "model.drn:17: unexpected header line '@model' after '@model'");
}

#[test]
fn error_placeholders() {
    assert_eq!(
        err(&base_with("@parameters", "@placeholders\nhalf : 0.5\n@parameters")),
        "model.drn:3: placeholder name 'half' must start with '$'"
    );
    assert_eq!(
        err(&base_with("@parameters", "@placeholders\n$h 0.5\n@parameters")),
        "model.drn:3: expected '$NAME : VALUE' in '@placeholders', found '$h 0.5'"
    );
    assert_eq!(
        err(&base_with("@parameters", "@placeholders\n$h : 1\n$h : 2\n@parameters")),
        "model.drn:4: placeholder '$h' defined twice"
    );
}

#[test]
fn error_no_initial_state() {
    assert_eq!(err(&base_with("init A", "A")), "model.drn: initial distribution: no state carries the label 'init'");
}

#[test]
fn error_no_goal_state() {
    let text = base_with("state 1 goal", "state 1 end");
    let e = parse(&text).unwrap_err();
    assert!(matches!(&e, Error::InFile { source, .. } if matches!(**source, Error::NoGoalLabel { .. })));
    assert_eq!(e.to_string(), "model.drn: no state carries the goal label 'goal'");
}

#[test]
fn error_goal_unreachable() {
    // State 0 only loops on itself; the goal (state 1) cannot be reached.
    let text = base_with("\t\t1 : 1\ns", "\t\t0 : 1\ns");
    let e = parse(&text).unwrap_err();
    assert!(matches!(&e, Error::InFile { source, .. } if matches!(**source, Error::GoalUnreachable(0))));
    assert_eq!(e.to_string(), "model.drn: no goal state is reachable from initial state 0");
}

#[test]
fn goal_state_actions_are_not_checked_beyond_syntax() {
    // The goal's self-loop sums to 0.5: ignored, since goal actions are dropped.
    let m =
        parse(&base_with("\t\t1 : 1\n", "\t\t1 : 1\n").replace("action 0 [0]\n\t\t1 : 1", "action 0 [0]\n\t\t1 : 0.5"))
            .unwrap();
    assert_eq!(m.num_choices(), 1);
    // But a target outside the model is still an error.
    let text = BASE.replace("action 0 [0]\n\t\t1 : 1", "action 0 [0]\n\t\t9 : 1");
    assert_eq!(err(&text), "model.drn:16: target state 9 is outside the model: @nr_states (line 7) declares 2 states");
}

// ---- properties ----

/// The expected label names of state `s` after a write -> read round trip: `init` only on initial states,
/// `goal` exactly on goal states (see `write_drn`).
fn expected_props(m: &Lcmdp, s: usize) -> Vec<String> {
    let sid = StateId::new(s);
    let mut v: Vec<String> =
        m.labels().state_props(sid).filter(|&p| p != "init" && p != "goal").map(str::to_string).collect();
    if m.initial().iter().any(|&(i, _)| i == sid) {
        v.push("init".into());
    }
    if m.is_goal(sid) {
        v.push("goal".into());
    }
    v.sort();
    v.dedup();
    v
}

fn assert_same_model(a: &Lcmdp, b: &Lcmdp) {
    assert_eq!(a.row_groups(), b.row_groups());
    assert_eq!(a.cost_names(), b.cost_names());
    assert_eq!(a.goal_mask(), b.goal_mask());
    for c in 0..a.num_choices() {
        let c = ChoiceId::new(c);
        assert_eq!(a.action_name(c), b.action_name(c));
        assert_eq!(a.successors(c), b.successors(c));
        for k in 0..a.cost_names().len() {
            assert_eq!(a.cost(c, CostId::new(k)).to_bits(), b.cost(c, CostId::new(k)).to_bits());
        }
    }
    let mut ia = a.initial().to_vec();
    ia.sort_by_key(|&(s, _)| s);
    assert_eq!(ia, b.initial());
    for s in 0..a.num_states() {
        assert_eq!(expected_props(a, s), props(b, s as u32), "labels of state {s}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 11), ..ProptestConfig::default() })]

    /// write -> parse gives back the same arrays (bit-identical numbers) on random valid models.
    #[test]
    fn round_trip(seed in any::<u64>()) {
        let model = common::model(seed);
        let text = to_drn_string(&model);
        let back = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_same_model(&model, &back);
        // Writing through io::Write gives the same text.
        let mut bytes = Vec::new();
        write_drn(&model, &mut bytes).unwrap();
        prop_assert_eq!(String::from_utf8(bytes).unwrap(), text);
    }
}

/// Snippets that the fuzz test splices into files: keywords, separators and edge-case numbers.
const SNIPPETS: [&str; 22] = [
    "state ",
    "action ",
    " : ",
    ":",
    "[",
    "]",
    "\"",
    "@model\n",
    "@type: MDP\n",
    "1/0",
    "-1",
    "NaN",
    "99999999999999999999",
    "4294967295",
    "\n",
    "$x",
    " init",
    " goal",
    "é",
    "\t\t",
    "@nr_states\n",
    "0",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 12), ..ProptestConfig::default() })]

    /// Random text never panics.
    #[test]
    fn random_text_never_panics(text in "[ -~\\n\\té]{0,300}") {
        let _ = parse(&text);
    }

    /// Mutated valid files never panic, and every error names the file.
    #[test]
    fn mutated_files_never_panic(
        seed in any::<u64>(),
        edits in prop::collection::vec((0usize..10_000, 0usize..20, 0..SNIPPETS.len()), 1..6),
    ) {
        let mut text = to_drn_string(&common::model(seed)).into_bytes();
        for (at, del, snip) in edits {
            let at = at % (text.len() + 1);
            let end = (at + del).min(text.len());
            text.splice(at..end, SNIPPETS[snip].bytes());
        }
        let text = String::from_utf8_lossy(&text).into_owned();
        if let Err(e) = parse(&text) {
            prop_assert!(e.to_string().starts_with("model.drn"), "{}", e);
        }
    }
}
