//! The plan as a robot runs it: a finite-memory controller over the ORIGINAL model, written to and read from
//! `policy.json` (format `lcmdp-policy`, version 2, or 3 with budget counters; [`PolicyFile`]) and
//! `policy.csv`.
//!
//! The controller's memory is the tuple of DFA states, one per spec, then the value of each budget counter
//! (the units of a cost spent so far, for chance bounds: [`CounterMachine`]). It starts at each DFA's initial
//! state advanced by the label of the initial model state, the counters at 0 ([`Controller::start`]); after
//! each move it advances every DFA by the label of the state just entered and every counter by the units of
//! the action taken ([`Controller::observe`]); in a model state with a memory
//! it draws one of the state's named actions from the plan's distribution ([`Controller::act`]). The file
//! holds the DFAs' tables over the model's label alphabet and one rule per reachable non-goal (state, memory)
//! of the product; rules whose state the optimal occupation measure never reaches carry the documented
//! fallback action (the one most likely to move one hop closer to a goal) and `fallback: true`.
//!
//! A file is tied to its model by the model's size and a content hash ([`model_hash`]): loading it against
//! another model is an error.
//!
//! # A robot loop
//! ```
//! # use std::sync::Arc;
//! # use lcmdp::{LcmdpBuilder, StateId};
//! # use planner::{Experiment, ModelSource, Objective, Spec, SpecForm};
//! use planner::controller::{Controller, PolicyFile};
//! use rand::{Rng, SeedableRng};
//! # let s = StateId::new;
//! # let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
//! # b.add_choice(s(0), "short", &[(s(1), 1.0)], &[1.0, 1.0]);
//! # b.add_choice(s(0), "long", &[(s(2), 1.0)], &[2.0, 1.0]);
//! # b.add_choice(s(2), "go", &[(s(3), 1.0)], &[3.0, 1.0]);
//! # b.set_goal(s(1)).set_goal(s(3)).set_initial(&[(s(0), 1.0)]);
//! # for (x, l) in [(0, "A"), (1, "B"), (2, "C"), (3, "D")] { b.add_label(s(x), l); }
//! # let model = b.build()?;
//! # let exp = Experiment::new(ModelSource::Given(Arc::new(model.clone())), Objective::Minimize("risk".into()))
//! #     .with_spec(Spec::new("task", SpecForm::Language("(A+B+C)*D(D+C)*".into()), 0.7));
//! # let plan = planner::plan(&exp)?;
//! // The fork of the crate example: the plan takes `long` with probability 0.7.
//! let file: PolicyFile = plan.policy_file()?;
//! let controller = Controller::new(file, &model)?; // or Controller::load(path, &model)
//! let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
//! let (mut long, runs) = (0, 1000);
//! for _ in 0..runs {
//!     let mut state = StateId::new(0);
//!     let mut memory = controller.start(state);
//!     while let Some(action) = controller.act(state, &memory, &mut rng) {
//!         long += (action.name == "long") as usize;
//!         // The robot executes the action; here the model says where it lands.
//!         let (next, probs) = model.successors(action.choice);
//!         let u: f64 = rng.random();
//!         let mut acc = 0.0;
//!         let k = probs.iter().position(|p| { acc += p; u < acc }).unwrap_or(probs.len() - 1);
//!         state = StateId::new(next[k] as usize);
//!         controller.observe(action.choice, state, &mut memory);
//!     }
//!     // At a goal: did the task hold?
//!     let _ = controller.accepting(&memory, 0);
//! }
//! assert!((long as f64 / runs as f64 - 0.7).abs() < 0.05);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod file;
mod replay;
mod run;

pub use file::{
    ActionProbability, CounterMachine, MAX_POLICY_BYTES, ModelFingerprint, PLANS_FORMAT, POLICY_FORMAT, POLICY_VERSION,
    PlansFile, PolicyFile, Rule, SpecMachine, WeightedPlan, Written, model_hash, read_file,
};
pub use replay::{ReplayChance, ReplayReport, ReplaySimulation, replay, simulate, simulate_mixture};
pub use run::{Action, Controller, Loaded, Memory, MixtureController, load};
