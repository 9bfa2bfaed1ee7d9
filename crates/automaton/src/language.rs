//! The paper's formal-language syntax, parsed by recursive descent into a regex-syntax [`Hir`].
//!
//! Grammar (whitespace between tokens is ignored):
//! ```text
//! union   := concat ('+' concat)*        '+' is UNION, not one-or-more
//! concat  := postfix postfix*            juxtaposition is concatenation
//! postfix := atom '*'*                   Kleene star
//! atom    := letter | 'ε' | '∅' | '(' union ')'
//! ```
//! `letter` is one ASCII letter (one region label), `ε` the empty word and `∅` the empty language.

use regex_syntax::hir::{Hir, Repetition};

use crate::Error;

/// Deepest nesting of parentheses accepted (the recursion is bounded so that no input overflows the stack).
pub(crate) const NEST_LIMIT: usize = 250;

/// Parses a language-form expression into a HIR that matches exactly its language, and the letters it names
/// (in order of appearance).
pub(crate) fn parse_language(expr: &str) -> Result<(Hir, Vec<u8>), Error> {
    let tokens = expr.chars().enumerate().filter(|(_, c)| !c.is_whitespace()).map(|(i, c)| (i + 1, c)).collect();
    let end_column = expr.chars().count() + 1;
    let mut p = Parser { expr, tokens, pos: 0, depth: 0, end_column, letters: Vec::new() };
    let hir = p.union(Context::Start)?;
    match p.peek() {
        None => Ok((hir, p.letters)),
        Some(')') => Err(p.error("unmatched ')' (no '(' before it is open)".to_owned())),
        Some(c) => Err(p.error(format!(
            "expected a letter, '(', '*', '+' or the end of the expression, found '{c}'{}",
            foreign_hint(c)
        ))),
    }
}

/// Where a concatenation starts: decides what the error message says when no atom follows.
#[derive(Clone, Copy)]
enum Context {
    Start,
    AfterOpen,
    AfterPlus,
}

struct Parser<'a> {
    expr: &'a str,
    /// Non-whitespace characters with their 1-based columns.
    tokens: Vec<(usize, char)>,
    pos: usize,
    depth: usize,
    end_column: usize,
    /// The letters named so far.
    letters: Vec<u8>,
}

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.tokens.get(self.pos).map(|&(_, c)| c)
    }

    fn column(&self) -> usize {
        self.tokens.get(self.pos).map_or(self.end_column, |&(col, _)| col)
    }

    fn error(&self, message: String) -> Error {
        Error::Language { expr: self.expr.to_owned(), column: self.column(), message }
    }

    fn found(&self) -> String {
        self.peek().map_or_else(|| "the end of the expression".to_owned(), |c| format!("'{c}'"))
    }

    fn union(&mut self, ctx: Context) -> Result<Hir, Error> {
        let mut alternatives = vec![self.concat(ctx)?];
        while self.peek() == Some('+') {
            self.pos += 1;
            alternatives.push(self.concat(Context::AfterPlus)?);
        }
        Ok(if alternatives.len() == 1 {
            alternatives.pop().expect("one alternative")
        } else {
            Hir::alternation(alternatives)
        })
    }

    fn concat(&mut self, ctx: Context) -> Result<Hir, Error> {
        if !self.peek().is_some_and(starts_atom) {
            let found = self.found();
            let message = match ctx {
                Context::Start => format!("expected a letter, '(', 'ε' or '∅', found {found}"),
                Context::AfterOpen => {
                    let hint = if self.peek() == Some(')') { " (write ε for the empty word)" } else { "" };
                    format!("expected a letter, '(', 'ε' or '∅' after '(', found {found}{hint}")
                }
                Context::AfterPlus => {
                    let hint = if matches!(self.peek(), None | Some(')' | '+' | '*')) {
                        "; in the language form '+' is union: for one-or-more write AA* (or use the regex form)"
                    } else {
                        ""
                    };
                    format!("expected a letter, '(', 'ε' or '∅' after '+', found {found}{hint}")
                }
            };
            return Err(self.error(message));
        }
        let mut parts = Vec::new();
        while self.peek().is_some_and(starts_atom) {
            parts.push(self.postfix()?);
        }
        Ok(Hir::concat(parts))
    }

    fn postfix(&mut self) -> Result<Hir, Error> {
        let hir = self.atom()?;
        // `A**` is `A*`: one repetition however many stars (a long run of stars nests nothing).
        let mut starred = false;
        while self.peek() == Some('*') {
            self.pos += 1;
            starred = true;
        }
        Ok(if starred {
            Hir::repetition(Repetition { min: 0, max: None, greedy: true, sub: Box::new(hir) })
        } else {
            hir
        })
    }

    fn atom(&mut self) -> Result<Hir, Error> {
        let c = self.peek().expect("atom() is called on an atom start");
        if c == '(' {
            if self.depth >= NEST_LIMIT {
                return Err(self.error(format!("parentheses nested deeper than {NEST_LIMIT} levels")));
            }
            self.depth += 1;
            self.pos += 1;
            let inner = self.union(Context::AfterOpen)?;
            if self.peek() != Some(')') {
                let found = self.found();
                let hint = self.peek().map_or("", foreign_hint);
                return Err(self.error(format!("expected a letter, '(', '*', '+' or ')', found {found}{hint}")));
            }
            self.pos += 1;
            self.depth -= 1;
            return Ok(inner);
        }
        self.pos += 1;
        Ok(match c {
            'ε' => Hir::empty(),
            '∅' => Hir::fail(),
            letter => {
                self.letters.push(letter as u8);
                Hir::literal([letter as u8])
            }
        })
    }
}

fn starts_atom(c: char) -> bool {
    c.is_ascii_alphabetic() || matches!(c, '(' | 'ε' | '∅')
}

/// A hint for characters that belong to the regex form.
fn foreign_hint(c: char) -> &'static str {
    match c {
        '|' => "; in the language form union is written '+' (or use the regex form)",
        '?' | '{' | '[' | '.' | '\\' | '^' | '$' => "; that is regex syntax (use the regex form)",
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(expr: &str) -> String {
        parse_language(expr).unwrap_err().to_string()
    }

    #[test]
    fn translates_to_the_equivalent_regex() {
        // regex-syntax prints a HIR as a regex; the translation of the paper's spec is its regex form.
        // (Hir::alternation turns a union of single letters into a class.)
        let (hir, letters) = parse_language("(A+B+C)*D(D+C)*").unwrap();
        assert_eq!(hir, regex_syntax::Parser::new().parse("[A-C]*D[CD]*").unwrap());
        assert_eq!(letters, b"ABCDDC");
        // Whitespace is ignored, a star binds tighter than concatenation, which binds tighter than union.
        assert_eq!(parse_language(" A B* + C ").unwrap().0, parse_language("(A(B)*)+C").unwrap().0);
    }

    #[test]
    fn plus_is_union_so_a_trailing_plus_is_an_error() {
        let e = err("A+");
        // Column 3 is just past "A+" (the end of the expression).
        assert!(e.contains("column 3: expected a letter, '(', 'ε' or '∅' after '+', found the end"), "{e}");
        assert!(e.contains("'+' is union"), "{e}");
        let e = err("(A+)B");
        assert!(e.contains("column 4:") && e.contains("found ')'"), "{e}");
    }

    #[test]
    fn errors_name_the_column_and_what_was_expected() {
        let e = err("(A+B+C)*D(D+C)*)");
        assert!(e.contains("column 16: unmatched ')'"), "{e}");
        let e = err("(A|B)");
        assert!(e.contains("column 3: expected a letter, '(', '*', '+' or ')', found '|'"), "{e}");
        assert!(e.contains("union is written '+'"), "{e}");
        let e = err("");
        assert!(e.contains("column 1: expected a letter, '(', 'ε' or '∅', found the end"), "{e}");
        let e = err("A ()");
        assert!(e.contains("column 4:") && e.contains("write ε"), "{e}");
        let e = err("*A");
        assert!(e.contains("column 1:") && e.contains("found '*'"), "{e}");
        let e = err("A?");
        assert!(e.contains("column 2:") && e.contains("regex syntax"), "{e}");
        let e = err("(A");
        assert!(e.contains("column 3:") && e.contains("or ')', found the end"), "{e}");
        // Columns count characters, not bytes: 'ε' is two bytes in UTF-8.
        let e = err("ε+ε+");
        assert!(e.contains("column 5:"), "{e}");
    }

    #[test]
    fn a_run_of_stars_is_one_star() {
        assert_eq!(parse_language(&format!("A{}", "*".repeat(100_000))).unwrap().0, parse_language("A*").unwrap().0);
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let deep = format!("{}A{}", "(".repeat(10_000), ")".repeat(10_000));
        let e = err(&deep);
        assert!(e.contains(&format!("column {}: parentheses nested deeper than 250", NEST_LIMIT + 1)), "{e}");
        let ok = format!("{}A{}", "(".repeat(NEST_LIMIT), ")".repeat(NEST_LIMIT));
        assert!(parse_language(&ok).is_ok());
    }
}
