//! Absorbing labeled constrained Markov decision processes (LCMDPs), the vocabulary of the whole planner.
//!
//! A model ([`Lcmdp`]) has states, *choices* grouped by state (one per enabled action), a sparse transition
//! matrix in CSR form whose rows are choices and whose columns are successor states, named non-negative costs
//! (one column of a dense choice-by-cost matrix per cost), a labelling ([`Labels`]: atomic propositions, the
//! alphabet of distinct proposition sets, and one symbol per state), an initial distribution and a set of
//! absorbing goal states. A trajectory ends when it first enters a goal state, and no cost is paid there.
//!
//! Every later stage speaks this type: the product of a model with a DFA is again an [`Lcmdp`], pruning and
//! the linear program work on any [`Lcmdp`]. Indices that cross crate boundaries are typed ([`StateId`],
//! [`ChoiceId`], [`CostId`], ...), `u32` inside.
//!
//! Models are built with [`LcmdpBuilder`] (state by state), from raw arrays with [`Lcmdp::from_parts`], or
//! read from Storm's explicit DRN format with [`drn::read_drn`]; [`drn::write_drn`] writes them back, so
//! models move between this project and Storm / stormpy.
//!
//! # Example
//! A two-action model: from state 0, `safe` reaches the goal in one step at risk 1, `fast` at risk 0 but only
//! with probability 1/2 (otherwise it stays).
//! ```
//! use lcmdp::{LcmdpBuilder, StateId};
//!
//! let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
//! b.add_choice(StateId::new(0), "safe", &[(StateId::new(1), 1.0)], &[1.0, 1.0]);
//! b.add_choice(StateId::new(0), "fast", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[0.0, 1.0]);
//! b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
//! b.add_label(StateId::new(0), "A").add_label(StateId::new(1), "B").add_label(StateId::new(1), "goal");
//! let model = b.build()?;
//! assert_eq!(model.num_choices(), 2);
//! assert_eq!(model.choice_range(StateId::new(0)), 0..2);
//! assert_eq!(model.choices(StateId::new(0)).map(usize::from).collect::<Vec<_>>(), [0, 1]);
//! assert_eq!(model.states().filter(|&s| model.is_goal(s)).collect::<Vec<_>>(), [StateId::new(1)]);
//! assert_eq!(model.successors(lcmdp::ChoiceId::new(1)), (&[0u32, 1][..], &[0.5, 0.5][..]));
//! assert_eq!(model.labels().region_letters()?, vec![b'A', b'B']);
//!
//! // A row that does not sum to one is an error that names the choice.
//! let mut bad = LcmdpBuilder::new(2, &["risk"]);
//! bad.add_choice(StateId::new(0), "go", &[(StateId::new(1), 0.9)], &[1.0]);
//! bad.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
//! let err = bad.build().unwrap_err().to_string();
//! assert!(err.contains("choice 0 of state 0") && err.contains("sum to 0.9"), "{err}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod drn;
mod error;
pub mod files;
mod ids;
mod model;
mod policy;
mod sequential;

/// The iterator of consecutive ids that [`StateId::range`], [`Lcmdp::states`] and [`Lcmdp::choices`] return.
pub use ::ids::IdRange;
pub use error::{Error, InitialError, ShapeError};
pub use ids::{ActionId, ChoiceId, CostId, PropId, StateId, SymbolId};
pub use model::{Labels, Lcmdp, LcmdpBuilder, LcmdpParts, ROW_SUM_TOLERANCE};
pub use policy::{Policy, hop_distance_to_goal};
pub use sequential::SequentialFaer;
