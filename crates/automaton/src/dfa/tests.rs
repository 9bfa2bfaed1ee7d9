//! Tests of the DFA construction. Expected tables are derived by hand (the derivation is in the comment next
//! to each); the property tests compare against independent matchers and an independent minimality check.

use std::collections::HashMap;

use proptest::prelude::*;

use super::*;

fn table(dfa: &Dfa) -> Vec<u32> {
    dfa.transitions().iter().map(|q| q.as_u32()).collect()
}

fn word(dfa: &Dfa, text: &str) -> Vec<Letter> {
    dfa.word(text).expect("word over the alphabet")
}

#[test]
fn paper_spec_in_both_syntaxes_is_the_three_state_dfa() {
    // By hand: q0 = "no D yet" (A, B, C stay, D -> q1); q1 accepting (C, D stay; A, B -> dead); dead.
    // BFS from q0 over A, B, C, D discovers q1 by D, then the dead state from q1 by A: ids 0, 1, 2.
    let lang = Dfa::from_language("(A+B+C)*D(D+C)*", b"ABCD").unwrap();
    let regex = Dfa::from_regex("(A|B|C)*D(D|C)*", b"ABCD").unwrap();
    assert_eq!(lang, regex);
    assert_eq!(lang.num_states(), 3);
    assert_eq!(lang.num_letters(), 4);
    assert_eq!(lang.alphabet(), b"ABCD");
    assert_eq!(table(&lang), [0, 0, 0, 1, 2, 2, 1, 1, 2, 2, 2, 2]);
    assert_eq!(lang.accepting(), [false, true, false]);
    assert_eq!(lang.initial(), DfaState::new(0));
    assert_eq!(lang.dead(), Some(DfaState::new(2)));
    assert!(lang.accepts(&word(&lang, "ABCDCD")) && lang.accepts(&word(&lang, "D")));
    assert!(!lang.accepts(&word(&lang, "DA")) && !lang.accepts(&word(&lang, "ABC")) && !lang.accepts(&[]));
    assert_eq!(Dfa::parse(SpecSyntax::Language, "( A + B + C ) * D ( D + C ) *", b"ABCD").unwrap(), lang);
}

#[test]
fn plus_is_one_or_more_in_a_regex_and_an_error_in_the_language_form() {
    // By hand, A+ over AB: q0 (A -> q1, B -> dead), q1 accepting (A stays, B -> dead), dead.
    let dfa = Dfa::parse(SpecSyntax::Regex, "A+", b"AB").unwrap();
    assert_eq!(table(&dfa), [1, 2, 1, 2, 2, 2]);
    assert_eq!(dfa.accepting(), [false, true, false]);
    assert_eq!(dfa.dead(), Some(DfaState::new(2)));
    let err = Dfa::parse(SpecSyntax::Language, "A+", b"AB").unwrap_err();
    assert!(matches!(err, Error::Language { column: 3, .. }), "{err}");
    // A+B is a union in the language form: exactly the words "A" and "B".
    let union = Dfa::from_language("A+B", b"AB").unwrap();
    assert_eq!(union, Dfa::from_regex("A|B", b"AB").unwrap());
    assert!(
        union.accepts(&[Letter::new(0)])
            && union.accepts(&[Letter::new(1)])
            && !union.accepts(&[Letter::new(0), Letter::new(1)])
    );
}

#[test]
fn small_dfas_with_hand_derived_sizes() {
    // A* over AB: q0 accepting (A stays, B -> dead) and the dead state.
    let d = Dfa::from_regex("A*", b"AB").unwrap();
    assert_eq!(
        (table(&d), d.accepting().to_vec(), d.dead()),
        (vec![0, 1, 1, 1], vec![true, false], Some(DfaState::new(1)))
    );
    // (AB)* over AB: q0 accepting (A -> q1, B -> dead), q1 (A -> dead, B -> q0), dead.
    let d = Dfa::from_regex("(AB)*", b"AB").unwrap();
    assert_eq!(
        (table(&d), d.accepting().to_vec(), d.dead()),
        (vec![1, 2, 2, 0, 2, 2], vec![true, false, false], Some(DfaState::new(2)))
    );
    assert_eq!(Dfa::from_language("(AB)*", b"AB").unwrap(), d);
    // .* accepts everything: one accepting state, no dead state.
    let d = Dfa::from_regex(".*", b"ABCD").unwrap();
    assert_eq!((table(&d), d.accepting().to_vec(), d.dead()), (vec![0; 4], vec![true], None));
    // (A|B)* over AB is also everything; so is [A-Z]*.
    assert_eq!(Dfa::from_regex("(A|B)*", b"AB").unwrap().num_states(), 1);
    assert_eq!(Dfa::from_regex("[A-Z]*", b"AB").unwrap().dead(), None);
    // Specs that accept nothing: ^ after a letter never matches, an empty class fails, ∅ is the empty
    // language. One state, the dead one.
    for d in [
        Dfa::from_regex("A^", b"AB").unwrap(),
        Dfa::from_regex(r"[^\x00-\xFF]", b"AB").unwrap(),
        Dfa::from_language("∅", b"AB").unwrap(),
        Dfa::from_language("∅A*", b"AB").unwrap(),
    ] {
        assert_eq!((table(&d), d.accepting().to_vec(), d.dead()), (vec![0, 0], vec![false], Some(DfaState::new(0))));
    }
    // The empty pattern matches only the empty word: q0 accepting, every letter -> dead.
    let d = Dfa::from_regex("", b"AB").unwrap();
    assert_eq!(
        (table(&d), d.accepting().to_vec(), d.dead()),
        (vec![1, 1, 1, 1], vec![true, false], Some(DfaState::new(1)))
    );
    assert_eq!(Dfa::from_language("ε", b"AB").unwrap(), d);
    // (ε + A)B: the words B and AB. q0 (A -> q1, B -> q2), q1 (A -> dead, B -> q2), q2 accepting (-> dead), dead.
    let d = Dfa::from_language("(ε+A)B", b"AB").unwrap();
    assert_eq!(table(&d), [1, 2, 3, 2, 3, 3, 3, 3]);
    assert_eq!(d.accepting(), [false, false, true, false]);
    assert_eq!(d, Dfa::from_regex("A?B", b"AB").unwrap());
    // (A|B)*A(A|B): the second-to-last letter is A. The classic 4 states (last two letters: BB, BA, AA, AB),
    // with AA and AB accepting and no dead state. BFS over A, B: {BB}=0 -A-> {BA}=1 -A-> {AA}=2, 1 -B-> {AB}=3.
    let d = Dfa::from_regex("(A|B)*A(A|B)", b"AB").unwrap();
    assert_eq!(table(&d), [1, 0, 2, 3, 2, 3, 1, 0]);
    assert_eq!((d.accepting().to_vec(), d.dead()), (vec![false, false, true, true], None));
}

#[test]
fn restricting_the_alphabet_merges_states() {
    // A[B-C]*|BB* over ABC: after A the rest is [BC]*, after B it is B*; C tells them apart, so 4 states:
    // q0 (A -> q1, B -> q2, C -> dead=3), q1 accepting (A -> dead, B, C -> q1), q2 accepting (B -> q2, else dead).
    let abc = Dfa::from_regex("A[B-C]*|BB*", b"ABC").unwrap();
    assert_eq!(table(&abc), [1, 2, 3, 3, 1, 1, 3, 2, 3, 3, 3, 3]);
    // Over AB alone, both continuations are B*: q0 (A, B -> q1), q1 accepting (A -> dead, B stays), dead.
    let ab = Dfa::from_regex("A[B-C]*|BB*", b"AB").unwrap();
    assert_eq!(table(&ab), [1, 1, 2, 1, 2, 2]);
    assert_eq!(ab.accepting(), [false, true, false]);
}

#[test]
fn repeated_letters_behave_like_the_first_occurrence() {
    // Alphabet [A, B, A]: Letter::new(2) is A again; (AB)* has the table of the AB case with column 0 repeated.
    let aba = Dfa::from_regex("(AB)*", b"ABA").unwrap();
    let ab = Dfa::from_regex("(AB)*", b"AB").unwrap();
    assert_eq!(aba.num_states(), ab.num_states());
    assert_eq!(table(&aba), [1, 2, 1, 2, 0, 2, 2, 2, 2]);
    assert!(aba.accepts(&[Letter::new(2), Letter::new(1), Letter::new(0), Letter::new(1)]));
    assert_eq!(aba.letter(b'A'), Some(Letter::new(0)));
    assert_eq!(aba.letter(b'C'), None);
    // The order of the alphabet decides the BFS numbering: over B, A the initial state's B-successor (the
    // dead state) is found first and gets id 1, its A-successor ("after A") id 2.
    let ba = Dfa::from_regex("(AB)*", b"BA").unwrap();
    assert_eq!(table(&ba), [1, 2, 1, 1, 0, 1]);
    assert_eq!(ba.dead(), Some(DfaState::new(1)));
}

#[test]
fn lowercase_letters_and_case_insensitive_classes() {
    let d = Dfa::from_regex("(?i)a(b|c)*", b"ABc").unwrap();
    assert!(d.accepts(&[Letter::new(0), Letter::new(1), Letter::new(2)]));
    let d = Dfa::from_language("a(b + c)*", b"abc").unwrap();
    assert!(d.accepts(&word(&d, "abcb")) && !d.accepts(&word(&d, "ba")));
}

#[test]
fn errors_say_what_and_where() {
    let e = Dfa::from_regex("A*E", b"ABCD").unwrap_err().to_string();
    assert_eq!(e, "the spec names letter 'E', which no state carries (letters in the model: A, B, C, D)");
    let e = Dfa::from_language("(A+E)*", b"DCBA").unwrap_err().to_string();
    assert_eq!(e, "the spec names letter 'E', which no state carries (letters in the model: A, B, C, D)");
    let e = Dfa::from_regex("A | B", b"AB").unwrap_err().to_string();
    assert!(e.starts_with("the spec names letter ' '") && e.contains("whitespace is significant"), "{e}");
    let e = Dfa::from_regex("[0-9]A", b"ABCD").unwrap_err().to_string();
    assert_eq!(e, "the spec's class [0-9] matches no letter any state carries (letters in the model: A, B, C, D)");
    let e = Dfa::from_regex("(A|B", b"AB").unwrap_err();
    assert!(matches!(&e, Error::Regex { column: 1, .. }), "{e}");
    assert!(e.to_string().starts_with("regex `(A|B` does not parse: column 1: unclosed group"), "{e}");
    // regex-syntax puts an unopened ')' at its own column (3) and a repetition without operand at column 2.
    let e = Dfa::from_regex("AB)", b"AB").unwrap_err();
    assert!(matches!(&e, Error::Regex { column: 3, .. }), "{e}");
    let e = Dfa::from_regex("A|*", b"AB").unwrap_err();
    assert!(matches!(&e, Error::Regex { column: 3, .. }), "{e}");
    // Letters hidden in a union (the HIR makes `A|E` the class `[AE]`) are still found, in both forms.
    let e = Dfa::from_regex("(A|E)*", b"AB").unwrap_err().to_string();
    assert!(e.starts_with("the spec names letter 'E'"), "{e}");
    let e = Dfa::from_regex(r"A\x45", b"AB").unwrap_err().to_string();
    assert!(e.starts_with("the spec names letter 'E'"), "{e}");
    let e = Dfa::from_language("(A+B+)*", b"AB").unwrap_err().to_string();
    assert!(e.starts_with("language expression `(A+B+)*` does not parse: column 6: expected a letter"), "{e}");
    assert!(
        e.ends_with("found ')'; in the language form '+' is union: for one-or-more write AA* (or use the regex form)"),
        "{e}"
    );
    let e = Dfa::from_regex("A", b"").unwrap_err().to_string();
    assert_eq!(e, "the alphabet is empty; expected at least one ascii letter (one per label symbol of the model)");
    let e = Dfa::from_language("A", b"AB1").unwrap_err().to_string();
    assert_eq!(e, "alphabet entry 2 is '1', expected an ascii letter (A-Z or a-z)");
    let e = Dfa::from_language("A", b"A\x07").unwrap_err().to_string();
    assert_eq!(e, "alphabet entry 1 is 0x07, expected an ascii letter (A-Z or a-z)");
    assert_eq!("language".parse::<SpecSyntax>(), Ok(SpecSyntax::Language));
    assert!("ltl".parse::<SpecSyntax>().unwrap_err().contains("expected `regex` or `language`"));
    assert_eq!(SpecSyntax::Regex.to_string(), "regex");
}

#[test]
fn an_exponential_spec_hits_the_size_limit_instead_of_running_away() {
    // The minimal DFA of "the 25th letter from the end is A" has 2^25 states.
    let e = Dfa::from_regex("(A|B)*A(A|B){24}", b"AB").unwrap_err().to_string();
    assert!(e.starts_with("cannot build the dfa of `(A|B)*A(A|B){24}`"), "{e}");
}

#[test]
fn display_prints_the_table() {
    let d = Dfa::from_regex("A*", b"AB").unwrap();
    assert_eq!(d.to_string(), "state    A    B\n->*0     0    1\n   1     1    1  dead");
}

// ---------------------------------------------------------------------------------------------------------
// Property tests.

/// A pattern tree over {A, B, C, D}.
#[derive(Debug, Clone)]
enum Tree {
    Letter(u8),
    Union(Box<Tree>, Box<Tree>),
    Concat(Box<Tree>, Box<Tree>),
    Star(Box<Tree>),
    Opt(Box<Tree>),
    Plus(Box<Tree>),
}

fn tree() -> impl Strategy<Value = Tree> {
    let leaf = prop::sample::select(b"ABCD".to_vec()).prop_map(Tree::Letter);
    leaf.prop_recursive(4, 16, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Union(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Tree::Concat(Box::new(a), Box::new(b))),
            inner.clone().prop_map(|a| Tree::Star(Box::new(a))),
            inner.clone().prop_map(|a| Tree::Opt(Box::new(a))),
            inner.prop_map(|a| Tree::Plus(Box::new(a))),
        ]
    })
}

impl Tree {
    fn regex(&self) -> String {
        match self {
            Tree::Letter(b) => (*b as char).to_string(),
            Tree::Union(a, b) => format!("(?:{}|{})", a.regex(), b.regex()),
            Tree::Concat(a, b) => format!("{}{}", a.regex(), b.regex()),
            Tree::Star(a) => format!("(?:{})*", a.regex()),
            Tree::Opt(a) => format!("({})?", a.regex()),
            Tree::Plus(a) => format!("(?:{})+", a.regex()),
        }
    }

    /// The language form: `+` union, `ε` for the optional, `x x*` for one-or-more.
    fn language(&self) -> String {
        match self {
            Tree::Letter(b) => (*b as char).to_string(),
            Tree::Union(a, b) => format!("({} + {})", a.language(), b.language()),
            Tree::Concat(a, b) => format!("{} {}", a.language(), b.language()),
            Tree::Star(a) => format!("({})*", a.language()),
            Tree::Opt(a) => format!("(ε+{})", a.language()),
            Tree::Plus(a) => format!("({0})({0})*", a.language()),
        }
    }

    /// Independent matcher: the set of end positions (bit i = position i) of matches of `self` in `w` that
    /// start at a position of `starts`.
    fn ends(&self, w: &[u8], starts: u32) -> u32 {
        match self {
            Tree::Letter(b) => {
                (0..w.len()).filter(|&i| starts >> i & 1 == 1 && w[i] == *b).fold(0, |s, i| s | 1 << (i + 1))
            }
            Tree::Union(a, b) => a.ends(w, starts) | b.ends(w, starts),
            Tree::Concat(a, b) => b.ends(w, a.ends(w, starts)),
            Tree::Star(a) => Tree::closure(a, w, starts),
            Tree::Opt(a) => starts | a.ends(w, starts),
            Tree::Plus(a) => Tree::closure(a, w, a.ends(w, starts)),
        }
    }

    fn closure(a: &Tree, w: &[u8], mut set: u32) -> u32 {
        loop {
            let next = set | a.ends(w, set);
            if next == set {
                return set;
            }
            set = next;
        }
    }

    fn full_match(&self, w: &[u8]) -> bool {
        self.ends(w, 1) >> w.len() & 1 == 1
    }
}

/// An alphabet holding A, B, C, D in some order, with some repeats.
fn alphabet() -> impl Strategy<Value = Vec<u8>> {
    (Just(b"ABCD".to_vec()).prop_shuffle(), prop::collection::vec(prop::sample::select(b"ABCD".to_vec()), 0..3))
        .prop_map(|(mut a, extra)| {
            a.extend(extra);
            a
        })
}

/// Independent minimality check (Moore's refinement, from scratch): the number of Myhill-Nerode classes.
pub(crate) fn moore_classes(n: usize, k: usize, delta: &[u32], accepting: &[bool]) -> Vec<u32> {
    let mut class: Vec<u32> = accepting.iter().map(|&a| a as u32).collect();
    let mut count = usize::MAX;
    loop {
        let mut ids: HashMap<Vec<u32>, u32> = HashMap::new();
        let next: Vec<u32> = (0..n)
            .map(|q| {
                let mut sig = vec![class[q]];
                sig.extend((0..k).map(|c| class[delta[q * k + c] as usize]));
                let len = ids.len() as u32;
                *ids.entry(sig).or_insert(len)
            })
            .collect();
        class = next;
        if ids.len() == count {
            return class;
        }
        count = ids.len();
    }
}

/// Checks the structural invariants of a DFA: complete, BFS-numbered from 0 (hence all reachable), minimal
/// (Moore), and the dead state is exactly the state that reaches no accepting state.
pub(crate) fn check_invariants(d: &Dfa) {
    let (n, k) = (d.num_states(), d.num_letters());
    let delta = table(d);
    assert_eq!(delta.len(), n * k);
    assert!(delta.iter().all(|&t| (t as usize) < n));
    // BFS from the initial state discovers the states in the order 0, 1, 2, ...
    let mut seen = vec![false; n];
    seen[0] = true;
    let mut order = vec![0u32];
    let mut i = 0;
    while i < order.len() {
        let q = order[i] as usize;
        i += 1;
        for c in 0..k {
            let t = delta[q * k + c];
            if !seen[t as usize] {
                seen[t as usize] = true;
                order.push(t);
            }
        }
    }
    assert_eq!(order, (0..n as u32).collect::<Vec<_>>(), "states are not in BFS order");
    let classes = moore_classes(n, k, &delta, d.accepting());
    let distinct: std::collections::HashSet<_> = classes.iter().collect();
    assert_eq!(distinct.len(), n, "two states are equivalent: {d:?}");
    // Dead: no accepting state reachable (forward search from each state).
    for q in 0..n {
        let mut seen = vec![false; n];
        let mut stack = vec![q];
        seen[q] = true;
        let mut reaches = false;
        while let Some(p) = stack.pop() {
            reaches |= d.accepting()[p];
            for c in 0..k {
                let t = delta[p * k + c] as usize;
                if !seen[t] {
                    seen[t] = true;
                    stack.push(t);
                }
            }
        }
        assert_eq!(d.is_dead(DfaState::new(q)), !reaches, "state {q} of {d:?}");
    }
}

/// All words over `k` letters of length at most `len`.
fn all_words(k: usize, len: usize) -> Vec<Vec<Letter>> {
    let mut words = vec![vec![]];
    let mut layer = vec![vec![]];
    for _ in 0..len {
        layer = layer
            .iter()
            .flat_map(|w: &Vec<Letter>| (0..k).map(move |c| [&w[..], &[Letter::new(c)]].concat()))
            .collect();
        words.extend(layer.iter().cloned());
    }
    words
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 7), ..ProptestConfig::default() })]

    /// `accepts` agrees with a direct full match by regex-automata's own regex engine (unanchored search of
    /// `^(?:p)$`, a different code path) and with an independent tree matcher; the language form of the same
    /// tree gives the same DFA; and the DFA satisfies its invariants.
    #[test]
    fn accepts_equals_a_direct_full_match(
        t in tree(),
        alphabet in alphabet(),
        words in prop::collection::vec(prop::collection::vec(0usize..7, 0..12), 16),
    ) {
        let pattern = t.regex();
        let dfa = Dfa::from_regex(&pattern, &alphabet).unwrap();
        let lang = Dfa::from_language(&t.language(), &alphabet).unwrap();
        prop_assert_eq!(&dfa, &lang, "regex {} language {}", pattern, t.language());
        let reference = regex_automata::dfa::regex::Regex::new(&format!("^(?:{pattern})$")).unwrap();
        for w in &words {
            let letters: Vec<Letter> = w.iter().map(|&i| Letter::new(i % alphabet.len())).collect();
            let bytes: Vec<u8> = letters.iter().map(|a| alphabet[a.as_usize()]).collect();
            let expected = reference.is_match(&bytes[..]);
            prop_assert_eq!(expected, t.full_match(&bytes), "the two references disagree on {:?}", bytes);
            prop_assert_eq!(dfa.accepts(&letters), expected, "pattern {} word {:?}", pattern, String::from_utf8_lossy(&bytes));
        }
        prop_assert_eq!(dfa.accepts(&[]), t.full_match(b""));
        check_invariants(&dfa);
    }

    /// Minimality by brute force on words: a minimal n-state DFA separates every pair of states by a word of
    /// length at most n - 2, so all pairs must differ on some word that short.
    #[test]
    fn every_pair_of_states_is_separated_by_a_short_word(t in tree()) {
        let dfa = Dfa::from_regex(&t.regex(), b"ABCD").unwrap();
        let n = dfa.num_states();
        prop_assume!(n <= 7);
        let words = all_words(4, n.saturating_sub(2));
        let run_from = |q: DfaState, w: &[Letter]| dfa.is_accepting(w.iter().fold(q, |q, &a| dfa.next(q, a)));
        let sigs: Vec<Vec<bool>> = (0..n).map(|q| words.iter().map(|w| run_from(DfaState::new(q), w)).collect()).collect();
        for p in 0..n {
            for q in p + 1..n {
                prop_assert_ne!(&sigs[p], &sigs[q], "states {} and {} of {} are equivalent", p, q, dfa);
            }
        }
    }

    /// Hopcroft's partition equals Moore's on random complete DFAs (same blocks up to renaming).
    #[test]
    fn hopcroft_equals_moore(n in 1usize..40, k in 1usize..4, seed in prop::collection::vec(any::<u32>(), 160), acc in prop::collection::vec(any::<bool>(), 40)) {
        let delta: Vec<u32> = (0..n * k).map(|i| seed[i] % n as u32).collect();
        let accepting = &acc[..n];
        let (block, count) = minimise(k, &delta, accepting);
        let moore = moore_classes(n, k, &delta, accepting);
        let distinct: std::collections::HashSet<_> = moore.iter().collect();
        prop_assert_eq!(count, distinct.len());
        for p in 0..n {
            for q in 0..n {
                prop_assert_eq!(block[p] == block[q], moore[p] == moore[q], "states {} {} in {:?} {:?}", p, q, delta, accepting);
            }
        }
    }
}
