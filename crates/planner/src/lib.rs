//! The planner as a library: one pipeline that every front end calls.
//!
//! An [`Experiment`] says what to plan on (a DRN file, a terrain map, or a model built in code), which tasks
//! ([`Spec`]: regex, formal language or LTLf, each with a probability bound), which [`Objective`] and which
//! cost [`Bound`]s, and the settings. [`plan`] runs the stages of the [`Pipeline`], model -> automata ->
//! product -> prune -> solve -> evaluate and certify -> simulate, and returns a typed [`Plan`]: the sizes, the
//! solution with its optimal randomized policy, the [`Certificate`], the exact evaluation, the simulation and
//! the timings. [`Plan::report`] turns it into the versioned [`Report`] that `lcmdp run` writes as report.json
//! (its JSON Schema: [`report::schema`]). Each stage is also callable on its own ([`Pipeline::model`],
//! [`Pipeline::product`], ...), and an [`Observer`] hears when each starts and ends.
//!
//! Infeasible and unbounded problems are plans whose solution carries a diagnosis; [`Error`] is for bad input
//! (and, as [`Error::Internal`], for bugs).
//!
//! # Example
//! The fork of `configs/fork.toml`, built in code: from state 0 (region A), `short` reaches goal 1 (B) at risk
//! 1; `long` goes through 2 (C) to goal 3 (D) at risk 2 + 3. The task `(A+B+C)*D(D+C)*` holds only on the long
//! way, so Pr >= 0.7 forces `pi(long | 0) = 0.7`: risk `0.3 * 1 + 0.7 * 5 = 3.8`, and the task's dual is
//! `5 - 1 = 4`.
//! ```
//! use std::sync::Arc;
//! use lcmdp::{LcmdpBuilder, StateId};
//! use planner::{Experiment, ModelSource, Objective, Spec, SpecForm};
//!
//! let s = StateId::new;
//! let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
//! b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
//! b.add_choice(s(0), "long", &[(s(2), 1.0)], &[2.0, 1.0]);
//! b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
//! b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
//! for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] { b.add_label(s(x), l); }
//! let model = b.build()?;
//!
//! let exp = Experiment::new(ModelSource::Given(Arc::new(model)), Objective::Minimize("risk".into()))
//!     .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 0.7))
//!     .with_bound("length", 140.0);
//! let plan = planner::plan(&exp)?;
//! assert!(plan.is_optimal());
//! assert!((plan.solution.objective - 3.8).abs() < 1e-6);
//! assert!((plan.solution.reach_duals[0] - 4.0).abs() < 1e-5);
//!
//! // The policy lives on the product; at the initial product state it mixes long (0.7) and short (0.3).
//! let policy = plan.policy().unwrap();
//! let start = plan.product.model().initial()[0].0;
//! let (choices, probs) = policy.distribution(start);
//! assert_eq!(choices.len(), 2);
//! let pm = plan.product.model();
//! let p_long: f64 = choices.iter().zip(probs).filter(|(c, _)| pm.action_name(**c) == "long").map(|(_, p)| p).sum();
//! assert!((p_long - 0.7).abs() < 1e-6);
//!
//! // The exact evaluation agrees, and the certificate proves the policy optimal and within the bounds.
//! assert!((plan.evaluation.as_ref().unwrap().costs[0] - 3.8).abs() < 1e-9);
//! assert!(plan.certificate.as_ref().unwrap().certified);
//! let report = plan.report();
//! assert_eq!(report.lp.specs["task"].probability.map(|p| (p * 1e6).round() / 1e6), Some(0.7));
//!
//! // The same from the shipped experiment file.
//! let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/fork.toml");
//! let from_file = planner::plan(&Experiment::load(std::path::Path::new(file))?)?;
//! assert!((from_file.solution.objective - 3.8).abs() < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod attempts;
mod certificate;
pub mod controller;
mod error;
pub mod experiment;
mod export;
mod observer;
pub mod parameter;
mod pipeline;
pub mod report;
mod rescale;
pub mod study;
pub mod sweep;
pub mod tail;
mod task;
pub mod tradeoff;

pub use attempts::{Attempt, Certified, LP_RETRY_MAX_VARIABLES, MIN_LP_TOLERANCE, Outcome};
pub use certificate::Certificate;
pub use error::Error;
pub use experiment::{Bound, Experiment, Method, ModelSource, Objective, PruneMode, Spec, SpecForm};
pub use export::within_label;
pub use observer::{Observer, Silent, Stage};
pub use parameter::{Parameter, Slot};
pub use pipeline::{Model, Pipeline, Plan, Rounding, Timings, plan, product_mode};
pub use report::Report;
pub use rescale::{rescale, rescale_cell};
pub use study::{Study, StudyFlags, TradeoffSettings};
pub use task::{SourceKind, Task, TaskBound, TaskSpec};

#[cfg(test)]
mod tests;
