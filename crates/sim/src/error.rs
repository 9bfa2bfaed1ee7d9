//! The crate's error type.

use lcmdp::StateId;

/// What can go wrong when evaluating or simulating a policy.
///
/// Every variant is a problem with the input (a policy, mask, product or configuration that does not fit the
/// model) or a numerical failure of the linear solve; none is a bug to be hidden. Messages are lowercase and
/// name the state, mask or field at fault and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The policy was built for a model with a different number of states.
    #[error("the policy covers {policy} states, but the model has {model} states")]
    PolicyStates {
        /// States the policy covers.
        policy: usize,
        /// States of the model.
        model: usize,
    },
    /// A transient state gets no action from the policy, so a trajectory would be stuck there.
    #[error("the policy gives transient state {state} no action")]
    NoAction {
        /// The state.
        state: u32,
    },
    /// The policy gives a state a choice that the model does not list for it.
    #[error(
        "the policy gives state {state} choice {choice}, but the model's choices of state {state} are {start}..{end}"
    )]
    ForeignChoice {
        /// The state.
        state: u32,
        /// The offending choice.
        choice: u32,
        /// First choice of the state.
        start: u32,
        /// One past the last choice of the state (equal to `start` for a goal state, which has none).
        end: u32,
    },
    /// A choice of the model has no successor (its row is empty), so it cannot be sampled or evaluated.
    #[error("choice {choice} of state {state} has no successor (expected a probability distribution)")]
    EmptyRow {
        /// The state owning the choice.
        state: u32,
        /// The choice.
        choice: u32,
    },
    /// The policy is improper: from some state that the policy reaches, it never reaches a goal state.
    #[error("the policy never reaches a goal from state {state} (reachable under the policy)")]
    Improper {
        /// A reachable state from which no goal state is reachable under the policy.
        state: u32,
    },
    /// A target mask has the wrong length.
    #[error("target mask {target} has {got} entries, expected one per model state ({expected})")]
    TargetLength {
        /// Index of the mask in the `targets` argument.
        target: usize,
        /// Entries found.
        got: usize,
        /// States of the model.
        expected: usize,
    },
    /// A target mask marks a transient state; targets are sets of absorbing (goal) states.
    #[error("target mask {target} marks state {state}, which is not a goal state (targets must be absorbing)")]
    TargetNotAbsorbing {
        /// Index of the mask in the `targets` argument.
        target: usize,
        /// The transient state it marks.
        state: u32,
    },
    /// The sparse LU factorisation of the occupation system failed.
    #[error("sparse lu factorisation of the {size}-state occupation system failed: {reason}")]
    Factorization {
        /// Unknowns of the system.
        size: usize,
        /// faer's reason.
        reason: String,
    },
    /// The solve produced a value that is not finite (a numerically singular system).
    #[error(
        "the occupation of state {state} came out as {value} (numerically singular system of {size} states), expected a finite number >= 0"
    )]
    Singular {
        /// The state whose occupation is not finite.
        state: u32,
        /// The value computed.
        value: f64,
        /// Unknowns of the system.
        size: usize,
    },
    /// The iterative evaluation hit its sweep limit before its rigorous error bound reached the tolerance.
    #[error(
        "the iterative evaluation of the {size}-state {system} system did not converge within {sweeps} sweeps: \
         its error bound reached {bound:.3e}, expected at most {tol:e} (raise max_sweeps or use the lu)"
    )]
    NotConverged {
        /// Which system: `occupation` or `expected-steps`.
        system: &'static str,
        /// Unknowns of the system.
        size: usize,
        /// Sweeps done.
        sweeps: usize,
        /// The (relative) bound reached at the last check.
        bound: f64,
        /// The bound asked for.
        tol: f64,
    },
    /// An evaluation setting is out of range.
    #[error("evaluation settings: {field} is {value}, expected {expected}")]
    Settings {
        /// The field of [`crate::EvalSettings`].
        field: &'static str,
        /// Its value, as written.
        value: String,
        /// The range expected.
        expected: &'static str,
    },
    /// The product does not belong to the model handed to the simulator.
    #[error("the product does not fit the model: {0}")]
    ProductMismatch(#[from] ProductMismatch),
    /// A simulation setting is out of range.
    #[error("simulation config: {field} is {value}, expected {expected}")]
    Config {
        /// The field of [`crate::SimConfig`].
        field: &'static str,
        /// Its value, as written.
        value: String,
        /// The range expected.
        expected: &'static str,
    },
}

/// How a product fails to fit the model handed to the simulator ([`Error::ProductMismatch`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProductMismatch {
    /// The product reads another number of label symbols than the model has.
    #[error("the product reads {product} label symbols, the model has {model}")]
    SymbolCount {
        /// Symbols the product reads.
        product: usize,
        /// Symbols of the model.
        model: usize,
    },
    /// A product state stands for a state outside the model.
    #[error(
        "product state {product_state} stands for model state {model_state}, but the model has {num_states} states"
    )]
    OriginOutside {
        /// The product state.
        product_state: StateId,
        /// The model state it stands for.
        model_state: StateId,
        /// States of the model.
        num_states: usize,
    },
    /// A product state is a goal state and its model state not, or the other way round.
    #[error("product state {product_state} and model state {model_state} disagree on being a goal state")]
    GoalDisagrees {
        /// The product state.
        product_state: StateId,
        /// The model state it stands for.
        model_state: StateId,
    },
    /// A product state has another number of choices than its model state.
    #[error(
        "product state {product_state} has {product_choices} choices, but its model state {model_state} has \
         {model_choices}"
    )]
    ChoiceCount {
        /// The product state.
        product_state: StateId,
        /// The model state it stands for.
        model_state: StateId,
        /// Choices of the product state.
        product_choices: usize,
        /// Choices of the model state.
        model_choices: usize,
    },
    /// The product model has no initial state.
    #[error("the model has no initial state")]
    NoInitial,
}
