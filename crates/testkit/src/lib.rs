//! Dev-only helpers shared by the tests and benches of the workspace (never a normal dependency).
//!
//! - [`random_model`]: the ONE seeded generator of random absorbing labeled models, configured by
//!   [`ModelOptions`] (number of states, choices and successors, goals, trap states, costs, labels, initial
//!   distribution). Every model it returns passes [`lcmdp::LcmdpBuilder::build`]'s checks.
//! - [`quadrant_grid`] and [`layered_terrain`]: deterministic grid worlds of any size, for tests and benches
//!   that need a terrain-like model.
//! - [`close`]: relative float comparison.
//!
//! Only `lcmdp` (the bottom layer) is used, so any crate of the workspace can take this as a dev-dependency.
//!
//! # Example
//! ```
//! use testkit::{CostSpec, ModelOptions, close, random_model};
//!
//! let options = ModelOptions {
//!     states: 5..=8,
//!     costs: vec![CostSpec::new("risk", 0.0..=1.0), CostSpec::new("length", 1.0..=1.0)],
//!     ..ModelOptions::default()
//! };
//! let m = random_model(7, &options);
//! assert!((5..=8).contains(&m.num_states()));
//! assert_eq!(m.cost_names(), ["risk", "length"]);
//! // The same seed gives the same model; the model is valid (the builder checked it).
//! assert_eq!(random_model(7, &options).num_transitions(), m.num_transitions());
//! assert!(m.validate().is_ok());
//! assert!(close(1.0, 1.0 + 1e-12, 1e-9) && !close(1.0, 1.1, 1e-9));
//! ```

#![deny(missing_docs)]

mod grids;
mod random;
pub mod schema;

pub use grids::{layered_terrain, quadrant_grid};
pub use random::{CostSpec, Goals, Initial, LabelMode, ModelOptions, random_model};

/// Whether `a` and `b` agree to `tol` relative to the larger of them, or absolutely below 1:
/// `|a - b| <= tol * max(1, |a|, |b|)`.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * 1f64.max(a.abs()).max(b.abs())
}
