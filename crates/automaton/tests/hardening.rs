//! Hardening: huge repetition counts fail fast, and no parser panics on random or mutated input.

use std::time::{Duration, Instant};

use automaton::{Dfa, Error, MAX_REPETITION, ltl::Ltl};
use proptest::prelude::*;

/// A bound that only a hang or an exponential blowup exceeds (the machines are shared and slow in debug
/// builds: these checks are not speed measurements, which live in benches/).
const HANG: Duration = Duration::from_secs(20);

fn regex_err(pattern: &str) -> String {
    Dfa::from_regex(pattern, b"ABCD").unwrap_err().to_string()
}

#[test]
fn huge_repetition_counts_fail_fast_with_a_clear_error() {
    let cases = [
        ("A{100000}", "column 2: repetition count 100000 is more than the limit of 1000"),
        ("(A|B)A{2,100000}", "column 7: repetition count 100000 is more than the limit of 1000"),
        ("A{1001,}", "column 2: repetition count 1001 is more than the limit of 1000"),
        ("(A{100}B){11}", "column 3: nested repetition counts multiply to 1100, more than the limit of 1000"),
        ("((A{10}){10}){11}", "nested repetition counts multiply to 1100, more than the limit of 1000"),
    ];
    for (pattern, expected) in cases {
        let start = Instant::now();
        let e = regex_err(pattern);
        assert!(start.elapsed() < HANG, "{pattern}: {:?}", start.elapsed());
        assert!(e.starts_with(&format!("regex `{pattern}` does not parse: ")) && e.contains(expected), "{e}");
    }
    // At the limit, and side by side (not nested), counts are fine.
    assert!(Dfa::from_regex(&format!("A{{{MAX_REPETITION}}}"), b"AB").is_ok());
    assert!(Dfa::from_regex("A{1000}B{1000}(C{10}D){100}", b"ABCD").is_ok());
    // Stars and pluses are not counted repetitions.
    assert!(Dfa::from_regex("(((A*)+)?)*", b"AB").is_ok());
    // An automaton blowing up within the counts is still refused by the size limit.
    assert!(matches!(Dfa::from_regex("(A|B)*A(A|B){30}", b"AB"), Err(Error::Build { .. })));
}

#[test]
fn long_language_and_ltl_inputs_parse_fast() {
    let start = Instant::now();
    assert!(Dfa::from_language(&format!("A{}", "*".repeat(50_000)), b"AB").is_ok());
    assert!(Dfa::from_language(vec!["A"; 5_000].join("+").as_str(), b"AB").is_ok());
    let sets = [vec!["a".to_owned()], vec!["b".to_owned()]];
    assert!(Dfa::from_ltl(&vec!["a"; 300].join(" & "), &sets).is_ok());
    assert!(Dfa::from_ltl(&vec!["a"; 300].join(" | "), &sets).is_ok());
    assert!(Dfa::from_ltl(&vec!["a"; 300].join(" U "), &sets).is_ok());
    assert!(start.elapsed() < HANG, "{:?}", start.elapsed());
    let e = Ltl::parse("F & A").unwrap_err().to_string();
    assert!(e.contains("'F' is an operator; a proposition named F must be quoted as \"F\""), "{e}");
    let e = Ltl::parse("A U F").unwrap_err().to_string();
    assert!(e.contains("'F' is an operator; a proposition named F must be quoted as \"F\""), "{e}");
    let sets = [vec!["F".to_owned()], vec!["A".to_owned()]];
    assert!(Dfa::from_ltl("\"F\" & A | A U \"F\"", &sets).is_ok());
}

/// A valid input with a few random edits: deletions, insertions and replacements at random places.
fn mutated(seeds: &'static [&'static str], alphabet: &'static str) -> impl Strategy<Value = String> {
    let chars: Vec<char> = alphabet.chars().collect();
    (
        prop::sample::select(seeds),
        prop::collection::vec((any::<prop::sample::Index>(), 0u8..3, prop::sample::select(chars)), 0..8),
    )
        .prop_map(|(seed, edits)| {
            let mut s: Vec<char> = seed.chars().collect();
            for (at, kind, c) in edits {
                let i = at.index(s.len() + 1);
                match kind {
                    0 if i < s.len() => {
                        s.remove(i);
                    }
                    1 if i < s.len() => s[i] = c,
                    _ => s.insert(i, c),
                }
            }
            s.into_iter().collect()
        })
}

const REGEX_SEEDS: &[&str] = &["(A|B|C)*D(D|C)*", "A+B?C{2,3}", "[A-C]*D", "(?i)a(b|c)*", "A{3}(B|C){2,}D", "((A))"];
const LANGUAGE_SEEDS: &[&str] = &["(A+B+C)*D(D+C)*", "A B* + C", "ε+A", "∅*", "((A+B)*C)*"];
const NAMED_SEEDS: &[&str] =
    &["({p1}|\"all d\")*{goal}", "(?:.*{p1})+.{2,3}", "({p1}+A)*\"goal\"", "{goal}?A{1,}", "ε+{p1}∅"];
const LTL_SEEDS: &[&str] = &["F (A & F B)", "!c U goal", "(A | B | C) U (D & G (D | C))", "a -> X b W c", "\"F\" R a"];

/// Runs `f` and checks that it returned (it cannot panic: a panic fails the test) within a bound.
fn bounded<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    assert!(start.elapsed() < HANG, "{what}: took {:?}", start.elapsed());
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 8), ..ProptestConfig::default() })]

    #[test]
    fn regex_never_panics(text in prop_oneof![
        mutated(REGEX_SEEDS, "AB()|*+?{}[]-^$.\\,0123456789 ε"),
        prop::collection::vec(any::<u8>(), 0..64).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]) {
        let _ = bounded(&text, || Dfa::from_regex(&text, b"ABCD"));
    }

    #[test]
    fn language_never_panics(text in prop_oneof![
        mutated(LANGUAGE_SEEDS, "ABE()+*ε∅ |{"),
        prop::collection::vec(any::<u8>(), 0..256).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]) {
        let _ = bounded(&text, || Dfa::from_language(&text, b"ABCD"));
    }

    #[test]
    fn named_never_panics(text in prop_oneof![
        mutated(NAMED_SEEDS, "Ap1_{}\"()|+*?.,0123 ε∅[\\"),
        prop::collection::vec(any::<u8>(), 0..128).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ], regex in any::<bool>()) {
        let sets = [vec!["p1".to_owned(), "A".to_owned()], vec!["all d".to_owned(), "goal".to_owned()], vec![]];
        let syntax = if regex { automaton::SpecSyntax::Regex } else { automaton::SpecSyntax::Language };
        let _ = bounded(&text, || automaton::uses_names(syntax, &text));
        let _ = bounded(&text, || Dfa::from_named(syntax, &text, &sets));
    }

    #[test]
    fn ltl_never_panics(text in prop_oneof![
        mutated(LTL_SEEDS, "abAB()!&|->XFGUWR\" _"),
        prop::collection::vec(any::<u8>(), 0..256).prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
    ]) {
        let sets = [vec!["a".to_owned(), "A".to_owned()], vec!["b".to_owned(), "goal".to_owned()], vec![]];
        if let Ok(f) = bounded(&text, || Ltl::parse(&text)) {
            // Whatever parses prints back to a formula that parses to the same tree.
            let again = Ltl::parse(&f.to_string());
            prop_assert_eq!(again.as_ref(), Ok(&f));
        }
        let _ = bounded(&text, || Dfa::from_ltl(&text, &sets));
    }
}
