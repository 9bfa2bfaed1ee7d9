//! The crate's error type and the typed details of its variants.

use crate::{ActionId, ChoiceId, PropId, StateId, SymbolId};

/// What can go wrong when building, validating, reading or writing a model.
///
/// Messages are lowercase, name the place (file and line, state, choice, cost) and say what was expected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A choice's probabilities do not sum to one.
    #[error(
        "choice {choice} of state {state} (action '{action}'): probabilities sum to {sum}, expected 1 (tolerance 1e-9)"
    )]
    RowSum {
        /// The state owning the choice.
        state: u32,
        /// The choice (row of the transition matrix).
        choice: u32,
        /// The action name of the choice.
        action: String,
        /// The sum found.
        sum: f64,
    },
    /// A transition probability is negative, not finite, or points outside the model.
    #[error("choice {choice} of state {state}: {what}")]
    BadTransition {
        /// The state owning the choice.
        state: u32,
        /// The choice.
        choice: u32,
        /// What is wrong.
        what: String,
    },
    /// A cost is negative or not finite.
    #[error("cost '{cost}' of choice {choice} of state {state} is {value}, expected a finite number >= 0")]
    BadCost {
        /// The cost's name.
        cost: String,
        /// The state owning the choice.
        state: u32,
        /// The choice.
        choice: u32,
        /// The value found.
        value: f64,
    },
    /// The initial distribution is malformed.
    #[error("initial distribution: {0}")]
    Initial(#[from] InitialError),
    /// A transient (non-goal) state has no choice, so a trajectory could get stuck there.
    #[error("state {0} is not a goal state and has no choice (a trajectory would be stuck there)")]
    Deadlock(u32),
    /// A goal state has choices; goal states absorb and must have none.
    #[error("goal state {0} has choices; goal states absorb and must have none")]
    GoalWithChoices(u32),
    /// No goal state can be reached from an initial state.
    #[error("no goal state is reachable from initial state {0}")]
    GoalUnreachable(u32),
    /// The model has no goal state at all.
    #[error("the model has no goal state")]
    NoGoal,
    /// No state of a DRN file carries the label that marks goal states (see [`crate::drn::DrnOptions`]).
    #[error("no state carries the goal label '{label}'")]
    NoGoalLabel {
        /// The goal label looked for.
        label: String,
    },
    /// The arrays handed to [`crate::Lcmdp::from_parts`] (or a builder, labelling or policy) do not fit
    /// together.
    #[error("inconsistent model arrays: {0}")]
    Shape(#[from] ShapeError),
    /// A DRN file could not be parsed.
    #[error("{file}:{line}: {msg}")]
    Drn {
        /// The file name (or `<input>` when parsing a string).
        file: String,
        /// The 1-based line number.
        line: usize,
        /// What was expected.
        msg: String,
    },
    /// The model is valid but its DRN file makes it invalid (e.g. a bad row sum): the message names the file.
    #[error("{file}: {source}")]
    InFile {
        /// The file name.
        file: String,
        /// The underlying validation error.
        #[source]
        source: Box<Error>,
    },
    /// Reading or writing a file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file name.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// What is wrong with an initial distribution ([`Error::Initial`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InitialError {
    /// The distribution is empty.
    #[error("no initial state")]
    Empty,
    /// No state of a DRN file carries the label that marks initial states.
    #[error("no state carries the label '{label}'")]
    NoLabel {
        /// The label looked for (`init`).
        label: &'static str,
    },
    /// An initial state is not a state of the model.
    #[error("initial state {state} is outside the model ({num_states} states)")]
    Outside {
        /// The state.
        state: StateId,
        /// The number of states of the model.
        num_states: usize,
    },
    /// An initial probability is not a positive number.
    #[error("initial state {state} has probability {prob}, expected a number > 0")]
    Probability {
        /// The state.
        state: StateId,
        /// Its probability.
        prob: f64,
    },
    /// A state appears twice in the distribution.
    #[error("initial state {state} is listed twice")]
    Duplicate {
        /// The state.
        state: StateId,
    },
    /// The probabilities do not sum to one.
    #[error("probabilities sum to {sum}, expected 1 (tolerance 1e-9)")]
    Sum {
        /// The sum found.
        sum: f64,
    },
}

/// How the arrays of a model, labelling or policy fail to fit together ([`Error::Shape`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ShapeError {
    /// An array has the wrong number of entries.
    #[error("{what} has {found} entries, expected {expected}")]
    Length {
        /// The array (a field of [`crate::LcmdpParts`]).
        what: &'static str,
        /// The number of entries expected.
        expected: usize,
        /// The number found.
        found: usize,
    },
    /// `values` and `col_idx` differ in length.
    #[error("values and col_idx differ in length ({values} and {col_idx} entries)")]
    ValuesLength {
        /// Entries of `values`.
        values: usize,
        /// Entries of `col_idx`.
        col_idx: usize,
    },
    /// The labelling does not have one symbol per state.
    #[error("labels cover {found} states, expected {expected}")]
    LabelledStates {
        /// The number of states of the model.
        expected: usize,
        /// The number of states labelled.
        found: usize,
    },
    /// `row_groups` does not start at 0 or decreases.
    #[error("row_groups must start at 0 and be non-decreasing")]
    RowGroups,
    /// `row_ptr` does not start at 0, decreases, or does not end at the number of transitions.
    #[error("row_ptr must start at 0, be non-decreasing and end at the number of transitions")]
    RowPtr,
    /// A choice's action id has no name.
    #[error("action id {action} out of range ({num_actions} names)")]
    ActionOutOfRange {
        /// The action id.
        action: ActionId,
        /// The number of action names.
        num_actions: usize,
    },
    /// The successors of a choice are not sorted and unique.
    #[error("successors of choice {choice} are not sorted and unique")]
    UnsortedRow {
        /// The choice.
        choice: ChoiceId,
    },
    /// A choice moves to a state outside the model.
    #[error("choice {choice} moves to state {target}, outside the model ({num_states} states)")]
    ChoiceTargetOutside {
        /// The choice.
        choice: ChoiceId,
        /// The successor state.
        target: u32,
        /// The number of states of the model.
        num_states: usize,
    },
    /// A choice added to a builder moves to a state outside the model.
    #[error("a choice moves to state {target}, outside the model ({num_states} states)")]
    TargetOutside {
        /// The successor state.
        target: u32,
        /// The number of states of the model.
        num_states: usize,
    },
    /// A choice was added to a builder for a state outside the model.
    #[error("a choice of state {state}, outside the model ({num_states} states)")]
    ChoiceStateOutside {
        /// The state.
        state: u32,
        /// The number of states of the model.
        num_states: usize,
    },
    /// A label symbol names a proposition that does not exist.
    #[error("symbol names proposition {prop} but there are {num_props} propositions")]
    UnknownProp {
        /// The proposition.
        prop: PropId,
        /// The number of propositions.
        num_props: usize,
    },
    /// Two label symbols have the same proposition set.
    #[error("two symbols have the same proposition set")]
    DuplicateSymbol,
    /// A state's symbol does not exist.
    #[error("state {state} has symbol {symbol} but there are {num_symbols} symbols")]
    UnknownSymbol {
        /// The state.
        state: StateId,
        /// Its symbol.
        symbol: SymbolId,
        /// The number of symbols.
        num_symbols: usize,
    },
    /// A policy does not have one list per state.
    #[error("policy covers {found} states, expected {expected}")]
    PolicyStates {
        /// The number of states of the model.
        expected: usize,
        /// The number of lists given.
        found: usize,
    },
    /// A policy gives a state a choice of another state.
    #[error("policy gives state {state} choice {choice}, which belongs to another state")]
    ForeignChoice {
        /// The state.
        state: StateId,
        /// The choice.
        choice: ChoiceId,
    },
    /// A policy gives a choice a negative or non-finite probability.
    #[error("policy gives choice {choice} of state {state} probability {prob}")]
    PolicyProbability {
        /// The state.
        state: StateId,
        /// The choice.
        choice: ChoiceId,
        /// The probability.
        prob: f64,
    },
    /// A policy gives a transient state no positive probability.
    #[error("policy gives transient state {state} no action")]
    PolicyNoAction {
        /// The state.
        state: StateId,
    },
}
