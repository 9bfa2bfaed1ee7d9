//! The [`Dfa`] type and its construction: spec -> HIR -> regex-automata dense DFA -> exploration over the
//! model's letters -> Hopcroft minimisation -> BFS renumbering.

use std::collections::{HashMap, VecDeque};
use std::fmt;

use regex_automata::dfa::{Automaton, StartKind, dense};
use regex_automata::nfa::thompson::{self, WhichCaptures};
use regex_automata::util::primitives::StateID;
use regex_automata::util::start;
use regex_automata::{Anchored, MatchKind};
use regex_syntax::ast::{self, Ast, Visitor};
use regex_syntax::hir::{Class, Hir, HirKind, Look};

use crate::language::parse_language;
use crate::ltl::{self, Ltl};
use crate::{DfaState, Error, Letter};

/// The largest repetition count a regex may give (`A{1000}`, `A{2,1000}`, `A{1000,}`), and the largest
/// product of the counts of nested repetitions (`(A{10}){100}`). Larger counts are an [`Error::Regex`] at
/// parse time, before any automaton is built (a count of 100000 would otherwise take minutes to determinise).
pub const MAX_REPETITION: u32 = 1000;

/// Size limit (bytes) for regex-automata's NFA, its determinisation and its dense DFA. A spec whose automaton
/// would exceed it (such as `(A|B)*A(A|B){30}`, with 2^31 states) is an [`Error::Build`], not an endless build.
pub const SIZE_LIMIT: usize = 64 << 20;

/// The two text forms of a spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SpecSyntax {
    /// Standard regex syntax over single ASCII letters (regex-syntax's dialect, bytes mode), e.g.
    /// `(A|B|C)*D(D|C)*`; `A+` means one or more `A`.
    Regex,
    /// The paper's formal-language syntax: `+` is union, `*` Kleene star, juxtaposition concatenation, `ε` the
    /// empty word, `∅` the empty language, parentheses, whitespace ignored; e.g. `(A+B+C)*D(D+C)*`.
    Language,
}

impl std::str::FromStr for SpecSyntax {
    type Err = String;

    /// `"regex"` or `"language"` (the names a config file uses).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "regex" => Ok(SpecSyntax::Regex),
            "language" => Ok(SpecSyntax::Language),
            other => Err(format!("unknown spec syntax `{other}`, expected `regex` or `language`")),
        }
    }
}

impl fmt::Display for SpecSyntax {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SpecSyntax::Regex => "regex",
            SpecSyntax::Language => "language",
        })
    }
}

/// A complete, deterministic, minimal DFA over an alphabet of letters.
///
/// A DFA built from a regex or language spec reads letters that are bytes ([`Dfa::alphabet`]); a DFA built from
/// an LTL formula ([`Dfa::from_ltl`]) reads letters that are proposition sets ([`Dfa::letter_props`]) and its
/// [`alphabet`](Dfa::alphabet) is the placeholder byte `b'?'` once per letter.
///
/// # Invariants
/// - the transition table is flat and row-major: `transitions()[q * num_letters() + a]` is `next(q, a)`, and
///   every entry is a state `< num_states()` (the DFA is complete);
/// - the initial state is `DfaState::new(0)` and states are numbered in breadth-first order from it, following
///   letters in alphabet order, so equal specs over equal alphabets give identical DFAs;
/// - every state is reachable, no two states accept the same set of words (minimality);
/// - `dead()` is the single state, if any, from which no accepting state is reachable;
/// - letters with the same byte (regex DFAs) or the same proposition set (LTL DFAs) have identical columns.
#[derive(Clone, PartialEq, Eq)]
pub struct Dfa {
    alphabet: Vec<u8>,
    /// The proposition set of every letter (sorted, distinct names) for LTL DFAs; empty for regex DFAs.
    props: Vec<Vec<String>>,
    delta: Vec<DfaState>,
    accepting: Vec<bool>,
    dead: Option<DfaState>,
}

impl Dfa {
    /// Builds the minimal DFA of a regex-form spec: standard regex syntax over single ASCII letters, e.g.
    /// `(A|B|C)*D(D|C)*`, matched against the WHOLE word `alphabet[a_0] .. alphabet[a_T]`.
    ///
    /// # Errors
    /// [`Error::Regex`] if the pattern does not parse, [`Error::UnknownLetter`] / [`Error::UnknownClass`] if it
    /// names a letter (or a class) no alphabet entry has, [`Error::EmptyAlphabet`] / [`Error::NonLetter`] for a
    /// bad alphabet, [`Error::Build`] if the automaton exceeds [`SIZE_LIMIT`].
    pub fn from_regex(pattern: &str, alphabet: &[u8]) -> Result<Dfa, Error> {
        let letters = distinct_letters(alphabet)?;
        let regex_error =
            |column: usize, message: String| Error::Regex { pattern: pattern.to_owned(), column, message };
        let ast = regex_syntax::ast::parse::Parser::new()
            .parse(pattern)
            .map_err(|e| regex_error(e.span().start.column, e.kind().to_string()))?;
        check_repetitions(&ast, pattern)?;
        // Literals are checked on the AST: the HIR merges `A|E` into the class `[AE]`, hiding the `E`.
        check_ast_literals(&ast, &letters)?;
        let hir = regex_syntax::hir::translate::TranslatorBuilder::new()
            .unicode(false)
            .utf8(false)
            .build()
            .translate(pattern, &ast)
            .map_err(|e| regex_error(e.span().start.column, e.kind().to_string()))?;
        Dfa::from_hir(&hir, alphabet, &letters, pattern)
    }

    /// Builds the minimal DFA of a language-form spec (the paper's notation): `+` is UNION, `*` Kleene star,
    /// juxtaposition concatenation, parentheses, `ε` the empty word, `∅` the empty language, whitespace
    /// ignored; e.g. `(A+B+C)*D(D+C)*`. `A+` is an error here (a union with nothing), never one-or-more.
    ///
    /// # Errors
    /// [`Error::Language`] (with the 1-based column and what was expected) if the expression does not parse;
    /// otherwise as [`Dfa::from_regex`].
    pub fn from_language(expr: &str, alphabet: &[u8]) -> Result<Dfa, Error> {
        let letters = distinct_letters(alphabet)?;
        let (hir, named) = parse_language(expr)?;
        if let Some(&letter) = named.iter().find(|b| letters.binary_search(b).is_err()) {
            return Err(unknown_letter(char::from(letter), &letters, String::new()));
        }
        Dfa::from_hir(&hir, alphabet, &letters, expr)
    }

    /// Builds the minimal DFA of `text` read in the given syntax.
    ///
    /// # Errors
    /// As [`Dfa::from_regex`] or [`Dfa::from_language`].
    pub fn parse(syntax: SpecSyntax, text: &str, alphabet: &[u8]) -> Result<Dfa, Error> {
        match syntax {
            SpecSyntax::Regex => Dfa::from_regex(text, alphabet),
            SpecSyntax::Language => Dfa::from_language(text, alphabet),
        }
    }

    /// Builds the minimal DFA of a regex- or language-form spec over label NAMES, read over label SETS as
    /// [`Dfa::from_ltl`] is: `{p1_leader}` or `"quoted label"` names one proposition, a bare letter the
    /// proposition of that one-letter name (`AB` is `A` then `B`), and an atom matches a letter whose set
    /// carries it (rules in [`uses_names`](crate::uses_names), which says when a spec is named). The DFA is an
    /// [`is_ltl`](Dfa::is_ltl) one: its letters are the sets of `alphabet` ([`Dfa::letter_props`]).
    ///
    /// ```
    /// use automaton::{Dfa, SpecSyntax};
    /// let sets: Vec<Vec<String>> = [&["p1_leader"][..], &["all delivered"], &[], &["goal"]]
    ///     .iter().map(|s| s.iter().map(|p| p.to_string()).collect()).collect();
    /// let named = Dfa::from_named(SpecSyntax::Language, r#"({p1_leader}+"all delivered")*{goal}"#, &sets)?;
    /// // The same table as the spec over letters, with A, B, C, D for the four sets.
    /// assert_eq!(named.transitions(), Dfa::from_language("(A+B)*D", b"ABCD")?.transitions());
    /// # Ok::<(), automaton::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Regex`] / [`Error::Language`] (with the column) if the spec does not parse, [`Error::UnknownProp`]
    /// for a name no set carries, [`Error::NoPropSets`] for an empty alphabet, [`Error::Build`] if the
    /// automaton exceeds [`SIZE_LIMIT`] or the names occur in more than 256 combinations.
    pub fn from_named(syntax: SpecSyntax, text: &str, alphabet: &[Vec<String>]) -> Result<Dfa, Error> {
        if alphabet.is_empty() {
            return Err(Error::NoPropSets);
        }
        let sets = sorted_sets(alphabet);
        let c = crate::named::compile(syntax, text, &sets)?;
        let (delta, accepting) = explore(&c.hir, &c.letters, text)?;
        let k = c.letters.len();
        let (block, _) = minimise(k, &delta, &accepting);
        let column: Vec<usize> = c.column.iter().map(|&b| usize::from(b)).collect();
        let (delta, accepting, dead) = quotient(&column, k, &delta, &accepting, &block);
        Ok(Dfa { alphabet: vec![b'?'; sets.len()], props: sets, delta, accepting, dead })
    }

    /// Builds the minimal DFA of an LTLf formula over named propositions (syntax and semantics in [`ltl`]),
    /// e.g. `F (A & F B)` or `!c U goal`. The alphabet is a list of proposition SETS, one per letter (for a
    /// model: one per label symbol, the set of label names its states carry); `Letter::new(i)` reads
    /// `alphabet[i]`, and the DFA accepts a word `a_0 .. a_T` (at least one letter) iff the formula holds at
    /// position 0 of `alphabet[a_0] .. alphabet[a_T]`. The empty word is never accepted (the word of a
    /// trajectory contains at least its initial state). Names may repeat within a set; letters may repeat.
    ///
    /// Construction: formula progression over obligation atoms (see the crate docs), then the same Hopcroft
    /// minimisation and breadth-first numbering as [`Dfa::from_regex`], so a formula and a regex with the same
    /// language over the same letters give identical transition tables. The returned DFA's
    /// [`alphabet`](Dfa::alphabet) is `b'?'` per letter; [`Dfa::letter_props`] gives each letter's set.
    ///
    /// # Errors
    /// [`Error::Ltl`] if the formula does not parse, [`Error::UnknownProp`] if it names a proposition no letter
    /// contains (`true` and `false` are constants, not propositions), [`Error::NoPropSets`] for an empty
    /// alphabet, [`Error::Build`] if the automaton exceeds [`LTL_STATE_LIMIT`](crate::ltl::LTL_STATE_LIMIT).
    ///
    /// # Example
    /// ```
    /// use automaton::{Dfa, Letter};
    /// let alphabet = [vec!["a".to_owned()], vec!["b".to_owned()], vec![]];
    /// let dfa = Dfa::from_ltl("F (a & F b)", &alphabet)?;
    /// assert_eq!(dfa.num_states(), 3); // waiting for a, waiting for b, done
    /// let (a, b, none) = (Letter::new(0), Letter::new(1), Letter::new(2));
    /// assert!(dfa.accepts(&[none, a, none, b]) && !dfa.accepts(&[b, a]));
    /// assert_eq!(dfa.letter_props(b), Some(&["b".to_owned()][..]));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_ltl(formula: &str, alphabet: &[Vec<String>]) -> Result<Dfa, Error> {
        Dfa::from_formula(&Ltl::parse(formula)?, alphabet)
    }

    /// As [`Dfa::from_ltl`], for a formula already parsed (or built in code).
    ///
    /// # Errors
    /// As [`Dfa::from_ltl`], apart from parse errors.
    pub fn from_formula(formula: &Ltl, alphabet: &[Vec<String>]) -> Result<Dfa, Error> {
        if alphabet.is_empty() {
            return Err(Error::NoPropSets);
        }
        let sets = sorted_sets(alphabet);
        let mut model: Vec<&str> = sets.iter().flatten().map(String::as_str).collect();
        model.sort_unstable();
        model.dedup();
        if let Some(prop) = formula.props_in_order().into_iter().find(|p| model.binary_search(p).is_err()) {
            return Err(unknown_prop(prop, &model));
        }
        // One column per distinct valuation of the formula's propositions.
        let props = formula.props();
        let words = props.len().div_ceil(64).max(1);
        let mut letters: Vec<Vec<u64>> = Vec::new();
        let mut index: HashMap<Vec<u64>, usize> = HashMap::new();
        let column: Vec<usize> = sets
            .iter()
            .map(|set| {
                let mut val = vec![0u64; words];
                for (i, p) in props.iter().enumerate() {
                    if set.binary_search(p).is_ok() {
                        val[i / 64] |= 1 << (i % 64);
                    }
                }
                *index.entry(val.clone()).or_insert_with(|| {
                    letters.push(val);
                    letters.len() - 1
                })
            })
            .collect();
        let build_error = |message: String| Error::Build { spec: formula.to_string(), message };
        let (delta, accepting) =
            ltl::build::explore(formula, &props, &letters).map_err(|e| build_error(e.message()))?;
        let k = letters.len();
        let (block, _) = minimise(k, &delta, &accepting);
        let (delta, accepting, dead) = quotient(&column, k, &delta, &accepting, &block);
        Ok(Dfa { alphabet: vec![b'?'; sets.len()], props: sets, delta, accepting, dead })
    }

    fn from_hir(hir: &Hir, alphabet: &[u8], letters: &[u8], spec: &str) -> Result<Dfa, Error> {
        check_classes(hir, letters)?;
        let (delta, accepting) = explore(hir, letters, spec)?;
        let k = letters.len();
        let (block, _) = minimise(k, &delta, &accepting);
        // Columns of the alphabet in the table over distinct letters.
        let column: Vec<usize> =
            alphabet.iter().map(|b| letters.binary_search(b).expect("alphabet byte is a letter")).collect();
        let (delta, accepting, dead) = quotient(&column, k, &delta, &accepting, &block);
        Ok(Dfa { alphabet: alphabet.to_vec(), props: Vec::new(), delta, accepting, dead })
    }

    /// Number of states (at least 1).
    pub fn num_states(&self) -> usize {
        self.accepting.len()
    }

    /// Number of letters (the length of the alphabet, repeats included).
    pub fn num_letters(&self) -> usize {
        self.alphabet.len()
    }

    /// The alphabet the DFA was built over: `Letter::new(i)` reads `alphabet()[i]`. For an LTL DFA, whose letters
    /// are proposition sets ([`Dfa::letter_props`]), every entry is the placeholder `b'?'`.
    pub fn alphabet(&self) -> &[u8] {
        &self.alphabet
    }

    /// The first letter whose byte is `byte`, if any. Always `None` for an LTL DFA (see
    /// [`Dfa::letter_with_props`]).
    pub fn letter(&self, byte: u8) -> Option<Letter> {
        if self.is_ltl() {
            return None;
        }
        self.alphabet.iter().position(|&b| b == byte).map(Letter::new)
    }

    /// Whether the DFA was built from an LTL formula (its letters are proposition sets).
    pub fn is_ltl(&self) -> bool {
        !self.props.is_empty()
    }

    /// The proposition set letter `a` stands for (sorted, distinct names), for an LTL DFA; `None` for a regex
    /// DFA or a letter out of range.
    pub fn letter_props(&self, a: Letter) -> Option<&[String]> {
        self.props.get(a.as_usize()).map(Vec::as_slice)
    }

    /// The first letter of an LTL DFA whose proposition set is `set` (order and repeats in `set` ignored), if
    /// any; `None` for a regex DFA.
    pub fn letter_with_props<S: AsRef<str>>(&self, set: &[S]) -> Option<Letter> {
        let mut set: Vec<&str> = set.iter().map(AsRef::as_ref).collect();
        set.sort_unstable();
        set.dedup();
        self.props.iter().position(|p| p.iter().map(String::as_str).eq(set.iter().copied())).map(Letter::new)
    }

    /// The word of letters spelling `text` (first letter of each byte), or `None` if a byte is not in the
    /// alphabet.
    pub fn word(&self, text: &str) -> Option<Vec<Letter>> {
        text.bytes().map(|b| self.letter(b)).collect()
    }

    /// The initial state (always `DfaState::new(0)`).
    pub fn initial(&self) -> DfaState {
        DfaState::new(0)
    }

    /// The successor of `q` under letter `a`.
    ///
    /// # Panics
    /// If `q` or `a` is out of range.
    #[inline]
    pub fn next(&self, q: DfaState, a: Letter) -> DfaState {
        assert!(a.as_usize() < self.alphabet.len(), "{a:?} out of range for an alphabet of {}", self.alphabet.len());
        self.delta[q.as_usize() * self.alphabet.len() + a.as_usize()]
    }

    /// Whether `q` accepts (the word read so far is in the language).
    ///
    /// # Panics
    /// If `q` is out of range.
    #[inline]
    pub fn is_accepting(&self, q: DfaState) -> bool {
        self.accepting[q.as_usize()]
    }

    /// The accepting flag of every state, indexed by state.
    pub fn accepting(&self) -> &[bool] {
        &self.accepting
    }

    /// The dead state: the one state from which no accepting state is reachable, if there is one.
    pub fn dead(&self) -> Option<DfaState> {
        self.dead
    }

    /// Whether `q` is the dead state.
    #[inline]
    pub fn is_dead(&self, q: DfaState) -> bool {
        self.dead == Some(q)
    }

    /// The state reached from the initial state by reading `word`.
    ///
    /// # Panics
    /// If a letter is out of range.
    pub fn run(&self, word: &[Letter]) -> DfaState {
        word.iter().fold(self.initial(), |q, &a| self.next(q, a))
    }

    /// Whether the DFA accepts `word` (the spec matches the whole word; the empty word included).
    ///
    /// # Panics
    /// If a letter is out of range.
    pub fn accepts(&self, word: &[Letter]) -> bool {
        self.is_accepting(self.run(word))
    }

    /// The flat transition table, row-major by state: entry `q * num_letters() + a` is `next(q, a)`.
    pub fn transitions(&self) -> &[DfaState] {
        &self.delta
    }

    /// A name per letter: its byte for a regex DFA, `{a,b}` for an LTL DFA.
    fn letter_names(&self) -> Vec<String> {
        if self.is_ltl() {
            self.props.iter().map(|p| format!("{{{}}}", p.join(","))).collect()
        } else {
            self.alphabet.iter().map(|&b| (b as char).to_string()).collect()
        }
    }
}

impl fmt::Debug for Dfa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Dfa")
            .field("alphabet", &self.letter_names().join(" "))
            .field("num_states", &self.num_states())
            .field("accepting", &self.accepting)
            .field("dead", &self.dead)
            .field("transitions", &self.delta.iter().map(|q| q.as_u32()).collect::<Vec<_>>())
            .finish()
    }
}

/// A table: one line per state, `->` marks the initial state, `*` accepting, `dead` the dead state.
impl fmt::Display for Dfa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "state")?;
        let names = self.letter_names();
        let width: Vec<usize> = names.iter().map(|s| s.chars().count().max(4)).collect();
        for (name, &w) in names.iter().zip(&width) {
            write!(f, " {name:>w$}")?;
        }
        for s in DfaState::range(self.num_states()) {
            let mark = if s == self.initial() { "->" } else { "  " };
            let acc = if self.is_accepting(s) { "*" } else { " " };
            write!(f, "\n{mark}{acc}{:<2}", s.as_u32())?;
            for (a, &w) in width.iter().enumerate() {
                write!(f, " {:>w$}", self.next(s, Letter::new(a)).as_u32())?;
            }
            if self.is_dead(s) {
                write!(f, "  dead")?;
            }
        }
        Ok(())
    }
}

/// A quotient automaton: the table, the accepting flags and the dead state.
type Quotient = (Vec<DfaState>, Vec<bool>, Option<DfaState>);

/// The quotient automaton of a partition (one state per block) over the letters `column` (the column of
/// every letter in the table over `k` distinct letters), numbered in BFS order from the block of state 0.
fn quotient(column: &[usize], k: usize, delta: &[u32], acc: &[bool], block: &[u32]) -> Quotient {
    let num_blocks = block.iter().map(|&b| b as usize + 1).max().unwrap_or(0);
    let mut rep = vec![u32::MAX; num_blocks];
    for (q, &b) in block.iter().enumerate().rev() {
        rep[b as usize] = q as u32;
    }
    let mut id = vec![u32::MAX; num_blocks];
    let mut order = Vec::with_capacity(num_blocks);
    let mut queue = VecDeque::from([block[0]]);
    id[block[0] as usize] = 0;
    let n = column.len();
    let mut table = Vec::with_capacity(num_blocks * n);
    while let Some(b) = queue.pop_front() {
        order.push(b);
        let q = rep[b as usize] as usize;
        for &c in column {
            let t = block[delta[q * k + c] as usize];
            if id[t as usize] == u32::MAX {
                id[t as usize] = (order.len() + queue.len()) as u32;
                queue.push_back(t);
            }
            table.push(DfaState::from_u32(id[t as usize]));
        }
    }
    let accepting: Vec<bool> = order.iter().map(|&b| acc[rep[b as usize] as usize]).collect();
    let dead = find_dead(&table, n, &accepting);
    (table, accepting, dead)
}

/// Checks the alphabet and returns its distinct bytes, sorted.
fn distinct_letters(alphabet: &[u8]) -> Result<Vec<u8>, Error> {
    if alphabet.is_empty() {
        return Err(Error::EmptyAlphabet);
    }
    if let Some((index, &byte)) = alphabet.iter().enumerate().find(|(_, b)| !b.is_ascii_alphabetic()) {
        return Err(Error::NonLetter { index, byte });
    }
    let mut letters = alphabet.to_vec();
    letters.sort_unstable();
    letters.dedup();
    Ok(letters)
}

fn letter_list(letters: &[u8]) -> String {
    letters.iter().map(|&b| (b as char).to_string()).collect::<Vec<_>>().join(", ")
}

fn unknown_prop(prop: &str, model: &[&str]) -> Error {
    let props = if model.is_empty() { "none".to_owned() } else { model.join(", ") };
    // `Fa` is one word: the author may have meant the prefix operator `F` applied to `a`.
    let hint = match prop.split_at_checked(1) {
        Some((op @ ("X" | "F" | "G"), rest)) if !rest.is_empty() => {
            format!("; `{prop}` is one proposition name: write `{op} {rest}` or `{op}({rest})` for the operator")
        }
        _ => String::new(),
    };
    Error::UnknownProp { prop: prop.to_owned(), props, hint }
}

fn unknown_letter(letter: char, letters: &[u8], hint: String) -> Error {
    Error::UnknownLetter { letter, letters: letter_list(letters), hint }
}

/// Rejects counted repetitions above [`MAX_REPETITION`], alone or multiplied along a nesting.
fn check_repetitions(ast: &Ast, pattern: &str) -> Result<(), Error> {
    struct Counts<'p> {
        pattern: &'p str,
        /// The product of the counts of the enclosing repetitions, one entry per open repetition.
        stack: Vec<u64>,
    }
    impl Visitor for Counts<'_> {
        type Output = ();
        type Err = Error;
        fn finish(self) -> Result<(), Error> {
            Ok(())
        }
        fn visit_pre(&mut self, ast: &Ast) -> Result<(), Error> {
            if let Ast::Repetition(rep) = ast {
                let count = match &rep.op.kind {
                    ast::RepetitionKind::Range(ast::RepetitionRange::Exactly(n))
                    | ast::RepetitionKind::Range(ast::RepetitionRange::AtLeast(n)) => *n,
                    ast::RepetitionKind::Range(ast::RepetitionRange::Bounded(m, n)) => (*m).max(*n),
                    _ => 1,
                };
                let outer = self.stack.last().copied().unwrap_or(1);
                let total = outer.saturating_mul(u64::from(count.max(1)));
                let err = |message: String| Error::Regex {
                    pattern: self.pattern.to_owned(),
                    column: rep.op.span.start.column,
                    message,
                };
                if count > MAX_REPETITION {
                    return Err(err(format!("repetition count {count} is more than the limit of {MAX_REPETITION}")));
                }
                if total > u64::from(MAX_REPETITION) {
                    return Err(err(format!(
                        "nested repetition counts multiply to {total}, more than the limit of {MAX_REPETITION}"
                    )));
                }
                self.stack.push(total);
            }
            Ok(())
        }
        fn visit_post(&mut self, ast: &Ast) -> Result<(), Error> {
            if let Ast::Repetition(_) = ast {
                self.stack.pop();
            }
            Ok(())
        }
    }
    ast::visit(ast, Counts { pattern, stack: Vec::new() })
}

/// Every literal a regex names (outside classes) must be a letter of the model. Under a case-insensitive
/// flag anywhere in the pattern, either case of a letter counts (classes are still checked on the HIR).
fn check_ast_literals(ast: &Ast, letters: &[u8]) -> Result<(), Error> {
    struct Collect {
        literals: Vec<char>,
        case_insensitive: bool,
    }
    impl Visitor for Collect {
        type Output = Self;
        type Err = std::convert::Infallible;
        fn finish(self) -> Result<Self, Self::Err> {
            Ok(self)
        }
        fn visit_pre(&mut self, ast: &Ast) -> Result<(), Self::Err> {
            let ci = |flags: &ast::Flags| flags.flag_state(ast::Flag::CaseInsensitive) == Some(true);
            match ast {
                Ast::Literal(lit) => self.literals.push(lit.byte().map_or(lit.c, char::from)),
                Ast::Flags(set) => self.case_insensitive |= ci(&set.flags),
                Ast::Group(g) => {
                    if let ast::GroupKind::NonCapturing(flags) = &g.kind {
                        self.case_insensitive |= ci(flags);
                    }
                }
                _ => {}
            }
            Ok(())
        }
    }
    let Ok(found) = ast::visit(ast, Collect { literals: Vec::new(), case_insensitive: false });
    let known = |c: char| {
        let ok = |c: char| c.is_ascii() && letters.binary_search(&(c as u8)).is_ok();
        ok(c) || (found.case_insensitive && (ok(c.to_ascii_lowercase()) || ok(c.to_ascii_uppercase())))
    };
    if let Some(&letter) = found.literals.iter().find(|&&c| !known(c)) {
        let hint = if letter.is_whitespace() {
            "; whitespace is significant in the regex form (the language form ignores it)"
        } else {
            ""
        };
        return Err(unknown_letter(letter, letters, hint.to_owned()));
    }
    Ok(())
}

/// Every non-empty class of the spec must contain a letter of the model (an empty class, such as
/// regex-syntax's `[^\x00-\xFF]`, is an explicit "fail" and names nothing). Literals were checked before.
fn check_classes(hir: &Hir, letters: &[u8]) -> Result<(), Error> {
    let mut stack = vec![hir];
    while let Some(h) = stack.pop() {
        match h.kind() {
            HirKind::Empty | HirKind::Look(_) | HirKind::Literal(_) => {}
            HirKind::Class(class) => {
                let (ranges, overlaps): (Vec<(u32, u32)>, bool) = match class {
                    Class::Bytes(c) => {
                        let r: Vec<_> = c.ranges().iter().map(|r| (r.start() as u32, r.end() as u32)).collect();
                        let hit = letters.iter().any(|&b| r.iter().any(|&(lo, hi)| (lo..=hi).contains(&(b as u32))));
                        (r, hit)
                    }
                    Class::Unicode(c) => {
                        let r: Vec<_> = c.ranges().iter().map(|r| (r.start() as u32, r.end() as u32)).collect();
                        let hit = letters.iter().any(|&b| r.iter().any(|&(lo, hi)| (lo..=hi).contains(&(b as u32))));
                        (r, hit)
                    }
                };
                if !ranges.is_empty() && !overlaps {
                    return Err(Error::UnknownClass { class: show_class(&ranges), letters: letter_list(letters) });
                }
            }
            HirKind::Repetition(r) => stack.push(&r.sub),
            HirKind::Capture(c) => stack.push(&c.sub),
            HirKind::Concat(hs) | HirKind::Alternation(hs) => stack.extend(hs.iter()),
        }
    }
    Ok(())
}

fn show_class(ranges: &[(u32, u32)]) -> String {
    let show = |c: u32| match char::from_u32(c) {
        Some(ch) if ch.is_ascii_graphic() => ch.to_string(),
        _ => format!("\\x{{{c:x}}}"),
    };
    let mut s = String::from("[");
    for &(lo, hi) in ranges {
        s.push_str(&show(lo));
        if hi > lo {
            s.push('-');
            s.push_str(&show(hi));
        }
    }
    s.push(']');
    s
}

/// Compiles the HIR (wrapped as `(?:HIR)$`) to an anchored dense DFA and explores it from the anchored start
/// over `letters`. Returns the table over the distinct letters (`delta[q * k + c]`, state 0 the start) and
/// the accepting flags (a state accepts iff its end-of-input transition is a match state).
fn explore(hir: &Hir, letters: &[u8], spec: &str) -> Result<(Vec<u32>, Vec<bool>), Error> {
    let build_error = |message: String| Error::Build { spec: spec.to_owned(), message };
    let wrapped = Hir::concat(vec![hir.clone(), Hir::look(Look::End)]);
    let nfa = thompson::Compiler::new()
        .configure(
            thompson::Config::new().utf8(false).which_captures(WhichCaptures::None).nfa_size_limit(Some(SIZE_LIMIT)),
        )
        .build_from_hir(&wrapped)
        .map_err(|e| build_error(e.to_string()))?;
    let dfa = dense::Builder::new()
        .configure(
            dense::Config::new()
                .start_kind(StartKind::Anchored)
                .match_kind(MatchKind::All)
                .minimize(true)
                .dfa_size_limit(Some(SIZE_LIMIT))
                .determinize_size_limit(Some(SIZE_LIMIT)),
        )
        .build_from_nfa(&nfa)
        .map_err(|e| build_error(e.to_string()))?;
    let start = dfa
        .start_state(&start::Config::new().anchored(Anchored::Yes))
        .map_err(|e| build_error(format!("no anchored start state: {e}")))?;

    let k = letters.len();
    let mut index: HashMap<StateID, u32> = HashMap::from([(start, 0)]);
    let mut states = vec![start];
    let mut delta = Vec::new();
    let mut accepting = Vec::new();
    let mut next = 0;
    while next < states.len() {
        let q = states[next];
        next += 1;
        if dfa.is_quit_state(q) {
            return Err(build_error("the dense dfa entered a quit state".to_owned()));
        }
        accepting.push(dfa.is_match_state(dfa.next_eoi_state(q)));
        for &b in letters {
            let t = dfa.next_state(q, b);
            let id = *index.entry(t).or_insert_with(|| {
                states.push(t);
                (states.len() - 1) as u32
            });
            delta.push(id);
        }
    }
    debug_assert_eq!(delta.len(), states.len() * k);
    Ok((delta, accepting))
}

/// Hopcroft's partition refinement: the coarsest partition of the states of a complete DFA (table `delta`
/// over `k` letters) that separates accepting from rejecting states and is stable under every letter.
/// Returns the block of every state and the number of blocks. `O(k n log n)`.
pub(crate) fn minimise(k: usize, delta: &[u32], accepting: &[bool]) -> (Vec<u32>, usize) {
    let n = accepting.len();
    // Inverse transitions, CSR: sources of (letter c, target t) are src[off[c*n+t]..off[c*n+t+1]].
    let mut off = vec![0u32; k * n + 1];
    for q in 0..n {
        for c in 0..k {
            off[c * n + delta[q * k + c] as usize + 1] += 1;
        }
    }
    for i in 0..k * n {
        off[i + 1] += off[i];
    }
    let mut fill = off.clone();
    let mut src = vec![0u32; k * n];
    for q in 0..n {
        for c in 0..k {
            let slot = &mut fill[c * n + delta[q * k + c] as usize];
            src[*slot as usize] = q as u32;
            *slot += 1;
        }
    }

    // Partition: block b holds elems[first[b]..end[b]]; its marked elements come first.
    let mut elems: Vec<u32> = (0..n as u32).filter(|&q| accepting[q as usize]).collect();
    let num_acc = elems.len();
    elems.extend((0..n as u32).filter(|&q| !accepting[q as usize]));
    let mut loc = vec![0u32; n];
    for (i, &q) in elems.iter().enumerate() {
        loc[q as usize] = i as u32;
    }
    let mut block = vec![0u32; n];
    let (mut first, mut end) = (vec![0u32], vec![n as u32]);
    if num_acc > 0 && num_acc < n {
        end[0] = num_acc as u32;
        first.push(num_acc as u32);
        end.push(n as u32);
        for &q in &elems[num_acc..] {
            block[q as usize] = 1;
        }
    }
    let mut marked = vec![0u32; first.len()];
    let mut in_work = vec![false; first.len() * k];
    let mut work: Vec<(u32, u32)> = Vec::new();
    if first.len() == 2 {
        // Starting from the smaller initial block suffices (Hopcroft).
        let smaller = if num_acc <= n - num_acc { 0 } else { 1 };
        for c in 0..k {
            work.push((smaller, c as u32));
            in_work[smaller as usize * k + c] = true;
        }
    }
    let mut splitter = Vec::new();
    let mut touched = Vec::new();
    while let Some((b, c)) = work.pop() {
        let (b, c) = (b as usize, c as usize);
        in_work[b * k + c] = false;
        splitter.clear();
        splitter.extend_from_slice(&elems[first[b] as usize..end[b] as usize]);
        for &t in &splitter {
            for &s in &src[off[c * n + t as usize] as usize..off[c * n + t as usize + 1] as usize] {
                let y = block[s as usize] as usize;
                let i = loc[s as usize];
                let j = first[y] + marked[y];
                if i >= j {
                    // Not yet marked: swap it to the end of the marked prefix.
                    let other = elems[j as usize];
                    elems.swap(i as usize, j as usize);
                    loc[other as usize] = i;
                    loc[s as usize] = j;
                    if marked[y] == 0 {
                        touched.push(y);
                    }
                    marked[y] += 1;
                }
            }
        }
        for y in touched.drain(..) {
            let m = marked[y];
            marked[y] = 0;
            let size = end[y] - first[y];
            if m == size {
                continue;
            }
            // The marked prefix becomes the new block z.
            let z = first.len();
            first.push(first[y]);
            end.push(first[y] + m);
            marked.push(0);
            first[y] += m;
            for &q in &elems[first[z] as usize..end[z] as usize] {
                block[q as usize] = z as u32;
            }
            in_work.extend(std::iter::repeat_n(false, k));
            let smaller = if m <= size - m { z } else { y };
            for a in 0..k {
                let pick = if in_work[y * k + a] { z } else { smaller };
                in_work[pick * k + a] = true;
                work.push((pick as u32, a as u32));
            }
        }
    }
    (block, first.len())
}

/// The state from which no accepting state is reachable (there is at most one in a minimal DFA).
fn find_dead(table: &[DfaState], n: usize, accepting: &[bool]) -> Option<DfaState> {
    let m = accepting.len();
    // Reverse reachability from the accepting states.
    let mut rev_off = vec![0usize; m + 1];
    for t in table {
        rev_off[t.as_usize() + 1] += 1;
    }
    for i in 0..m {
        rev_off[i + 1] += rev_off[i];
    }
    let mut fill = rev_off.clone();
    let mut rev = vec![0u32; table.len()];
    for (i, t) in table.iter().enumerate() {
        rev[fill[t.as_usize()]] = (i / n) as u32;
        fill[t.as_usize()] += 1;
    }
    let mut alive = accepting.to_vec();
    let mut stack: Vec<u32> = (0..m as u32).filter(|&q| accepting[q as usize]).collect();
    while let Some(q) = stack.pop() {
        for &p in &rev[rev_off[q as usize]..rev_off[q as usize + 1]] {
            if !alive[p as usize] {
                alive[p as usize] = true;
                stack.push(p);
            }
        }
    }
    let mut dead = (0..m).filter(|&q| !alive[q]);
    let first = dead.next();
    debug_assert!(dead.next().is_none(), "a minimal dfa has at most one dead state");
    first.map(DfaState::new)
}

/// Each proposition set of `alphabet` sorted and without repeats (how a DFA stores its letters' sets).
fn sorted_sets(alphabet: &[Vec<String>]) -> Vec<Vec<String>> {
    alphabet
        .iter()
        .map(|set| {
            let mut set = set.clone();
            set.sort_unstable();
            set.dedup();
            set
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests;
