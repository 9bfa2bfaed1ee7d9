//! Task specifications to complete, deterministic, minimal DFAs over a given alphabet of letters.
//!
//! A spec is either a regular language over region letters (one letter per state), written in one of two
//! [`SpecSyntax`]es, or an LTLf formula over named propositions (a set of them per state, see
//! [LTL specs](#ltl-specs) and the [`ltl`] module):
//! - [`SpecSyntax::Regex`]: standard regex syntax, e.g. `(A|B|C)*D(D|C)*` (`A+` is one-or-more `A`);
//! - [`SpecSyntax::Language`]: the paper's formal-language notation, e.g. `(A+B+C)*D(D+C)*`, where `+` is
//!   UNION, `*` Kleene star and juxtaposition concatenation (`A+` is an error, never one-or-more).
//!
//! The core type is [`Dfa`]: a flat transition table indexed by [`DfaState`] and [`Letter`] (typed `u32`
//! ids), the accepting flags and the dead state. A [`Letter`] is an index into the alphabet the DFA was
//! built over, which may repeat bytes (several label symbols sharing a region letter): `Letter::new(i)` always reads
//! `alphabet[i]`. The DFA accepts a word `a_0 .. a_T` iff the spec matches the whole string
//! `alphabet[a_0] .. alphabet[a_T]` (the empty word included). Errors are one type, [`Error`].
//!
//! # Construction
//! The spec is parsed to a regex-syntax HIR (regex-syntax's parser for the regex form, a small
//! recursive-descent parser for the language form), checked to name only letters of the alphabet, compiled to
//! an anchored, minimised regex-automata dense DFA for `(?:SPEC)$`, explored from its anchored start over the
//! alphabet's bytes (a state accepts iff its end-of-input transition is a match), minimised again over the
//! alphabet with Hopcroft's algorithm (restricting the alphabet can merge states) and numbered in
//! breadth-first order from the initial state `DfaState::new(0)`, so the output is deterministic.
//!
//! # LTL specs
//! [`Dfa::from_ltl`] takes a formula over named atomic propositions, e.g. `F (A & F B)` or `!c U goal`
//! (grammar, precedence and keywords in [`ltl`]: `!`, `X`, `F`, `G` prefix and tightest, then `U`/`W`/`R`
//! right-associative, `&`, `|`, `->` right-associative; `X F G U W R` are keywords, other words are
//! propositions, so `F a` needs the space: `Fa` is a proposition), and an alphabet of proposition SETS, one
//! per letter: the label sets that occur in the model (a handful even for large maps), so the DFA is built over
//! those only. Semantics are LTLf on the whole finite word (initial to goal state): `X φ` is false at the last
//! position, `G φ` there is just `φ`. [`ltl::Ltl::is_syntactically_cosafe`] says whether a formula is in the
//! paper's co-safe fragment; the rest is accepted under the same semantics. Construction: negation normal form,
//! formula progression to canonical DNFs over next-step obligations (one DFA state per DNF), then the same
//! Hopcroft minimisation and BFS numbering as for regexes, so equal languages give identical tables.
//! ```
//! use automaton::{Dfa, Letter, ltl::Ltl};
//!
//! // The model's label sets: region letters, and `goal` on the goal region.
//! let alphabet: Vec<Vec<String>> =
//!     [&["A"][..], &["B"], &["C"], &["D", "goal"]].iter().map(|s| s.iter().map(|p| p.to_string()).collect()).collect();
//! let spec = "(A | B | C) U (D & G (D | C))"; // the paper's (A+B+C)*D(D+C)*
//! assert!(!Ltl::parse(spec)?.is_syntactically_cosafe()); // G is outside the co-safe fragment
//! let dfa = Dfa::from_ltl(spec, &alphabet)?;
//! assert_eq!(dfa.transitions(), Dfa::from_regex("(A|B|C)*D(D|C)*", b"ABCD")?.transitions());
//! let d = dfa.letter_with_props(&["goal", "D"]).unwrap();
//! assert!(dfa.accepts(&[Letter::new(0), d]) && !dfa.accepts(&[d, Letter::new(0)]));
//!
//! let err = Dfa::from_ltl("F E", &alphabet).unwrap_err().to_string();
//! assert_eq!(err, "the spec names proposition 'E', which no state carries (propositions in the model: A, B, C, D, goal)");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! This crate knows nothing of MDPs: the product construction reads a [`Dfa`] through [`Dfa::next`],
//! [`Dfa::is_accepting`] and [`Dfa::dead`].
//!
//! # Example
//! The paper's spec: visit D after any A/B/C, then only C or D.
//! ```
//! use automaton::{Dfa, DfaState, Letter, SpecSyntax};
//!
//! let dfa = Dfa::parse(SpecSyntax::Language, "(A+B+C)*D(D+C)*", b"ABCD")?;
//! assert_eq!(dfa, Dfa::from_regex("(A|B|C)*D(D|C)*", b"ABCD")?);
//! assert_eq!(dfa.num_states(), 3); // q0: no D yet, q1: accepting, and the dead state
//! let (a, d) = (Letter::new(0), Letter::new(3));
//! assert_eq!(dfa.next(dfa.initial(), d), DfaState::new(1));
//! assert!(dfa.accepts(&[a, d, d]) && !dfa.accepts(&[a, d, a]) && !dfa.accepts(&[]));
//! assert_eq!(dfa.dead(), Some(dfa.run(&[d, a])));
//! assert_eq!(dfa.transitions().len(), dfa.num_states() * dfa.num_letters());
//!
//! // `A+` is one-or-more in a regex, but an incomplete union in the language form.
//! assert!(Dfa::from_regex("A+", b"AB")?.accepts(&[Letter::new(0), Letter::new(0)]));
//! let err = Dfa::from_language("A+", b"AB").unwrap_err().to_string();
//! assert!(err.contains("column 3: expected a letter"), "{err}");
//!
//! // A letter no state carries is an error.
//! let err = Dfa::from_regex("A*E", b"ABCD").unwrap_err().to_string();
//! assert_eq!(err, "the spec names letter 'E', which no state carries (letters in the model: A, B, C, D)");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod dfa;
mod error;
mod ids;
mod language;
pub mod ltl;
mod named;

pub use dfa::{Dfa, MAX_REPETITION, SIZE_LIMIT, SpecSyntax};
pub use error::Error;
pub use ids::{DfaState, Letter};
pub use named::{check_bare_names, uses_names};
