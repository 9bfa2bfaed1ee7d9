//! Linear temporal logic on finite words (LTLf) over named atomic propositions: the [`Ltl`] syntax tree, its
//! parser, negation normal form, the syntactic co-safety check and a direct recursive evaluator.
//!
//! # Syntax
//! ```text
//! formula := formula '->' formula          right-associative, loosest
//!          | formula '|' formula           left-associative (`||` also accepted)
//!          | formula '&' formula           left-associative (`&&` also accepted)
//!          | formula ('U' | 'W' | 'R') formula   right-associative
//!          | ('!' | 'X' | 'F' | 'G') formula     prefix, tightest
//!          | 'true' | 'false' | proposition | '(' formula ')'
//! proposition := [A-Za-z_][A-Za-z0-9_]*, other than the keywords
//!              | '"' any characters but '"' '"'    quoted: any name, keywords included
//! ```
//! Precedence, tightest first: the prefix operators `!` (not), `X` (next), `F` (eventually), `G` (always);
//! then `U` (until), `W` (weak until), `R` (release), all three right-associative at one level
//! (`a U b W c` is `a U (b W c)`); then `&`; then `|`; then `->` (right-associative: `a -> b -> c` is
//! `a -> (b -> c)`). So `F a & b U c` is `(F a) & (b U c)`, and `!a U b` is `(!a) U b`. Chains of `&` or `|`
//! longer than [`LEFT_DEEP_CHAIN`] terms are grouped as a balanced tree instead of to the left (the same
//! formula). Chains of binary operators are parsed iteratively: only parentheses and prefix operators count
//! towards [`MAX_DEPTH`], and the tree's height is bounded by [`MAX_HEIGHT`].
//!
//! **Keywords and propositions.** A word is read as a maximal run of `[A-Za-z0-9_]` starting with a letter or
//! `_`; the words `true`, `false`, `X`, `F`, `G`, `U`, `W` and `R` are keywords, every other word is a
//! proposition. So single capital letters such as the paper's regions `A`, `B`, `C`, `D` are propositions,
//! while a proposition literally named `F` must be quoted: `"F" & A` (a parse error that finds an operator
//! letter where a proposition was expected says so). A prefix operator must be separated from a
//! following word by whitespace or a parenthesis: `F a` and `F(a)` are "eventually a", but `Fa` is the
//! proposition `Fa` (the DFA builder points this out when no state carries `Fa`). Whitespace is otherwise
//! insignificant. A parse error gives the 1-based column (in characters) and says what was expected.
//!
//! # Semantics (LTLf)
//! A formula is evaluated at a position `i` of a finite, non-empty word `w_0 .. w_{n-1}` of proposition sets
//! (in the planner: the labels of a trajectory from the initial state to the first goal state, both
//! included). `p` holds at `i` iff `p ∈ w_i`; the boolean connectives are as usual, and
//! - `X φ` (strong next): `i + 1 < n` and `φ` at `i + 1`; **at the last position `X φ` is false**, whatever `φ`;
//! - `F φ`: `φ` at some `j` in `i .. n-1`;
//! - `G φ`: `φ` at every `j` in `i .. n-1`; **at the last position `G φ` is just `φ`** there;
//! - `φ U ψ`: `ψ` at some `j >= i` (with `j < n`) and `φ` at `i .. j-1`;
//! - `φ W ψ`: `φ U ψ`, or `φ` at every `j` in `i .. n-1`;
//! - `φ R ψ`: at every `j` in `i .. n-1`, `ψ` holds at `j` or `φ` held at some `k` in `i .. j-1`.
//!
//! The word satisfies `φ` iff `φ` holds at position 0. Two operators have no surface syntax and only appear
//! in the negation normal form [`Ltl::nnf`]: [`Ltl::WeakNext`] (`!X !φ`: true at the last position) and
//! [`Ltl::StrongRelease`] (`φ M ψ` = `ψ U (φ & ψ)`).
//!
//! # The co-safe fragment
//! The paper's specs are syntactically co-safe: in negation normal form (negations pushed down to the
//! propositions with the LTLf dualities, `φ -> ψ` read as `!φ | ψ`) they use only `X`, `F`, `U` (and the
//! strong release `M`, which is `U` in disguise). [`Ltl::is_syntactically_cosafe`] reports membership; formulas
//! outside the fragment (with `G`, `W`, `R`, or `!X`) are accepted all the same, under the finite-word
//! semantics above.

use std::fmt;
use std::str::FromStr;

use crate::Error;

pub(crate) mod build;

pub use build::LTL_STATE_LIMIT;

/// How deep a parsed formula may nest parentheses and prefix operators (`!`, `X`, `F`, `G`), the parser's
/// recursion. Deeper formulas are an [`Error::Ltl`]. Flat chains of binary operators (`a & b & ...`,
/// `a U b U ...`) are parsed iteratively and do not count here (see [`MAX_HEIGHT`]).
pub const MAX_DEPTH: usize = 256;

/// The height limit of a parsed formula's syntax tree, which keeps every recursive algorithm of this crate
/// far from the stack limit. Chains of `&` or `|` longer than [`LEFT_DEEP_CHAIN`] terms are grouped as a
/// balanced tree (the same formula, as both are associative), so they add only a logarithmic height; a chain
/// of the right-associative `U`, `W`, `R` or `->` adds one level per operator. Higher trees are an
/// [`Error::Ltl`].
pub const MAX_HEIGHT: usize = 1024;

/// Chains of `&` or `|` with at most this many terms are grouped to the left (`((a & b) & c)`); longer ones
/// as a balanced tree.
pub const LEFT_DEEP_CHAIN: usize = 32;

/// An LTLf formula over named atomic propositions. See the [module docs](self) for the syntax and semantics.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Ltl {
    /// `true`: holds at every position.
    True,
    /// `false`: holds nowhere.
    False,
    /// An atomic proposition: holds at `i` iff the letter `w_i` contains it.
    Prop(String),
    /// `!φ`.
    Not(Box<Ltl>),
    /// `φ & ψ`.
    And(Box<Ltl>, Box<Ltl>),
    /// `φ | ψ`.
    Or(Box<Ltl>, Box<Ltl>),
    /// `φ -> ψ`, that is `!φ | ψ`.
    Implies(Box<Ltl>, Box<Ltl>),
    /// `X φ`, strong next: there is a next position and `φ` holds there (false at the last position).
    Next(Box<Ltl>),
    /// Weak next (no surface syntax, written `!X !φ`): at the last position, or `φ` holds at the next one.
    WeakNext(Box<Ltl>),
    /// `F φ`: `φ` holds now or at some later position.
    Eventually(Box<Ltl>),
    /// `G φ`: `φ` holds now and at every later position (up to the end of the word).
    Always(Box<Ltl>),
    /// `φ U ψ`: `ψ` holds at some position from now on, and `φ` at every position before it.
    Until(Box<Ltl>, Box<Ltl>),
    /// `φ W ψ`: `φ U ψ`, or `φ` holds up to the end of the word.
    WeakUntil(Box<Ltl>, Box<Ltl>),
    /// `φ R ψ`: `ψ` holds up to and including the first position where `φ` holds, or to the end of the word.
    Release(Box<Ltl>, Box<Ltl>),
    /// `φ M ψ`, strong release (no surface syntax, written `ψ U (φ & ψ)`): `φ R ψ` and `φ` holds somewhere.
    StrongRelease(Box<Ltl>, Box<Ltl>),
}

impl Ltl {
    /// Parses a formula (syntax in the [module docs](self)).
    ///
    /// # Errors
    /// [`Error::Ltl`] with the 1-based column and what was expected, if the text is not a formula, nests
    /// deeper than [`MAX_DEPTH`] or its tree is higher than [`MAX_HEIGHT`]. A proposition that is also an
    /// operator keyword (`F`, `G`, `X`, `U`, `W`, `R`) must be quoted (`"F" & A`); the error says so.
    ///
    /// # Example
    /// ```
    /// use automaton::ltl::Ltl;
    /// let f = Ltl::parse("!c U (goal & F A)")?;
    /// assert_eq!(f.to_string(), "(!c U (goal & F A))");
    /// assert_eq!(f.props(), ["A", "c", "goal"]);
    /// let err = Ltl::parse("a U").unwrap_err().to_string();
    /// assert!(err.ends_with("column 4: expected a proposition, `true`, `false`, `!`, `X`, `F`, `G` or `(`, found the end of the formula"), "{err}");
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn parse(text: &str) -> Result<Ltl, Error> {
        Parser::new(text)?.formula()
    }

    /// The distinct propositions the formula names, sorted.
    pub fn props(&self) -> Vec<String> {
        let mut props: Vec<String> = self.props_in_order().into_iter().map(str::to_owned).collect();
        props.sort_unstable();
        props
    }

    /// The distinct propositions in order of first appearance (left to right).
    pub(crate) fn props_in_order(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        let mut stack = vec![self];
        while let Some(f) = stack.pop() {
            match f {
                Ltl::True | Ltl::False => {}
                Ltl::Prop(p) => {
                    if !out.contains(&p.as_str()) {
                        out.push(p);
                    }
                }
                Ltl::Not(a) | Ltl::Next(a) | Ltl::WeakNext(a) | Ltl::Eventually(a) | Ltl::Always(a) => stack.push(a),
                Ltl::And(a, b)
                | Ltl::Or(a, b)
                | Ltl::Implies(a, b)
                | Ltl::Until(a, b)
                | Ltl::WeakUntil(a, b)
                | Ltl::Release(a, b)
                | Ltl::StrongRelease(a, b) => {
                    stack.push(b);
                    stack.push(a);
                }
            }
        }
        out
    }

    /// The negation normal form: an equivalent formula (on every finite word, at every position) in which `!`
    /// applies only to propositions, with no `->`. It uses the LTLf dualities `!X φ = WeakNext !φ`,
    /// `!F φ = G !φ`, `!G φ = F !φ`, `!(φ U ψ) = !φ R !ψ`, `!(φ R ψ) = !φ U !ψ`, `!(φ W ψ) = !φ M !ψ` and
    /// `!(φ M ψ) = !φ W !ψ`, and `!true = false`. Its size is linear in the formula's.
    pub fn nnf(&self) -> Ltl {
        self.push_negation(false)
    }

    fn push_negation(&self, neg: bool) -> Ltl {
        let b = |f: &Ltl, n: bool| Box::new(f.push_negation(n));
        match (self, neg) {
            (Ltl::True, false) | (Ltl::False, true) => Ltl::True,
            (Ltl::True, true) | (Ltl::False, false) => Ltl::False,
            (Ltl::Prop(p), false) => Ltl::Prop(p.clone()),
            (Ltl::Prop(p), true) => Ltl::Not(Box::new(Ltl::Prop(p.clone()))),
            (Ltl::Not(a), _) => a.push_negation(!neg),
            (Ltl::And(x, y), false) | (Ltl::Or(x, y), true) => Ltl::And(b(x, neg), b(y, neg)),
            (Ltl::Or(x, y), false) | (Ltl::And(x, y), true) => Ltl::Or(b(x, neg), b(y, neg)),
            (Ltl::Implies(x, y), false) => Ltl::Or(b(x, true), b(y, false)),
            (Ltl::Implies(x, y), true) => Ltl::And(b(x, false), b(y, true)),
            (Ltl::Next(a), false) | (Ltl::WeakNext(a), true) => Ltl::Next(b(a, neg)),
            (Ltl::WeakNext(a), false) | (Ltl::Next(a), true) => Ltl::WeakNext(b(a, neg)),
            (Ltl::Eventually(a), false) | (Ltl::Always(a), true) => Ltl::Eventually(b(a, neg)),
            (Ltl::Always(a), false) | (Ltl::Eventually(a), true) => Ltl::Always(b(a, neg)),
            (Ltl::Until(x, y), false) | (Ltl::Release(x, y), true) => Ltl::Until(b(x, neg), b(y, neg)),
            (Ltl::Release(x, y), false) | (Ltl::Until(x, y), true) => Ltl::Release(b(x, neg), b(y, neg)),
            (Ltl::WeakUntil(x, y), false) | (Ltl::StrongRelease(x, y), true) => Ltl::WeakUntil(b(x, neg), b(y, neg)),
            (Ltl::StrongRelease(x, y), false) | (Ltl::WeakUntil(x, y), true) => {
                Ltl::StrongRelease(b(x, neg), b(y, neg))
            }
        }
    }

    /// Whether the formula is syntactically co-safe: its [negation normal form](Ltl::nnf) uses only `true`,
    /// `false`, propositions and their negations, `&`, `|`, strong `X`, `F`, `U` and strong release. `F a`,
    /// `!c U g`, `!G !a` (= `F a`) and `a -> F b` (= `!a | F b`) are; `G a`, `a W b`, `!X a` (= weak next)
    /// are not.
    pub fn is_syntactically_cosafe(&self) -> bool {
        fn cosafe(f: &Ltl) -> bool {
            match f {
                Ltl::True | Ltl::False | Ltl::Prop(_) => true,
                Ltl::Not(a) => matches!(**a, Ltl::Prop(_) | Ltl::True | Ltl::False),
                Ltl::Next(a) | Ltl::Eventually(a) => cosafe(a),
                Ltl::And(a, b) | Ltl::Or(a, b) | Ltl::Until(a, b) | Ltl::StrongRelease(a, b) => cosafe(a) && cosafe(b),
                Ltl::Implies(..) | Ltl::WeakNext(_) | Ltl::Always(_) | Ltl::WeakUntil(..) | Ltl::Release(..) => false,
            }
        }
        cosafe(&self.nnf())
    }

    /// Whether the formula holds at position `i` of the finite word `word` (one proposition set per
    /// position), by the LTLf semantics of the [module docs](self), evaluated literally (each temporal operator
    /// quantifies over the positions it names). False when `i >= word.len()` (there is no such position).
    ///
    /// This is the reference semantics, used to test the DFA construction; its cost is `O(|φ| n^d)` for a word
    /// of length `n` and temporal nesting depth `d`. To monitor long words, run the [`Dfa`](crate::Dfa).
    ///
    /// # Example
    /// ```
    /// use automaton::ltl::Ltl;
    /// let f = Ltl::parse("F (a & F b)")?;
    /// let word: [&[&str]; 3] = [&["a"], &[], &["b", "c"]];
    /// assert!(f.holds(&word, 0) && !f.holds(&word, 1));
    /// // X is false at the last position; G there is the formula itself.
    /// assert!(!Ltl::parse("X true")?.holds(&word, 2) && Ltl::parse("G b")?.holds(&word, 2));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn holds<W: AsRef<[P]>, P: AsRef<str>>(&self, word: &[W], i: usize) -> bool {
        let n = word.len();
        if i >= n {
            return false;
        }
        let at = |f: &Ltl, j: usize| f.holds(word, j);
        match self {
            Ltl::True => true,
            Ltl::False => false,
            Ltl::Prop(p) => word[i].as_ref().iter().any(|q| q.as_ref() == p),
            Ltl::Not(a) => !at(a, i),
            Ltl::And(a, b) => at(a, i) && at(b, i),
            Ltl::Or(a, b) => at(a, i) || at(b, i),
            Ltl::Implies(a, b) => !at(a, i) || at(b, i),
            Ltl::Next(a) => i + 1 < n && at(a, i + 1),
            Ltl::WeakNext(a) => i + 1 >= n || at(a, i + 1),
            Ltl::Eventually(a) => (i..n).any(|j| at(a, j)),
            Ltl::Always(a) => (i..n).all(|j| at(a, j)),
            Ltl::Until(a, b) => (i..n).any(|j| at(b, j) && (i..j).all(|k| at(a, k))),
            Ltl::WeakUntil(a, b) => (i..n).any(|j| at(b, j) && (i..j).all(|k| at(a, k))) || (i..n).all(|j| at(a, j)),
            Ltl::Release(a, b) => (i..n).all(|j| at(b, j) || (i..j).any(|k| at(a, k))),
            Ltl::StrongRelease(a, b) => (i..n).any(|j| at(a, j) && (i..=j).all(|k| at(b, k))),
        }
    }
}

impl FromStr for Ltl {
    type Err = Error;

    /// As [`Ltl::parse`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ltl::parse(s)
    }
}

/// Prints the formula in the surface syntax with every binary operator parenthesised, so that the text
/// parses back to the same tree. The two operators without syntax print as their definitions: weak next as
/// `!X !φ`, strong release `φ M ψ` as `(ψ U (φ & ψ))`.
impl fmt::Display for Ltl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let bin = |f: &mut fmt::Formatter<'_>, a: &Ltl, op: &str, b: &Ltl| write!(f, "({a} {op} {b})");
        match self {
            Ltl::True => f.write_str("true"),
            Ltl::False => f.write_str("false"),
            Ltl::Prop(p) if is_proposition_name(p) => f.write_str(p),
            Ltl::Prop(p) => write!(f, "\"{p}\""),
            Ltl::Not(a) => write!(f, "!{a}"),
            Ltl::And(a, b) => bin(f, a, "&", b),
            Ltl::Or(a, b) => bin(f, a, "|", b),
            Ltl::Implies(a, b) => bin(f, a, "->", b),
            Ltl::Next(a) => write!(f, "X {a}"),
            Ltl::WeakNext(a) => write!(f, "!X !{a}"),
            Ltl::Eventually(a) => write!(f, "F {a}"),
            Ltl::Always(a) => write!(f, "G {a}"),
            Ltl::Until(a, b) => bin(f, a, "U", b),
            Ltl::WeakUntil(a, b) => bin(f, a, "W", b),
            Ltl::Release(a, b) => bin(f, a, "R", b),
            Ltl::StrongRelease(a, b) => write!(f, "({b} U ({a} & {b}))"),
        }
    }
}

/// Whether `name` can be written as a proposition: an identifier `[A-Za-z_][A-Za-z0-9_]*` that is no keyword.
pub fn is_proposition_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && keyword(name).is_none()
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Tok {
    True,
    False,
    Prop(String),
    Not,
    And,
    Or,
    Implies,
    Next,
    Eventually,
    Always,
    Until,
    WeakUntil,
    Release,
    Open,
    Close,
    End,
}

fn keyword(word: &str) -> Option<Tok> {
    Some(match word {
        "true" => Tok::True,
        "false" => Tok::False,
        "X" => Tok::Next,
        "F" => Tok::Eventually,
        "G" => Tok::Always,
        "U" => Tok::Until,
        "W" => Tok::WeakUntil,
        "R" => Tok::Release,
        _ => return None,
    })
}

impl fmt::Display for Tok {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Tok::True => "`true`",
            Tok::False => "`false`",
            Tok::Prop(p) => return write!(f, "proposition `{p}`"),
            Tok::Not => "`!`",
            Tok::And => "`&`",
            Tok::Or => "`|`",
            Tok::Implies => "`->`",
            Tok::Next => "`X`",
            Tok::Eventually => "`F`",
            Tok::Always => "`G`",
            Tok::Until => "`U`",
            Tok::WeakUntil => "`W`",
            Tok::Release => "`R`",
            Tok::Open => "`(`",
            Tok::Close => "`)`",
            Tok::End => "the end of the formula",
        };
        f.write_str(s)
    }
}

/// The constructor of a binary node.
type Binary = fn(Box<Ltl>, Box<Ltl>) -> Ltl;

const OPERAND: &str = "a proposition, `true`, `false`, `!`, `X`, `F`, `G` or `(`";

/// Recursive descent over a token list; every token carries its 1-based column.
struct Parser<'a> {
    text: &'a str,
    toks: Vec<(Tok, usize)>,
    pos: usize,
    depth: usize,
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Result<Self, Error> {
        let err = |column: usize, message: String| Error::Ltl { formula: text.to_owned(), column, message };
        let chars: Vec<char> = text.chars().collect();
        let mut toks = Vec::new();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            let column = i + 1;
            let next = chars.get(i + 1).copied();
            let (tok, len) = match c {
                c if c.is_whitespace() => {
                    i += 1;
                    continue;
                }
                '!' => (Tok::Not, 1),
                '&' => (Tok::And, if next == Some('&') { 2 } else { 1 }),
                '|' => (Tok::Or, if next == Some('|') { 2 } else { 1 }),
                '(' => (Tok::Open, 1),
                ')' => (Tok::Close, 1),
                '-' if next == Some('>') => (Tok::Implies, 2),
                '-' => return Err(err(column, "expected `->`, found a lone `-`".to_owned())),
                '"' => {
                    let Some(len) = chars[i + 1..].iter().position(|&c| c == '"') else {
                        return Err(err(column, "unterminated quoted proposition: expected a closing `\"`".to_owned()));
                    };
                    if len == 0 {
                        return Err(err(column, "empty quoted proposition `\"\"`: expected a name".to_owned()));
                    }
                    (Tok::Prop(chars[i + 1..i + 1 + len].iter().collect()), len + 2)
                }
                c if c.is_ascii_alphabetic() || c == '_' => {
                    let len = chars[i..].iter().take_while(|c| c.is_ascii_alphanumeric() || **c == '_').count();
                    let word: String = chars[i..i + len].iter().collect();
                    (keyword(&word).unwrap_or(Tok::Prop(word)), len)
                }
                c => {
                    let shown = if c.is_ascii_graphic() { format!("'{c}'") } else { format!("{c:?}") };
                    return Err(err(
                        column,
                        format!(
                            "unexpected character {shown}; expected a proposition ([A-Za-z_][A-Za-z0-9_]*), \
                             a quoted proposition (\"name\"), `true`, `false`, an operator (! X F G U W R & | ->) or a \
                             parenthesis"
                        ),
                    ));
                }
            };
            toks.push((tok, column));
            i += len;
        }
        toks.push((Tok::End, chars.len() + 1));
        Ok(Parser { text, toks, pos: 0, depth: 0 })
    }

    fn error(&self, column: usize, message: String) -> Error {
        Error::Ltl { formula: self.text.to_owned(), column, message }
    }

    fn peek(&self) -> &(Tok, usize) {
        &self.toks[self.pos]
    }

    fn bump(&mut self) -> (Tok, usize) {
        let t = self.toks[self.pos].clone();
        if t.0 != Tok::End {
            self.pos += 1;
        }
        t
    }

    /// The whole text: one formula, then the end.
    fn formula(mut self) -> Result<Ltl, Error> {
        let (f, _) = self.implies()?;
        let (tok, column) = self.peek().clone();
        if tok != Tok::End {
            let what = match tok {
                Tok::Close => "a binary operator or the end of the formula, found an unmatched `)`".to_owned(),
                _ => {
                    format!("a binary operator (`U`, `W`, `R`, `&`, `|`, `->`) or the end of the formula, found {tok}")
                }
            };
            return Err(self.error(column, format!("expected {what}")));
        }
        Ok(f)
    }

    /// Builds a node whose children have heights `h`, checking the height limit.
    fn node(&self, f: Ltl, h: usize, column: usize) -> Result<(Ltl, usize), Error> {
        if h + 1 > MAX_HEIGHT {
            return Err(self.error(column, format!("the formula's syntax tree is more than {MAX_HEIGHT} levels high")));
        }
        Ok((f, h + 1))
    }

    /// Folds operands `a_0 op_1 a_1 .. op_n a_n` to the right: `a_0 op_1 (a_1 op_2 (..))`.
    fn fold_right(
        &self,
        mut operands: Vec<(Ltl, usize)>,
        mut ops: Vec<(Binary, usize)>,
    ) -> Result<(Ltl, usize), Error> {
        let (mut b, mut hb) = operands.pop().expect("at least one operand");
        while let (Some((make, column)), Some((a, ha))) = (ops.pop(), operands.pop()) {
            (b, hb) = self.node(make(Box::new(a), Box::new(b)), ha.max(hb), column)?;
        }
        Ok((b, hb))
    }

    /// Groups a chain of one associative operator: to the left when short, as a balanced tree when long.
    fn associative(
        &self,
        mut operands: Vec<(Ltl, usize)>,
        columns: &[usize],
        make: Binary,
    ) -> Result<(Ltl, usize), Error> {
        if operands.len() <= LEFT_DEEP_CHAIN {
            let mut rest = operands.drain(..);
            let (mut a, mut ha) = rest.next().expect("at least one operand");
            for ((b, hb), &column) in rest.zip(columns) {
                (a, ha) = self.node(make(Box::new(a), Box::new(b)), ha.max(hb), column)?;
            }
            return Ok((a, ha));
        }
        // Balanced: split at the middle operator (the left half takes the extra term).
        let mid = operands.len().div_ceil(2);
        let right = operands.split_off(mid);
        let (a, ha) = self.associative(operands, &columns[..mid - 1], make)?;
        let (b, hb) = self.associative(right, &columns[mid..], make)?;
        self.node(make(Box::new(a), Box::new(b)), ha.max(hb), columns[mid - 1])
    }

    fn implies(&mut self) -> Result<(Ltl, usize), Error> {
        let mut operands = vec![self.or()?];
        let mut ops: Vec<(Binary, usize)> = Vec::new();
        while self.peek().0 == Tok::Implies {
            let (_, column) = self.bump();
            ops.push((Ltl::Implies, column));
            operands.push(self.or()?);
        }
        self.fold_right(operands, ops)
    }

    fn or(&mut self) -> Result<(Ltl, usize), Error> {
        let mut operands = vec![self.and()?];
        let mut columns = Vec::new();
        while self.peek().0 == Tok::Or {
            let (_, column) = self.bump();
            columns.push(column);
            operands.push(self.and()?);
        }
        self.associative(operands, &columns, Ltl::Or)
    }

    fn and(&mut self) -> Result<(Ltl, usize), Error> {
        let mut operands = vec![self.until()?];
        let mut columns = Vec::new();
        while self.peek().0 == Tok::And {
            let (_, column) = self.bump();
            columns.push(column);
            operands.push(self.until()?);
        }
        self.associative(operands, &columns, Ltl::And)
    }

    fn until(&mut self) -> Result<(Ltl, usize), Error> {
        let mut operands = vec![self.unary()?];
        let mut ops: Vec<(Binary, usize)> = Vec::new();
        loop {
            let make: Binary = match self.peek().0 {
                Tok::Until => Ltl::Until,
                Tok::WeakUntil => Ltl::WeakUntil,
                Tok::Release => Ltl::Release,
                _ => break,
            };
            let (_, column) = self.bump();
            ops.push((make, column));
            operands.push(self.unary()?);
        }
        self.fold_right(operands, ops)
    }

    /// Runs a recursive rule one level deeper, refusing to recurse past the nesting limit.
    fn nested(&mut self, rule: fn(&mut Self) -> Result<(Ltl, usize), Error>) -> Result<(Ltl, usize), Error> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            let column = self.peek().1;
            return Err(self.error(column, format!("the formula nests more than {MAX_DEPTH} levels deep")));
        }
        let out = rule(self);
        self.depth -= 1;
        out
    }

    /// When an operand is missing: a hint if the author probably meant an operator letter as a proposition
    /// (`A & U`, `F & A`, `A U F`).
    fn operator_hint(&self, found: &Tok) -> String {
        let letter = |t: &Tok| match t {
            Tok::Next => Some('X'),
            Tok::Eventually => Some('F'),
            Tok::Always => Some('G'),
            Tok::Until => Some('U'),
            Tok::WeakUntil => Some('W'),
            Tok::Release => Some('R'),
            _ => None,
        };
        // `found` itself is a binary operator keyword in operand position; or the token before it is a prefix
        // operator keyword left without an operand.
        let op = letter(found).filter(|_| matches!(found, Tok::Until | Tok::WeakUntil | Tok::Release)).or_else(|| {
            let found_at = if *found == Tok::End { self.pos } else { self.pos.checked_sub(1)? };
            let before = &self.toks[found_at.checked_sub(1)?].0;
            let op = letter(before).filter(|_| matches!(before, Tok::Next | Tok::Eventually | Tok::Always))?;
            matches!(
                found,
                Tok::End | Tok::Close | Tok::And | Tok::Or | Tok::Implies | Tok::Until | Tok::WeakUntil | Tok::Release
            )
            .then_some(op)
        });
        op.map_or_else(String::new, |c| {
            format!(
                "; '{c}' is an operator; a proposition named {c} must be quoted as \"{c}\" (the operator letters \
                 are X, F, G, U, W and R)"
            )
        })
    }

    fn unary(&mut self) -> Result<(Ltl, usize), Error> {
        let (tok, column) = self.bump();
        let make: fn(Box<Ltl>) -> Ltl = match tok {
            Tok::Not => Ltl::Not,
            Tok::Next => Ltl::Next,
            Tok::Eventually => Ltl::Eventually,
            Tok::Always => Ltl::Always,
            Tok::True => return Ok((Ltl::True, 1)),
            Tok::False => return Ok((Ltl::False, 1)),
            Tok::Prop(p) => return Ok((Ltl::Prop(p), 1)),
            Tok::Open => {
                let inner = self.nested(Self::implies)?;
                let (close, at) = self.bump();
                if close != Tok::Close {
                    return Err(self.error(
                        at,
                        format!(
                            "expected `)` to close the `(` at column {column}, or a binary operator, found {close}"
                        ),
                    ));
                }
                return Ok(inner);
            }
            other => {
                let hint = self.operator_hint(&other);
                return Err(self.error(column, format!("expected {OPERAND}, found {other}{hint}")));
            }
        };
        let (a, h) = self.nested(Self::unary)?;
        self.node(make(Box::new(a)), h, column)
    }
}

#[cfg(test)]
mod tests;
