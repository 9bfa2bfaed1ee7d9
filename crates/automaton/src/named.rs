//! Regex- and language-form specs over label NAMES (`{p1_leader}`, `"quoted label"`), read over the model's
//! label sets, as PRISM models need.
//!
//! The rule that keeps the paper's notation: a spec is *named* when it contains a double quote or a brace
//! that is not a counted repetition (`{2}`, `{1,3}` in the regex form). Only then are atoms read as names;
//! otherwise the spec is read over region letters exactly as before ([`crate::Dfa::from_regex`],
//! [`crate::Dfa::from_language`]), so no spec without braces or quotes changes meaning. In a named spec:
//!
//! - `{name}` (any characters but `}`) and `"name"` (any characters but `"`) name one proposition;
//! - a bare ASCII letter is the proposition of that one-letter name, and a run of letters is a sequence of
//!   such letters (`AB` is `A` then `B`, as in the paper); other bare characters (digits, `_`) are errors;
//! - an atom matches a state that CARRIES the proposition (a state may carry several, or none); `.` (regex
//!   form) matches any state;
//! - operators: the form's own (`+` union and `*` in the language form, with `ε` and `∅`; `|`, `*`, `+`, `?`,
//!   `{n}`, `{n,}`, `{n,m}` and `(?:...)` in the regex form), parentheses; whitespace is ignored. Character
//!   classes, escapes, anchors and flags of the regex form are errors here (write `({a}|{b})`).

use regex_syntax::hir::{ClassBytes, ClassBytesRange, Hir, Repetition};

use crate::Error;
use crate::dfa::{MAX_REPETITION, SpecSyntax};
use crate::language::NEST_LIMIT;

/// Whether `text`, read in `syntax`, names labels (see the [module docs](self)): it contains `"`, or a `{`
/// that does not open a counted repetition of the regex form.
pub fn uses_names(syntax: SpecSyntax, text: &str) -> bool {
    let chars: Vec<char> = text.chars().collect();
    chars.iter().enumerate().any(|(i, &c)| match c {
        '"' => true,
        '{' => syntax == SpecSyntax::Language || counted_repetition(&chars[i..]).is_none(),
        _ => false,
    })
}

/// Checks a spec that does not name labels (`!uses_names`) against the model's propositions `props`: a
/// maximal run of name characters (`[A-Za-z0-9_]`) longer than one character that is a label of the model
/// is [`Error::BareName`] (it would read as one-letter labels in sequence).
///
/// # Errors
/// [`Error::BareName`] naming the first such run.
pub fn check_bare_names<S: AsRef<str>>(text: &str, props: &[S]) -> Result<(), Error> {
    let is_name = |c: char| c.is_ascii_alphanumeric() || c == '_';
    for word in text.split(|c: char| !is_name(c)) {
        if word.len() > 1 && props.iter().any(|p| p.as_ref() == word) {
            return Err(Error::BareName { word: word.to_owned() });
        }
    }
    Ok(())
}

/// The length (in chars) of a counted repetition `{n}`, `{n,}` or `{n,m}` at the start of `chars`.
fn counted_repetition(chars: &[char]) -> Option<usize> {
    let close = chars.iter().position(|&c| c == '}')?;
    let inner: String = chars[1..close].iter().collect();
    let (lo, hi) = match inner.split_once(',') {
        Some((lo, hi)) => (lo, Some(hi)),
        None => (inner.as_str(), None),
    };
    let digits = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit());
    (digits(lo.trim()) && hi.is_none_or(|h| h.trim().is_empty() || digits(h.trim()))).then_some(close + 1)
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Name(String),
    Op(char),
    /// `{lo,hi}` (regex form).
    Count(u32, Option<u32>),
    /// `(?:` (regex form).
    OpenGroup,
}

/// The parse tree, before the names become classes of letters.
#[derive(Debug)]
enum Node {
    Empty,
    Fail,
    Any,
    Name(usize),
    Concat(Vec<Node>),
    Alt(Vec<Node>),
    Rep { min: u32, max: Option<u32>, sub: Box<Node>, column: usize },
}

struct Parser<'a> {
    syntax: SpecSyntax,
    text: &'a str,
    toks: Vec<(usize, Tok)>,
    pos: usize,
    depth: usize,
    end_column: usize,
    names: Vec<String>,
}

impl Parser<'_> {
    fn error(&self, column: usize, message: String) -> Error {
        match self.syntax {
            SpecSyntax::Regex => Error::Regex { pattern: self.text.to_owned(), column, message },
            SpecSyntax::Language => Error::Language { expr: self.text.to_owned(), column, message },
        }
    }

    fn lex(&mut self) -> Result<(), Error> {
        let chars: Vec<char> = self.text.chars().collect();
        let regex = self.syntax == SpecSyntax::Regex;
        let mut i = 0;
        while i < chars.len() {
            let (col, c) = (i + 1, chars[i]);
            let tok = match c {
                c if c.is_whitespace() => {
                    i += 1;
                    continue;
                }
                '"' | '{' => {
                    if c == '{'
                        && regex
                        && let Some(len) = counted_repetition(&chars[i..])
                    {
                        let inner: String = chars[i + 1..i + len - 1].iter().collect();
                        let num = |s: &str| s.trim().parse::<u32>().ok();
                        let (lo, hi) = match inner.split_once(',') {
                            Some((lo, hi)) if hi.trim().is_empty() => (num(lo), None),
                            Some((lo, hi)) => (num(lo), Some(num(hi))),
                            None => (num(&inner), Some(num(&inner))),
                        };
                        let too_big = || format!("repetition count is more than the limit of {MAX_REPETITION}");
                        let lo = lo.ok_or_else(|| self.error(col, too_big()))?;
                        let hi = match hi {
                            Some(h) => Some(h.ok_or_else(|| self.error(col, too_big()))?),
                            None => None,
                        };
                        if hi.is_some_and(|h| h < lo) {
                            return Err(
                                self.error(col, format!("repetition range {{{lo},{}}} is empty", hi.unwrap_or(0)))
                            );
                        }
                        i += len;
                        self.toks.push((col, Tok::Count(lo, hi)));
                        continue;
                    }
                    let close = if c == '"' { '"' } else { '}' };
                    let Some(len) = chars[i + 1..].iter().position(|&d| d == close) else {
                        return Err(
                            self.error(col, format!("'{c}' opens a label name that is not closed by '{close}'"))
                        );
                    };
                    let name: String = chars[i + 1..i + 1 + len].iter().collect();
                    if name.is_empty() {
                        return Err(self.error(col, format!("empty label name '{c}{close}'")));
                    }
                    i += len + 2;
                    Tok::Name(name)
                }
                c if c.is_ascii_alphanumeric() || c == '_' => {
                    let word: String =
                        chars[i..].iter().take_while(|d| d.is_ascii_alphanumeric() || **d == '_').collect();
                    if !word.chars().all(|d| d.is_ascii_alphabetic()) {
                        return Err(self.error(
                            col,
                            format!(
                                "`{word}` is not a run of letters; bare letters are one-letter labels (AB is A then \
                                 B): write a multi-character name in braces or quotes, such as {{{word}}}"
                            ),
                        ));
                    }
                    i += 1;
                    Tok::Name(c.to_string())
                }
                '(' if regex && chars.get(i + 1) == Some(&'?') => {
                    if chars.get(i + 2) != Some(&':') {
                        return Err(
                            self.error(col, "flags '(?...)' are not supported in a spec with named labels".into())
                        );
                    }
                    i += 3;
                    Tok::OpenGroup
                }
                '(' | ')' | '*' | '+' => {
                    i += 1;
                    Tok::Op(c)
                }
                '|' | '?' | '.' if regex => {
                    i += 1;
                    Tok::Op(c)
                }
                'ε' | '∅' if !regex => {
                    i += 1;
                    Tok::Op(c)
                }
                '[' | '\\' | '^' | '$' if regex => {
                    return Err(self.error(
                        col,
                        format!(
                            "'{c}' (classes, escapes, anchors) is not supported in a spec with named labels; write \
                             alternatives as ({{a}}|{{b}})"
                        ),
                    ));
                }
                c => {
                    let hint = match (c, regex) {
                        ('|', false) => "; in the language form union is written '+'",
                        ('?' | '.' | '[' | '\\' | '^' | '$', false) => "; that is regex syntax (use the regex form)",
                        _ => "",
                    };
                    return Err(self.error(col, format!("unexpected '{c}'{hint}")));
                }
            };
            if let Tok::Name(name) = &tok
                && !self.names.contains(name)
            {
                self.names.push(name.clone());
            }
            self.toks.push((col, tok));
        }
        Ok(())
    }

    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|(_, t)| t)
    }

    fn column(&self) -> usize {
        self.toks.get(self.pos).map_or(self.end_column, |&(c, _)| c)
    }

    fn found(&self) -> String {
        match self.peek() {
            None => "the end of the spec".into(),
            Some(Tok::Name(n)) => format!("label '{n}'"),
            Some(Tok::Op(c)) => format!("'{c}'"),
            Some(Tok::Count(..)) => "a repetition count".into(),
            Some(Tok::OpenGroup) => "'(?:'".into(),
        }
    }

    fn union_op(&self) -> char {
        if self.syntax == SpecSyntax::Regex { '|' } else { '+' }
    }

    fn starts_atom(&self) -> bool {
        match self.peek() {
            Some(Tok::Name(_) | Tok::OpenGroup) => true,
            Some(Tok::Op(c)) => matches!(c, '(' | '.' | 'ε' | '∅'),
            _ => false,
        }
    }

    fn union(&mut self) -> Result<Node, Error> {
        let mut alts = vec![self.concat()?];
        while self.peek() == Some(&Tok::Op(self.union_op())) {
            self.pos += 1;
            alts.push(self.concat()?);
        }
        Ok(if alts.len() == 1 { alts.pop().unwrap_or(Node::Empty) } else { Node::Alt(alts) })
    }

    fn concat(&mut self) -> Result<Node, Error> {
        if !self.starts_atom() && self.syntax == SpecSyntax::Language {
            let what = "expected a label ({name}, \"name\" or a letter), '(', 'ε' or '∅'";
            return Err(self.error(self.column(), format!("{what}, found {}", self.found())));
        }
        let mut parts = Vec::new();
        while self.starts_atom() {
            parts.push(self.postfix()?);
        }
        Ok(if parts.len() == 1 { parts.pop().unwrap_or(Node::Empty) } else { Node::Concat(parts) })
    }

    fn postfix(&mut self) -> Result<Node, Error> {
        let mut node = self.atom()?;
        loop {
            let column = self.column();
            let (min, max) = match self.peek() {
                Some(Tok::Op('*')) => (0, None),
                Some(Tok::Op('+')) if self.syntax == SpecSyntax::Regex => (1, None),
                Some(Tok::Op('?')) => (0, Some(1)),
                Some(Tok::Count(lo, hi)) => (*lo, *hi),
                _ => return Ok(node),
            };
            self.pos += 1;
            node = Node::Rep { min, max, sub: Box::new(node), column };
        }
    }

    fn atom(&mut self) -> Result<Node, Error> {
        let column = self.column();
        let tok = self.peek().cloned();
        self.pos += 1;
        match tok {
            Some(Tok::Name(n)) => Ok(Node::Name(self.names.iter().position(|m| *m == n).unwrap_or(0))),
            Some(Tok::Op('.')) => Ok(Node::Any),
            Some(Tok::Op('ε')) => Ok(Node::Empty),
            Some(Tok::Op('∅')) => Ok(Node::Fail),
            _ => {
                if self.depth >= NEST_LIMIT {
                    return Err(self.error(column, format!("parentheses nested deeper than {NEST_LIMIT} levels")));
                }
                self.depth += 1;
                let inner = self.union()?;
                if self.peek() != Some(&Tok::Op(')')) {
                    let found = self.found();
                    return Err(self.error(self.column(), format!("expected ')' or an operator, found {found}")));
                }
                self.pos += 1;
                self.depth -= 1;
                Ok(inner)
            }
        }
    }
}

/// Rejects counted repetitions whose product along a nesting exceeds [`MAX_REPETITION`].
fn check_counts(node: &Node, outer: u64, err: &dyn Fn(usize, String) -> Error) -> Result<(), Error> {
    match node {
        Node::Rep { min, max, sub, column } => {
            let count = u64::from(max.unwrap_or(*min).max(*min).max(1));
            let total = outer.saturating_mul(count);
            if total > u64::from(MAX_REPETITION) {
                return Err(err(
                    *column,
                    format!("nested repetition counts multiply to {total}, more than the limit of {MAX_REPETITION}"),
                ));
            }
            check_counts(sub, total, err)
        }
        Node::Concat(v) | Node::Alt(v) => v.iter().try_for_each(|n| check_counts(n, outer, err)),
        _ => Ok(()),
    }
}

fn to_hir(node: &Node, classes: &[ClassBytes], any: &ClassBytes) -> Hir {
    match node {
        Node::Empty => Hir::empty(),
        Node::Fail => Hir::fail(),
        Node::Any => Hir::class(regex_syntax::hir::Class::Bytes(any.clone())),
        Node::Name(i) => Hir::class(regex_syntax::hir::Class::Bytes(classes[*i].clone())),
        Node::Concat(v) => Hir::concat(v.iter().map(|n| to_hir(n, classes, any)).collect()),
        Node::Alt(v) => Hir::alternation(v.iter().map(|n| to_hir(n, classes, any)).collect()),
        Node::Rep { min, max, sub, .. } => {
            Hir::repetition(Repetition { min: *min, max: *max, greedy: true, sub: Box::new(to_hir(sub, classes, any)) })
        }
    }
}

/// A named spec parsed against the model's label sets: its HIR over one byte per distinct valuation of the
/// names it uses, and that byte for every label set (`column`).
pub(crate) struct Compiled {
    pub(crate) hir: Hir,
    /// The byte of every label set of the alphabet.
    pub(crate) column: Vec<u8>,
    /// The distinct bytes, sorted.
    pub(crate) letters: Vec<u8>,
}

/// Parses `text` (a named spec, see [`uses_names`]) over the sorted, deduplicated label sets `sets`.
pub(crate) fn compile(syntax: SpecSyntax, text: &str, sets: &[Vec<String>]) -> Result<Compiled, Error> {
    let mut p = Parser {
        syntax,
        text,
        toks: Vec::new(),
        pos: 0,
        depth: 0,
        end_column: text.chars().count() + 1,
        names: Vec::new(),
    };
    p.lex()?;
    let node = p.union()?;
    if p.pos < p.toks.len() {
        let found = p.found();
        let message = if p.peek() == Some(&Tok::Op(')')) {
            "unmatched ')' (no '(' before it is open)".to_owned()
        } else {
            format!("expected a label, an operator or the end of the spec, found {found}")
        };
        return Err(p.error(p.column(), message));
    }
    check_counts(&node, 1, &|column, message| p.error(column, message))?;
    let mut model: Vec<&str> = sets.iter().flatten().map(String::as_str).collect();
    model.sort_unstable();
    model.dedup();
    if let Some(name) = p.names.iter().find(|n| model.binary_search(&n.as_str()).is_err()) {
        let props = if model.is_empty() { "none".to_owned() } else { model.join(", ") };
        return Err(Error::UnknownProp { prop: name.clone(), props, hint: String::new() });
    }
    // One byte per distinct valuation of the spec's names over the label sets.
    let mut valuations: Vec<Vec<bool>> = Vec::new();
    let mut column = Vec::with_capacity(sets.len());
    for set in sets {
        let val: Vec<bool> = p.names.iter().map(|n| set.binary_search(n).is_ok()).collect();
        let b = match valuations.iter().position(|v| *v == val) {
            Some(b) => b,
            None => {
                valuations.push(val);
                valuations.len() - 1
            }
        };
        let b = u8::try_from(b).map_err(|_| Error::Build {
            spec: text.to_owned(),
            message: "the labels it names occur in more than 256 combinations over the model's states".into(),
        })?;
        column.push(b);
    }
    let class = |bytes: Vec<u8>| ClassBytes::new(bytes.into_iter().map(|b| ClassBytesRange::new(b, b)));
    let classes: Vec<ClassBytes> = (0..p.names.len())
        .map(|j| class((0..valuations.len()).filter(|&b| valuations[b][j]).map(|b| b as u8).collect()))
        .collect();
    let letters: Vec<u8> = (0..valuations.len()).map(|b| b as u8).collect();
    let any = class(letters.clone());
    Ok(Compiled { hir: to_hir(&node, &classes, &any), column, letters })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Dfa, Letter};

    fn sets(s: &[&[&str]]) -> Vec<Vec<String>> {
        s.iter().map(|set| set.iter().map(|p| p.to_string()).collect()).collect()
    }

    /// Four label sets, one name each (the last with two), standing for the letters A, B, C, D.
    fn four() -> Vec<Vec<String>> {
        sets(&[&["p1_leader"], &["all_delivered"], &["quoted label"], &["goal", "x_y"]])
    }

    #[test]
    fn a_spec_over_names_has_the_table_of_the_same_spec_over_letters() {
        // Substituting A, B, C, D for the four sets' names must give the identical table (same construction,
        // same breadth-first numbering).
        let cases = [
            (
                SpecSyntax::Language,
                r#"({p1_leader}+{all_delivered}+"quoted label")*{goal}({goal}+"quoted label")*"#,
                "(A+B+C)*D(D+C)*",
            ),
            (SpecSyntax::Language, "{x_y} + ({p1_leader}{all_delivered})*∅ + ε", "D + (AB)*∅ + ε"),
            (SpecSyntax::Regex, r#"({p1_leader}|{all_delivered})+{goal}{2,3}"#, "(A|B)+D{2,3}"),
            (SpecSyntax::Regex, r#"(?:.*"quoted label")?{x_y}"#, "(?:[A-D]*C)?D"),
        ];
        for (syntax, named, letters) in cases {
            let a = Dfa::from_named(syntax, named, &four()).unwrap();
            let b = Dfa::parse(syntax, letters, b"ABCD").unwrap();
            assert_eq!(a.transitions(), b.transitions(), "{named} vs {letters}");
            assert_eq!(a.accepting(), b.accepting(), "{named} vs {letters}");
            assert!(a.is_ltl() && a.letter_props(Letter::new(3)) == Some(&["goal".to_owned(), "x_y".to_owned()][..]));
        }
    }

    #[test]
    fn an_atom_matches_every_state_that_carries_the_name() {
        // Letters: {a, b}, {b}, {} (a state may carry several names, or none). `{a}*{b}`: every letter but the
        // last carries a, the last carries b. Checked on every word of length <= 5 against that rule.
        let alphabet = sets(&[&["a", "b"], &["b"], &[]]);
        let dfa = Dfa::from_named(SpecSyntax::Regex, "{a}*{b}", &alphabet).unwrap();
        let carries = |l: usize, p: &str| alphabet[l].iter().any(|q| q == p);
        let mut words: Vec<Vec<usize>> = vec![vec![]];
        for len in 1..=5 {
            let mut next = Vec::new();
            for w in words.iter().filter(|w| w.len() == len - 1) {
                for l in 0..3 {
                    let mut v = w.clone();
                    v.push(l);
                    next.push(v);
                }
            }
            words.extend(next);
        }
        for w in &words {
            let expected =
                !w.is_empty() && w[..w.len() - 1].iter().all(|&l| carries(l, "a")) && carries(*w.last().unwrap(), "b");
            let letters: Vec<Letter> = w.iter().map(|&l| Letter::new(l)).collect();
            assert_eq!(dfa.accepts(&letters), expected, "{w:?}");
        }
        // A single letter is the one-letter name, and a run of letters a sequence of them.
        let ab = sets(&[&["A"], &["B"], &["AB"]]);
        let seq = Dfa::from_named(SpecSyntax::Language, "AB+{AB}", &ab).unwrap();
        assert!(seq.accepts(&[Letter::new(0), Letter::new(1)]) && seq.accepts(&[Letter::new(2)]));
        assert!(!seq.accepts(&[Letter::new(0)]));
    }

    #[test]
    fn the_papers_notation_is_not_named() {
        for (syntax, text) in [
            (SpecSyntax::Language, "(A+B+C)*D(D+C)*"),
            (SpecSyntax::Regex, "(A|B|C)*D(D|C)*"),
            (SpecSyntax::Regex, "A{2}B{1,3}C{2,}"),
            (SpecSyntax::Regex, ".*C.*"),
        ] {
            assert!(!uses_names(syntax, text), "{text}");
        }
        for (syntax, text) in [
            (SpecSyntax::Language, "{p}"),
            (SpecSyntax::Language, "A{2}"),
            (SpecSyntax::Regex, "\"x\""),
            (SpecSyntax::Regex, "A{p1}"),
        ] {
            assert!(uses_names(syntax, text), "{text}");
        }
    }

    #[test]
    fn bad_named_specs_are_one_line_errors() {
        let err = |syntax, text: &str| Dfa::from_named(syntax, text, &four()).unwrap_err().to_string();
        assert_eq!(
            err(SpecSyntax::Language, "{leader}*"),
            "the spec names proposition 'leader', which no state carries (propositions in the model: all_delivered, \
             goal, p1_leader, quoted label, x_y)"
        );
        let e = err(SpecSyntax::Language, "{goal}p1_leader");
        assert!(e.contains("column 7: `p1_leader` is not a run of letters") && e.contains("{p1_leader}"), "{e}");
        let e = err(SpecSyntax::Regex, "[AB]{goal}");
        assert!(e.starts_with("regex `[AB]{goal}` does not parse: column 1:") && e.contains("({a}|{b})"), "{e}");
        let e = err(SpecSyntax::Language, "({goal}+\"quoted label)");
        assert!(e.contains("column 9: '\"' opens a label name that is not closed"), "{e}");
        let e = err(SpecSyntax::Language, "{goal}|{x_y}");
        assert!(e.contains("column 7") && e.contains("union is written '+'"), "{e}");
        let e = err(SpecSyntax::Regex, "({goal}{2}){600}");
        assert!(e.contains("multiply to 1200"), "{e}");
        let e = err(SpecSyntax::Language, "({goal}");
        assert!(e.contains("column 8: expected ')'"), "{e}");
        let e = err(SpecSyntax::Language, "{}");
        assert!(e.contains("empty label name"), "{e}");
        assert!(!e.contains('\n'));
    }

    #[test]
    fn a_bare_multi_character_label_is_refused_outside_named_specs() {
        let props = ["A", "B", "goal", "p1_leader"];
        assert!(check_bare_names("(A+B)*D", &props).is_ok());
        let e = check_bare_names("(A|B)*goal", &props).unwrap_err().to_string();
        assert!(e.contains("`goal` bare") && e.contains("write {goal}"), "{e}");
        assert!(check_bare_names("p1_leader*", &props).is_err());
        // A run that is no label of the model is left to the letter checks.
        assert!(check_bare_names("AB", &props).is_ok());
    }

    #[test]
    fn ltl_takes_the_same_names() {
        let dfa = Dfa::from_ltl(r#"F p1_leader & F (all_delivered | "quoted label")"#, &four()).unwrap();
        let (a, b, c) = (Letter::new(0), Letter::new(1), Letter::new(2));
        assert!(dfa.accepts(&[a, b]) && dfa.accepts(&[c, a]) && !dfa.accepts(&[a, a]) && !dfa.accepts(&[b]));
    }
}
