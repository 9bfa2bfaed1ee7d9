//! Tests of the LTL parser, normal form, co-safety check, evaluator and DFA construction. Expected DFAs are
//! derived by hand (the derivation is in the comment next to each); the property tests compare the DFA with
//! the direct recursive evaluator [`Ltl::holds`] on random words.

use proptest::prelude::*;

use super::*;
use crate::dfa::tests::check_invariants;
use crate::{Dfa, DfaState, Letter};

fn sets(letters: &[&[&str]]) -> Vec<Vec<String>> {
    letters.iter().map(|l| l.iter().map(|s| s.to_string()).collect()).collect()
}

fn table(dfa: &Dfa) -> Vec<u32> {
    dfa.transitions().iter().map(|q| q.as_u32()).collect()
}

fn parsed(text: &str) -> String {
    Ltl::parse(text).unwrap_or_else(|e| panic!("{text}: {e}")).to_string()
}

fn parse_err(text: &str) -> (usize, String) {
    match Ltl::parse(text) {
        Err(Error::Ltl { column, message, .. }) => (column, message),
        other => panic!("{text}: expected a parse error, got {other:?}"),
    }
}

#[test]
fn precedence_and_associativity() {
    // Prefix operators bind tightest, then U/W/R (right-assoc), then &, then |, then -> (right-assoc).
    assert_eq!(parsed("F a & b U c"), "(F a & (b U c))");
    assert_eq!(parsed("a | b & c"), "(a | (b & c))");
    assert_eq!(parsed("a & b | c & d"), "((a & b) | (c & d))");
    assert_eq!(parsed("a & b & c"), "((a & b) & c)");
    assert_eq!(parsed("a | b | c"), "((a | b) | c)");
    assert_eq!(parsed("a -> b -> c"), "(a -> (b -> c))");
    assert_eq!(parsed("a | b -> c & d"), "((a | b) -> (c & d))");
    assert_eq!(parsed("a U b U c"), "(a U (b U c))");
    assert_eq!(parsed("a U b W c R d"), "(a U (b W (c R d)))");
    assert_eq!(parsed("!a U b"), "(!a U b)");
    assert_eq!(parsed("! F a"), "!F a");
    assert_eq!(parsed("X X a U b"), "(X X a U b)");
    assert_eq!(parsed("G (a -> F b)"), "G (a -> F b)");
    assert_eq!(parsed("a && b || c"), "((a & b) | c)");
    assert_eq!(parsed("((a))"), "a");
    assert_eq!(parsed("true U false"), "(true U false)");
}

#[test]
fn keywords_and_propositions() {
    // Single capital letters other than X F G U W R are propositions (the paper's regions A..D).
    assert_eq!(
        Ltl::parse("A U D").unwrap(),
        Ltl::Until(Box::new(Ltl::Prop("A".into())), Box::new(Ltl::Prop("D".into())))
    );
    // A prefix operator needs whitespace or a parenthesis: `Fa` is one proposition, `F(a)` is F a.
    assert_eq!(Ltl::parse("Fa").unwrap(), Ltl::Prop("Fa".into()));
    assert_eq!(Ltl::parse("F(a)").unwrap(), Ltl::Eventually(Box::new(Ltl::Prop("a".into()))));
    assert_eq!(parsed("F!a"), "F !a");
    // Words that merely start with a keyword are propositions.
    assert_eq!(parsed("X_1 & trueish & Until & _g2"), "(((X_1 & trueish) & Until) & _g2)");
    assert_eq!(Ltl::parse("true").unwrap(), Ltl::True);
    assert_eq!(Ltl::parse(" false ").unwrap(), Ltl::False);
    assert_eq!(Ltl::parse("goal & F (A | b_2)").unwrap().props(), ["A", "b_2", "goal"]);
    assert_eq!(Ltl::parse("c & c U (a | c)").unwrap().props_in_order(), ["c", "a"]);
    assert!(is_proposition_name("A") && is_proposition_name("goal_1") && is_proposition_name("Fa"));
    assert!(!is_proposition_name("F") && !is_proposition_name("true") && !is_proposition_name("1a"));
    assert!(!is_proposition_name("") && !is_proposition_name("a-b"));
}

#[test]
fn parse_errors_give_the_column_and_what_was_expected() {
    let operand = "expected a proposition, `true`, `false`, `!`, `X`, `F`, `G` or `(`";
    assert_eq!(parse_err(""), (1, format!("{operand}, found the end of the formula")));
    let hint = "; 'F' is an operator; a proposition named F must be quoted as \"F\" (the operator letters are X, F, \
                G, U, W and R)";
    assert_eq!(parse_err("F"), (2, format!("{operand}, found the end of the formula{hint}")));
    let (col, msg) = parse_err("a U U b");
    assert!(col == 5 && msg.starts_with(&format!("{operand}, found `U`; 'U' is an operator")), "{msg}");
    assert_eq!(parse_err("& a"), (1, format!("{operand}, found `&`")));
    let (col, msg) = parse_err("a b");
    assert_eq!(col, 3);
    assert_eq!(
        msg,
        "expected a binary operator (`U`, `W`, `R`, `&`, `|`, `->`) or the end of the formula, found proposition `b`"
    );
    let (col, msg) = parse_err("(a & b");
    assert_eq!(
        (col, msg.as_str()),
        (7, "expected `)` to close the `(` at column 1, or a binary operator, found the end of the formula")
    );
    assert_eq!(parse_err("a )").0, 3);
    assert!(parse_err("a )").1.contains("unmatched `)`"));
    let (col, msg) = parse_err("a # b");
    assert_eq!(col, 3);
    assert!(msg.starts_with("unexpected character '#'"), "{msg}");
    assert_eq!(parse_err("a - b"), (3, "expected `->`, found a lone `-`".to_owned()));
    // Columns count characters, not bytes.
    assert_eq!(parse_err("é").0, 1);
    assert_eq!(parse_err("a & ∅").0, 5);
    // The whole message names the formula.
    let err = Ltl::parse("a b").unwrap_err().to_string();
    assert!(err.starts_with("ltl formula `a b` does not parse: column 3: expected a binary operator"), "{err}");
}

#[test]
fn nesting_is_limited_instead_of_overflowing_the_stack() {
    let deep = |n: usize| format!("{}a{}", "(".repeat(n), ")".repeat(n));
    assert!(Ltl::parse(&deep(200)).is_ok());
    assert!(parse_err(&deep(MAX_DEPTH + 1)).1.contains("nests more than 256"));
    assert!(parse_err(&format!("{}a", "!".repeat(300))).1.contains("nests more than 256"));
    // Flat chains of binary operators are no nesting: they parse iteratively.
    for op in [" & ", " | ", " U ", " W ", " R ", " -> ", " && "] {
        let f = Ltl::parse(&vec!["a"; 300].join(op)).unwrap_or_else(|e| panic!("{op}: {e}"));
        // The balanced associative chains round-trip through their (fully parenthesised) printed form.
        if matches!(op, " & " | " | " | " && ") {
            assert_eq!(Ltl::parse(&f.to_string()).unwrap(), f, "{op}");
        }
    }
    // Long associative chains are balanced: 100000 terms, a tree of height about 17.
    let big = Ltl::parse(&vec!["a"; 100_000].join(" & ")).unwrap();
    assert!(big.holds(&[["a"]], 0));
    // Right-associative chains are genuinely as high as they are long, up to MAX_HEIGHT.
    let e = parse_err(&vec!["a"; MAX_HEIGHT + 1].join(" U ")).1;
    assert!(e.contains("syntax tree is more than 1024 levels high"), "{e}");
    assert!(Ltl::parse(&vec!["a"; MAX_HEIGHT].join(" U ")).is_ok());
    // Nesting inside a flat chain still counts.
    let nested = format!("{}a{}", "(a & ".repeat(300), ")".repeat(300));
    assert!(parse_err(&nested).1.contains("nests more than 256"));
}

#[test]
fn long_flat_chains_build_dfas() {
    let alphabet = [vec!["a".to_owned()], vec!["b".to_owned()]];
    for op in [" & ", " | ", " U "] {
        let dfa = Dfa::from_ltl(&vec!["a"; 300].join(op), &alphabet).unwrap();
        assert_eq!(dfa, Dfa::from_ltl("a", &alphabet).unwrap(), "{op}");
    }
    // A chain as high as allowed still builds on a test thread's stack.
    let dfa = Dfa::from_ltl(&vec!["a"; MAX_HEIGHT - 1].join(" U ").replace("a U a U", "b U a U"), &alphabet);
    assert!(dfa.is_ok(), "{dfa:?}");
}

#[test]
fn operator_letters_as_propositions_get_a_hint_and_can_be_quoted() {
    let hint = |c: char| format!("'{c}' is an operator; a proposition named {c} must be quoted as \"{c}\"");
    for (text, c) in [("F & A", 'F'), ("A U F", 'F'), ("A & U", 'U'), ("G", 'G'), ("(X) & A", 'X'), ("W | A", 'W')] {
        let e = parse_err(text).1;
        assert!(e.contains(&hint(c)) && e.contains("X, F, G, U, W and R"), "{text}: {e}");
    }
    // No hint when the operator is plainly an operator.
    assert!(!parse_err("a U").1.contains("quoted"));
    // Quoted names are propositions, whatever they spell.
    let f = Ltl::parse("\"F\" & F A").unwrap();
    assert_eq!(
        f,
        Ltl::And(Box::new(Ltl::Prop("F".into())), Box::new(Ltl::Eventually(Box::new(Ltl::Prop("A".into())))))
    );
    assert_eq!(f.to_string(), "(\"F\" & F A)");
    assert_eq!(Ltl::parse(&f.to_string()).unwrap(), f);
    assert_eq!(Ltl::parse("\"a b\" U \"true\"").unwrap().props(), ["a b", "true"]);
    let alphabet = [vec!["F".to_owned()], vec!["A".to_owned()]];
    let dfa = Dfa::from_ltl("\"F\" U A", &alphabet).unwrap();
    let (f_, a) = (Letter::new(0), Letter::new(1));
    assert!(dfa.accepts(&[f_, f_, a]) && !dfa.accepts(&[f_]));
    assert!(parse_err("\"F").1.contains("unterminated quoted proposition"));
    assert!(parse_err("\"\" & a").1.contains("empty quoted proposition"));
}

#[test]
fn holds_follows_the_ltlf_definitions() {
    // By hand on w = {a} {} {b,c}: positions 0, 1, 2.
    let w: [&[&str]; 3] = [&["a"], &[], &["b", "c"]];
    let at = |f: &str, i: usize| Ltl::parse(f).unwrap().holds(&w, i);
    assert!(at("a", 0) && !at("a", 1) && at("b & c", 2));
    assert!(at("X !a", 0) && at("X X b", 0) && !at("X X X true", 0));
    // X is false at the last position, whatever its operand; its negation (weak next) is true there.
    assert!(!at("X true", 2) && at("!X false", 2));
    // G at the last position is the operand there.
    assert!(at("G b", 2) && !at("G b", 1) && at("G true", 0));
    assert!(at("F c", 0) && !at("F a", 1));
    assert!(at("F (a & F b)", 0) && !at("F (b & F a)", 0));
    // a U b: b at 2, but a fails at 1.  !b U c: c at 2, !b at 0 and 1.
    assert!(!at("a U b", 0) && at("!b U c", 0) && at("a U a", 0) && !at("a U false", 0));
    // a W b: neither until nor always.  !b W false = G !b: false (b at 2); !c W false at 0 = G !c false.
    assert!(!at("a W b", 0) && at("!b W c", 0) && !at("!b W false", 0) && at("true W false", 0));
    // c R !a: !a must hold up to and including the first c (position 2) or forever: fails at 0 (a).
    assert!(!at("c R !a", 0) && at("c R !a", 1) && at("false R !a", 1) && !at("false R !b", 1));
    assert!(at("a -> X !a", 0) && at("b -> false", 0) && !at("a -> false", 0));
    // Positions beyond the word hold nothing.
    assert!(!at("true", 3) && !Ltl::True.holds::<&[&str], &str>(&[], 0));
    // The evaluator accepts owned words too.
    assert!(Ltl::parse("F c").unwrap().holds(&sets(&w), 0));
}

#[test]
fn negation_normal_form_and_cosafety() {
    let nnf = |f: &str| Ltl::parse(f).unwrap().nnf().to_string();
    assert_eq!(nnf("!(a & !b)"), "(!a | b)");
    assert_eq!(nnf("!F a"), "G !a");
    assert_eq!(nnf("!G !a"), "F a");
    assert_eq!(nnf("!(a U b)"), "(!a R !b)");
    assert_eq!(nnf("!(a R b)"), "(!a U !b)");
    assert_eq!(nnf("a -> b"), "(!a | b)");
    assert_eq!(nnf("!(a -> b)"), "(a & !b)");
    assert_eq!(nnf("!!a"), "a");
    assert_eq!(nnf("!true"), "false");
    // Weak next displays as its definition, strong release likewise.
    assert_eq!(nnf("!X a"), "!X !!a");
    assert_eq!(Ltl::parse("!X a").unwrap().nnf(), Ltl::WeakNext(Box::new(Ltl::Not(Box::new(Ltl::Prop("a".into()))))));
    assert_eq!(nnf("!(a W b)"), "(!b U (!a & !b))");

    let cosafe = |f: &str| Ltl::parse(f).unwrap().is_syntactically_cosafe();
    for f in ["F (a & F b)", "!c U g", "F a & F b & F c", "X a", "!G !a", "a -> F b", "!(a W b)", "true", "!a"] {
        assert!(cosafe(f), "{f} is co-safe");
    }
    for f in ["G a", "a W b", "a R b", "!X a", "!F a", "F a -> b", "!(a U b)", "F G a"] {
        assert!(!cosafe(f), "{f} is not co-safe");
    }
}

#[test]
fn sequencing_f_a_then_f_b() {
    // By hand over {a}, {b}, {}: q0 = waiting for a (a -> q1; b, {} stay); q1 = a seen, waiting for b
    // (b -> q2; a, {} stay); q2 = done, accepting and absorbing. BFS ids 0, 1, 2; no dead state.
    let dfa = Dfa::from_ltl("F(a & F b)", &sets(&[&["a"], &["b"], &[]])).unwrap();
    assert_eq!(table(&dfa), [1, 0, 0, 1, 2, 1, 2, 2, 2]);
    assert_eq!(dfa.accepting(), [false, false, true]);
    assert_eq!(dfa.dead(), None);
    check_invariants(&dfa);
    // Over all subsets {}, {a}, {b}, {a,b}: {a,b} from q0 completes both at once (b at the same position).
    let dfa = Dfa::from_ltl("F(a & F b)", &sets(&[&[], &["a"], &["b"], &["a", "b"]])).unwrap();
    assert_eq!(table(&dfa), [0, 1, 0, 2, 1, 1, 2, 2, 2, 2, 2, 2]);
    assert_eq!(dfa.accepting(), [false, false, true]);
}

#[test]
fn avoidance_not_c_until_g() {
    // By hand over {c}, {g}, {}, {c,g}: q0 waiting (c -> dead, g -> done, {} stays, {c,g} -> done since g
    // holds at once); BFS finds the dead state (id 1) by c before done (id 2) by g.
    let dfa = Dfa::from_ltl("!c U g", &sets(&[&["c"], &["g"], &[], &["c", "g"]])).unwrap();
    assert_eq!(table(&dfa), [1, 2, 0, 2, 1, 1, 1, 1, 2, 2, 2, 2]);
    assert_eq!(dfa.accepting(), [false, false, true]);
    assert_eq!(dfa.dead(), Some(DfaState::new(1)));
    check_invariants(&dfa);
}

#[test]
fn coverage_of_three_regions_has_eight_states() {
    // By hand over {a}, {b}, {c}, {}: a state is the subset of {a, b, c} seen so far, 2^3 = 8, all
    // distinguishable (the missing regions differ), only {a,b,c} accepting, no dead state. BFS order:
    // {} 0, {a} 1, {b} 2, {c} 3, {a,b} 4, {a,c} 5, {b,c} 6, {a,b,c} 7.
    let dfa = Dfa::from_ltl("F a & F b & F c", &sets(&[&["a"], &["b"], &["c"], &[]])).unwrap();
    #[rustfmt::skip]
    let expected = [
        1, 2, 3, 0,
        1, 4, 5, 1,
        4, 2, 6, 2,
        5, 6, 3, 3,
        4, 4, 7, 4,
        5, 7, 5, 5,
        7, 6, 6, 6,
        7, 7, 7, 7,
    ];
    assert_eq!(table(&dfa), expected);
    assert_eq!(dfa.accepting(), [false, false, false, false, false, false, false, true]);
    assert_eq!(dfa.dead(), None);
    check_invariants(&dfa);
}

#[test]
fn the_paper_spec_in_ltl_is_the_regex_dfa() {
    // (A|B|C)*D(D|C)* on a word with one region per position: some j with D, only A/B/C before, and only
    // C/D from j to the end (G at the last position is fine under LTLf).
    let ltl = Dfa::from_ltl("(A | B | C) U (D & G (D | C))", &sets(&[&["A"], &["B"], &["C"], &["D"]])).unwrap();
    let regex = Dfa::from_regex("(A|B|C)*D(D|C)*", b"ABCD").unwrap();
    assert_eq!(ltl.num_states(), 3);
    assert_eq!(ltl.transitions(), regex.transitions());
    assert_eq!(ltl.accepting(), regex.accepting());
    assert_eq!(ltl.dead(), regex.dead());
    // The same language with a goal proposition on the goal letter (D, here also carrying `goal`): the
    // alphabet's sets differ, the table does not.
    let ltl = Dfa::from_ltl("(A | B | C) U (D & G (D | C))", &sets(&[&["A"], &["B"], &["C"], &["D", "goal"]])).unwrap();
    assert_eq!(ltl.transitions(), regex.transitions());
}

#[test]
fn small_formulas_with_hand_derived_tables() {
    let ab = sets(&[&["a"], &[]]);
    let dfa = |f: &str| {
        let d = Dfa::from_ltl(f, &ab).unwrap();
        check_invariants(&d);
        (table(&d), d.accepting().to_vec(), d.dead())
    };
    // G a: q0 (initial, the empty word fails) a -> q1 accepting (a stays, {} -> dead), {} -> dead.
    assert_eq!(dfa("G a"), (vec![1, 2, 1, 2, 2, 2], vec![false, true, false], Some(DfaState::new(2))));
    // X a: q0 -> q1 on anything; q1: a -> q2 (accepting, absorbing), {} -> dead.
    assert_eq!(dfa("X a"), (vec![1, 1, 2, 3, 2, 2, 3, 3], vec![false, false, true, false], Some(DfaState::new(3))));
    // !X true: words of length exactly 1. q0 -> q1 accepting -> dead.
    assert_eq!(dfa("!X true"), (vec![1, 1, 2, 2, 2, 2], vec![false, true, false], Some(DfaState::new(2))));
    // true: every non-empty word. false: nothing, one dead state.
    assert_eq!(dfa("true"), (vec![1, 1, 1, 1], vec![false, true], None));
    assert_eq!(dfa("false"), (vec![0, 0], vec![false], Some(DfaState::new(0))));
    // a W false = G a, and a R a = a at the first position... a R a: a holds at 0 (then released).
    assert_eq!(dfa("a W false"), dfa("G a"));
    assert_eq!(dfa("a R a"), dfa("a"));
    // a: q0 a -> q1 accepting absorbing, {} -> dead.
    assert_eq!(dfa("a"), (vec![1, 2, 1, 1, 2, 2], vec![false, true, false], Some(DfaState::new(2))));
    // `true` and `false` need no proposition, even over an alphabet that has none.
    assert_eq!(Dfa::from_ltl("true", &sets(&[&[]])).unwrap().num_states(), 2);
}

#[test]
fn repeated_and_permuted_letters_share_columns() {
    // {b,a} is {a,b}; repeated names inside a set do not matter; propositions the formula does not name do
    // not separate letters.
    let dfa = Dfa::from_ltl("F (a & b)", &sets(&[&["a", "b"], &["b", "a", "a"], &["a"], &["a", "z"]])).unwrap();
    let t = table(&dfa);
    for q in 0..dfa.num_states() {
        assert_eq!(t[q * 4], t[q * 4 + 1]);
        assert_eq!(t[q * 4 + 2], t[q * 4 + 3]);
    }
    assert_eq!(dfa.num_states(), 2);
    assert_eq!(dfa.letter_with_props(&["b", "a"]), Some(Letter::new(0)));
    assert_eq!(dfa.letter_with_props(&["z", "a"]), Some(Letter::new(3)));
    assert_eq!(dfa.letter_with_props::<&str>(&[]), None);
    assert_eq!(dfa.letter_props(Letter::new(1)), Some(&["a".to_owned(), "b".to_owned()][..]));
    assert_eq!(dfa.letter_props(Letter::new(4)), None);
    assert!(dfa.is_ltl());
    assert_eq!(dfa.alphabet(), b"????");
    assert_eq!(dfa.letter(b'?'), None);
    // Regex DFAs have no proposition sets.
    let regex = Dfa::from_regex("A*", b"AB").unwrap();
    assert!(
        !regex.is_ltl() && regex.letter_props(Letter::new(0)).is_none() && regex.letter_with_props(&["A"]).is_none()
    );
}

#[test]
fn ltl_dfa_display_names_the_sets() {
    let dfa = Dfa::from_ltl("!c U g", &sets(&[&["c"], &["g"], &[]])).unwrap();
    let expected = "state  {c}  {g}   {}\n-> 0     1    2    0\n   1     1    1    1  dead\n  *2     2    2    2";
    assert_eq!(dfa.to_string(), expected);
    assert!(format!("{dfa:?}").contains("alphabet: \"{c} {g} {}\""));
}

#[test]
fn errors_name_the_proposition_and_the_model() {
    let alphabet = sets(&[&["A"], &["B"], &["goal", "A"]]);
    let err = Dfa::from_ltl("F c", &alphabet).unwrap_err().to_string();
    assert_eq!(err, "the spec names proposition 'c', which no state carries (propositions in the model: A, B, goal)");
    let err = Dfa::from_ltl("Fgoal", &alphabet).unwrap_err().to_string();
    assert!(err.ends_with("; `Fgoal` is one proposition name: write `F goal` or `F(goal)` for the operator"), "{err}");
    let err = Dfa::from_ltl("a", &sets(&[&[]])).unwrap_err().to_string();
    assert!(err.ends_with("(propositions in the model: none)"), "{err}");
    assert_eq!(Dfa::from_ltl("true", &[]).unwrap_err(), Error::NoPropSets);
    assert!(matches!(Dfa::from_ltl("F (", &alphabet), Err(Error::Ltl { column: 4, .. })));
}

#[test]
fn a_formula_beyond_the_state_limit_is_an_error() {
    // F (a & X^k !X true) says "a at the (k+1)-th position from the end", the language of the regex
    // (a|b)*a(a|b){k}, whose minimal DFA remembers the last k+1 letters: 2^(k+1) states. k = 16 gives 2^17,
    // more than LTL_STATE_LIMIT = 2^16.
    let formula = format!("F (a & {}!X true)", "X ".repeat(16));
    let err = Dfa::from_ltl(&formula, &sets(&[&["a"], &[]])).unwrap_err();
    assert!(matches!(&err, Error::Build { message, .. } if message.contains("65536 states")), "{err}");
    // k = 9 is fine: 2^10 states.
    let formula = format!("F (a & {}!X true)", "X ".repeat(9));
    assert_eq!(Dfa::from_ltl(&formula, &sets(&[&["a"], &[]])).unwrap().num_states(), 1 << 10);
}

/// Random formulas of depth at most `depth` over the propositions a, b, c, every operator included.
fn formula(depth: u32) -> impl Strategy<Value = Ltl> {
    let leaf = prop_oneof![
        1 => Just(Ltl::True),
        1 => Just(Ltl::False),
        6 => prop::sample::select(vec!["a", "b", "c"]).prop_map(|p| Ltl::Prop(p.to_owned())),
    ];
    leaf.prop_recursive(depth, 64, 2, |inner| {
        let b = |f: Ltl| Box::new(f);
        prop_oneof![
            inner.clone().prop_map(move |f| Ltl::Not(b(f))),
            inner.clone().prop_map(move |f| Ltl::Next(b(f))),
            inner.clone().prop_map(move |f| Ltl::WeakNext(b(f))),
            inner.clone().prop_map(move |f| Ltl::Eventually(b(f))),
            inner.clone().prop_map(move |f| Ltl::Always(b(f))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::And(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Or(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Implies(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Until(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::WeakUntil(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Release(b(x), b(y))),
            (inner.clone(), inner).prop_map(move |(x, y)| Ltl::StrongRelease(b(x), b(y))),
        ]
    })
}

/// Random formulas of the syntactically co-safe fragment (in negation normal form already).
fn cosafe_formula(depth: u32) -> impl Strategy<Value = Ltl> {
    let leaf = prop_oneof![
        1 => Just(Ltl::True),
        1 => Just(Ltl::False),
        4 => prop::sample::select(vec!["a", "b", "c"]).prop_map(|p| Ltl::Prop(p.to_owned())),
        2 => prop::sample::select(vec!["a", "b", "c"]).prop_map(|p| Ltl::Not(Box::new(Ltl::Prop(p.to_owned())))),
    ];
    leaf.prop_recursive(depth, 64, 2, |inner| {
        let b = |f: Ltl| Box::new(f);
        prop_oneof![
            inner.clone().prop_map(move |f| Ltl::Next(b(f))),
            inner.clone().prop_map(move |f| Ltl::Eventually(b(f))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::And(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Or(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Until(b(x), b(y))),
            (inner.clone(), inner).prop_map(move |(x, y)| Ltl::StrongRelease(b(x), b(y))),
        ]
    })
}

/// Whether the formula uses only operators with surface syntax (so its Display parses back to it).
fn has_syntax(f: &Ltl) -> bool {
    match f {
        Ltl::True | Ltl::False | Ltl::Prop(_) => true,
        Ltl::WeakNext(_) | Ltl::StrongRelease(..) => false,
        Ltl::Not(a) | Ltl::Next(a) | Ltl::Eventually(a) | Ltl::Always(a) => has_syntax(a),
        Ltl::And(a, b)
        | Ltl::Or(a, b)
        | Ltl::Implies(a, b)
        | Ltl::Until(a, b)
        | Ltl::WeakUntil(a, b)
        | Ltl::Release(a, b) => has_syntax(a) && has_syntax(b),
    }
}

/// Whether `!` applies only to propositions and there is no `->`.
fn is_nnf(f: &Ltl) -> bool {
    match f {
        Ltl::True | Ltl::False | Ltl::Prop(_) => true,
        Ltl::Not(a) => matches!(**a, Ltl::Prop(_)),
        Ltl::Implies(..) => false,
        Ltl::Next(a) | Ltl::WeakNext(a) | Ltl::Eventually(a) | Ltl::Always(a) => is_nnf(a),
        Ltl::And(a, b)
        | Ltl::Or(a, b)
        | Ltl::Until(a, b)
        | Ltl::WeakUntil(a, b)
        | Ltl::Release(a, b)
        | Ltl::StrongRelease(a, b) => is_nnf(a) && is_nnf(b),
    }
}

/// The proposition set of a subset mask of {a, b, c}.
fn subset(mask: u8) -> Vec<String> {
    ["a", "b", "c"].iter().enumerate().filter(|(i, _)| mask >> i & 1 == 1).map(|(_, p)| p.to_string()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 6), ..ProptestConfig::default() })]

    /// The DFA accepts every prefix of a random word exactly when the direct evaluator says the formula holds
    /// at position 0 of that prefix; and the DFA is complete, BFS-numbered, minimal, with the right dead state.
    #[test]
    fn dfa_acceptance_equals_the_direct_evaluator(
        f in formula(4),
        masks in prop::collection::vec(0u8..8, 1..6),
        word in prop::collection::vec(any::<prop::sample::Index>(), 1..=8),
    ) {
        // The full set {a,b,c} is always a letter, so every proposition occurs in the model.
        let mut alphabet: Vec<Vec<String>> = masks.iter().map(|&m| subset(m)).collect();
        alphabet.push(subset(7));
        let dfa = Dfa::from_formula(&f, &alphabet).unwrap();
        check_invariants(&dfa);
        let letters: Vec<Letter> = word.iter().map(|i| Letter::new(i.index(alphabet.len()))).collect();
        let labels: Vec<&Vec<String>> = letters.iter().map(|a| &alphabet[a.as_usize()]).collect();
        prop_assert!(!dfa.is_accepting(dfa.initial()), "the empty word is accepted by {}", f);
        let mut q = dfa.initial();
        for t in 0..letters.len() {
            q = dfa.next(q, letters[t]);
            prop_assert_eq!(dfa.is_accepting(q), f.holds(&labels[..=t], 0), "{} on {:?}", f, &labels[..=t]);
        }
    }

    /// A syntactically co-safe formula's language is closed under extension on finite words (every operator
    /// of the fragment, once satisfied, stays satisfied), so its minimal DFA has at most one accepting state,
    /// and that state is absorbing.
    #[test]
    fn cosafe_formulas_have_one_absorbing_accepting_state(f in cosafe_formula(4)) {
        prop_assert!(f.is_syntactically_cosafe(), "{}", f);
        let dfa = Dfa::from_formula(&f, &(0..8).map(subset).collect::<Vec<_>>()).unwrap();
        let acc: Vec<usize> = (0..dfa.num_states()).filter(|&q| dfa.accepting()[q]).collect();
        prop_assert!(acc.len() <= 1, "{}: {:?}", f, dfa);
        for &q in &acc {
            prop_assert!((0..8).all(|a| dfa.next(DfaState::new(q), Letter::from_u32(a)) == DfaState::new(q)), "{}: {:?}", f, dfa);
        }
    }

    /// The negation normal form negates only propositions and holds exactly where the formula holds; the
    /// negation of the formula holds exactly where it does not.
    #[test]
    fn nnf_is_equivalent(f in formula(4), word in prop::collection::vec(0u8..8, 1..=7)) {
        let g = f.nnf();
        prop_assert!(is_nnf(&g), "{}", g);
        let not = Ltl::Not(Box::new(f.clone())).nnf();
        let w: Vec<Vec<String>> = word.iter().map(|&m| subset(m)).collect();
        for i in 0..w.len() {
            prop_assert_eq!(g.holds(&w, i), f.holds(&w, i), "{} vs {} at {} on {:?}", f, g, i, &w);
            prop_assert_eq!(not.holds(&w, i), !f.holds(&w, i), "{} at {} on {:?}", not, i, &w);
        }
    }

    /// Printing a formula (of the operators with syntax) and parsing it back gives the same tree.
    #[test]
    fn display_round_trips(f in formula(5)) {
        prop_assume!(has_syntax(&f));
        let text = f.to_string();
        prop_assert_eq!(Ltl::parse(&text).unwrap(), f, "{}", text);
    }

    /// The parser never panics on arbitrary text.
    #[test]
    fn parse_never_panics(text in "[ a-cXFGUWR!&|()>-]{0,30}") {
        let _ = Ltl::parse(&text);
    }
}
