//! The crate's one error type.

use lcmdp::CostId;

/// A malformed problem or setting, or a method that could not go on. Infeasible, unbounded and unfinished
/// solves are *not* errors: they are an [`crate::LpStatus`] with a [`crate::Diagnosis`].
///
/// Messages are one lowercase line; those of malformed input name the offending field (and bound) and say what
/// was expected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A cost id (objective or bound) is not a cost of the model.
    #[error("{what}: cost id {cost} is not a cost of the model (it has {num_costs} costs)")]
    UnknownCost {
        /// Where the id was found (`objective`, `bound 2`).
        what: String,
        /// The id found.
        cost: CostId,
        /// How many costs the model has.
        num_costs: usize,
    },
    /// A cost bound's maximum is NaN or infinite.
    #[error("bound {index} on cost '{cost}': maximum is {value}, expected a finite number")]
    BadBound {
        /// Position of the bound in [`crate::LpProblem::bounds`].
        index: usize,
        /// The cost's name.
        cost: String,
        /// The value found.
        value: f64,
    },
    /// A reach bound's minimum probability is not in `[0, 1]`.
    #[error("reach bound {index} ('{name}'): min_probability is {value}, expected a number in [0, 1]")]
    BadProbability {
        /// Position of the bound in [`crate::LpProblem::reach`].
        index: usize,
        /// The bound's name.
        name: String,
        /// The value found.
        value: f64,
    },
    /// A mask (reach target or `keep_choice`) has the wrong length.
    #[error("{what}: mask has {len} entries, expected {expected}")]
    MaskLength {
        /// Which mask (`keep_choice`, `reach bound 0 ('acc') target`).
        what: String,
        /// Its length.
        len: usize,
        /// The expected length (states for a target, choices for `keep_choice`).
        expected: usize,
    },
    /// A setting of [`crate::LpSettings`] is out of range.
    #[error("settings: {field} is {value}, expected {expected}")]
    Settings {
        /// The field of [`crate::LpSettings`] (`max_iter`, `tol`, `time_limit`, `gap_tolerance`, `max_sweeps`,
        /// `zero_occupation`).
        field: &'static str,
        /// The value found, as written.
        value: String,
        /// What was expected (`a number in (0, 1)`).
        expected: &'static str,
    },
    /// [`crate::Method::Decomposition`] was asked to maximise.
    #[error(
        "method 'decomposition' minimises only (its pricing step is a shortest-path problem); use method 'lp' or \
         'auto' to maximise"
    )]
    DecompositionCannotMaximize,
    /// The decomposition's occupation measure of a deterministic policy did not converge within
    /// [`crate::LpSettings::max_sweeps`] Gauss-Seidel sweeps.
    #[error(
        "decomposition: the occupation measure of {policy} did not converge in {max_sweeps} sweeps; raise \
         solver.max_sweeps"
    )]
    NotConverged {
        /// Which policy (`an initial policy`, `a pricing policy`, `a column of the mixture`).
        policy: &'static str,
        /// The limit.
        max_sweeps: usize,
    },
    /// Clarabel rejected an assembled LP (a bug in this crate, reported rather than panicking).
    #[error("clarabel rejected the {lp}: {message}")]
    Clarabel {
        /// Which LP: `lp` (the occupation-measure LP) or `master lp` (the decomposition's).
        lp: &'static str,
        /// Clarabel's message.
        message: String,
    },
    /// Writing the MPS export failed (see [`crate::write_mps`]).
    #[error("writing the mps export: {0}")]
    Write(#[source] std::io::Error),
    /// The extracted policy could not be built (a bug in this crate, reported rather than panicking).
    #[error("policy extraction: {0}")]
    Policy(#[from] lcmdp::Error),
}
