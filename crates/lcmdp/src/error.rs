//! The crate's one error type.

/// What can go wrong when building, validating, reading or writing a model.
///
/// Messages are lowercase, name the place (file and line, state, choice, cost) and say what was expected.
#[derive(Debug, thiserror::Error)]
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
    Initial(String),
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
    #[error("no state carries the goal label '{0}'")]
    NoGoalLabel(String),
    /// The arrays handed to [`crate::Lcmdp::from_parts`] do not fit together.
    #[error("inconsistent model arrays: {0}")]
    Shape(String),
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
