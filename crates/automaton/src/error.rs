//! The crate's one error type.

/// Why a specification could not be turned into a [`Dfa`](crate::Dfa).
///
/// Messages are lowercase, name what was wrong and where, and say what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The alphabet has no letters.
    #[error("the alphabet is empty; expected at least one ascii letter (one per label symbol of the model)")]
    EmptyAlphabet,
    /// An alphabet entry is not an ASCII letter.
    #[error("alphabet entry {index} is {}, expected an ascii letter (A-Z or a-z)", show_byte(*.byte))]
    NonLetter {
        /// Position of the entry in the alphabet.
        index: usize,
        /// The offending byte.
        byte: u8,
    },
    /// A regex-form spec does not parse (regex-syntax's diagnosis).
    #[error("regex `{pattern}` does not parse: column {column}: {message}")]
    Regex {
        /// The pattern as given.
        pattern: String,
        /// 1-based column (in characters) where regex-syntax located the problem.
        column: usize,
        /// regex-syntax's description of the problem.
        message: String,
    },
    /// A language-form spec does not parse.
    #[error("language expression `{expr}` does not parse: column {column}: {message}")]
    Language {
        /// The expression as given.
        expr: String,
        /// 1-based column (in characters) of the offending character.
        column: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// The spec names a letter that does not occur in the alphabet.
    #[error("the spec names letter {}, which no state carries (letters in the model: {letters}){hint}", show_char(*.letter))]
    UnknownLetter {
        /// The letter the spec names (a byte `b` written as `\\xNN` in the regex form reads as `char::from(b)`).
        letter: char,
        /// The distinct letters of the alphabet, comma separated.
        letters: String,
        /// An optional hint (starts with `; `), e.g. about whitespace in the regex form.
        hint: String,
    },
    /// A character class of the spec matches no letter of the alphabet.
    #[error("the spec's class {class} matches no letter any state carries (letters in the model: {letters})")]
    UnknownClass {
        /// The class, written as ranges, e.g. `[0-9]`.
        class: String,
        /// The distinct letters of the alphabet, comma separated.
        letters: String,
    },
    /// An LTL formula does not parse.
    #[error("ltl formula `{formula}` does not parse: column {column}: {message}")]
    Ltl {
        /// The formula as given.
        formula: String,
        /// 1-based column (in characters) of the offending token.
        column: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// An LTL formula names a proposition that no letter of the alphabet contains.
    #[error("the spec names proposition '{prop}', which no state carries (propositions in the model: {props}){hint}")]
    UnknownProp {
        /// The proposition the formula names.
        prop: String,
        /// The distinct propositions of the alphabet, sorted and comma separated (`none` if there are none).
        props: String,
        /// An optional hint (starts with `; `), e.g. that `Fa` is a proposition, not `F a`.
        hint: String,
    },
    /// A regex- or language-form spec without names writes a multi-character label of the model bare: bare
    /// letters are one-letter labels in sequence (`AB` is `A` then `B`), so the name must be braced.
    #[error(
        "the spec writes `{word}` bare, which the regex and language forms read as one-letter labels in sequence \
         (AB is A then B), but the model has a label named '{word}': write {{{word}}} to name that label (or \
         parenthesise the letters)"
    )]
    BareName {
        /// The run of name characters, equal to a label of the model.
        word: String,
    },
    /// The alphabet of an LTL spec has no letters.
    #[error("the alphabet is empty; expected at least one proposition set (one per label symbol of the model)")]
    NoPropSets,
    /// The automaton could not be built (for example it exceeds the size limit).
    #[error("cannot build the dfa of `{spec}`: {message}")]
    Build {
        /// The spec as given.
        spec: String,
        /// What failed.
        message: String,
    },
}

/// A byte for messages: `'A'` when printable ASCII, `0x07` otherwise.
pub(crate) fn show_byte(b: u8) -> String {
    if b.is_ascii_graphic() || b == b' ' { format!("'{}'", b as char) } else { format!("0x{b:02x}") }
}

/// A character for messages: `'A'` when printable ASCII (or space), its escape otherwise.
pub(crate) fn show_char(c: char) -> String {
    if c.is_ascii_graphic() || c == ' ' { format!("'{c}'") } else { format!("{:?}", c) }
}
