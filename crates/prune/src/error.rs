//! The crate's one error type.

use lcmdp::StateId;

/// What the checks of this crate find wrong with a model.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No policy reaches a goal state with probability 1 (see [`check_absorbing`](crate::check_absorbing)).
    #[error(
        "no policy reaches a goal state with probability 1: every policy reaches, with positive probability, \
         states from which no goal state is reachable{}; make such states goals or give them a way out",
        example(.stuck, .labels)
    )]
    NotAbsorbing {
        /// The witness: the states reachable from an initial state from which no goal state is reachable, in
        /// increasing order.
        stuck: Vec<StateId>,
        /// The labels (proposition names) of the first of them.
        labels: Vec<String>,
    },
}

/// ` (e.g. state 4, labels A trap; 3 such states)`, or nothing without a stuck state.
fn example(stuck: &[StateId], labels: &[String]) -> String {
    stuck.first().map_or_else(String::new, |s| {
        let labels = if labels.is_empty() { String::new() } else { format!(", labels {}", labels.join(" ")) };
        let more = if stuck.len() == 1 { String::new() } else { format!("; {} such states", stuck.len()) };
        format!(" (e.g. state {s}{labels}{more})")
    })
}
