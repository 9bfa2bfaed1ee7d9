//! Progress: the stages of the pipeline, and a small observer trait that front ends implement.

/// A stage of the pipeline, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Reading or building the model.
    Model,
    /// Building the DFA of every spec.
    Automata,
    /// Building the product of the model with the DFAs.
    Product,
    /// Pruning the product.
    Prune,
    /// Solving the occupation-measure LP (or its decomposition).
    Solve,
    /// Evaluating the policy exactly (and certifying it).
    Evaluate,
    /// Simulating trajectories.
    Simulate,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 7] =
        [Stage::Model, Stage::Automata, Stage::Product, Stage::Prune, Stage::Solve, Stage::Evaluate, Stage::Simulate];

    /// Its name: `model`, `automata`, `product`, `prune`, `solve`, `evaluation`, `simulation` (the keys of
    /// `timings` in the report).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Model => "model",
            Stage::Automata => "automata",
            Stage::Product => "product",
            Stage::Prune => "prune",
            Stage::Solve => "solve",
            Stage::Evaluate => "evaluation",
            Stage::Simulate => "simulation",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Told when each stage starts and ends. Every method has an empty default: implement what you need.
pub trait Observer: Sync {
    /// `stage` starts; `what` says what it works on, e.g. `building the product (2550 x 3 states)`.
    fn started(&self, stage: Stage, what: &str) {
        let _ = (stage, what);
    }

    /// `stage` ended after `seconds`.
    fn finished(&self, stage: Stage, seconds: f64) {
        let _ = (stage, seconds);
    }

    /// The decomposition finished a column-generation iteration (during [`Stage::Solve`]).
    fn solver_iteration(&self, iteration: &lp_solver::Iteration) {
        let _ = iteration;
    }
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {}
