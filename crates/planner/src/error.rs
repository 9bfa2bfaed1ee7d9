//! The planner's one error type.

/// Why planning did not produce an answer. Every variant but [`Error::Internal`] is bad input (the `lcmdp`
/// binary exits 2 on those, 3 on `Internal`); the message is one line naming the file and the line or field.
///
/// An infeasible or unbounded problem is not an error: it is a [`crate::Plan`] whose solution carries a
/// diagnosis.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file is not valid TOML, or does not have the shape of an experiment (unknown key, wrong type).
    #[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Syntax {
        /// The file.
        file: String,
        /// The line of the problem, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A field has a value the planner cannot use.
    #[error("{file}: {field}: {message}")]
    Field {
        /// The experiment file (or `<experiment>` for one built in code).
        file: String,
        /// The field, as written in the file: `spec[1].min_probability`, `bound[0].cost`, `solver.max_iter`.
        field: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The model file is malformed (the model crate's error names its line).
    #[error("{0}")]
    Model(#[from] lcmdp::Error),
    /// The model's labels cannot be read as region letters (regex and language specs without names need one
    /// per state).
    #[error("{file}: {message} (or name the labels in the spec, {{name}} or \"name\", to read each state's label set)")]
    Letters {
        /// The model file.
        file: String,
        /// Which state has no region letter, or several.
        message: String,
    },
    /// No policy of the model reaches a goal state with probability 1 (the LP needs an absorbing model).
    #[error("{file}: {message}")]
    NotAbsorbing {
        /// The model file (`<model>` for one built in code).
        file: String,
        /// Which states are stuck.
        message: String,
    },
    /// The elevation map or the label raster cannot be read (the terrain crate's error names the file and line).
    #[error("{0}")]
    Map(terrain::Error),
    /// The terrain map, raster or world is malformed.
    #[error("{file}{}: {source}", field.as_ref().map(|f| format!(": {f}")).unwrap_or_default())]
    Terrain {
        /// The file.
        file: String,
        /// The field of the experiment file the problem is in, when it is in one.
        field: Option<String>,
        /// The terrain crate's error.
        #[source]
        source: terrain::Error,
    },
    /// A spec does not parse, or names a letter or proposition the model does not have.
    #[error("{file}: {field}: {source}")]
    Spec {
        /// The experiment file.
        file: String,
        /// `spec` or `spec[i]`.
        field: String,
        /// The automaton crate's error.
        #[source]
        source: automaton::Error,
    },
    /// The product could not be built (a size limit).
    #[error("product: {0}")]
    Product(#[from] product::Error),
    /// The solver refused the problem or its settings.
    #[error("{file}: solver: {source}")]
    Solver {
        /// The experiment file.
        file: String,
        /// The solver's error.
        #[source]
        source: lp_solver::Error,
    },
    /// Something failed that should not (a numerical failure of the evaluation, an inconsistent product): a bug.
    #[error("{stage}: {message}")]
    Internal {
        /// The stage that failed.
        stage: crate::Stage,
        /// What failed.
        message: String,
    },
}

impl Error {
    /// Whether this is bad input (exit 2) rather than an internal failure (exit 3).
    pub fn is_input(&self) -> bool {
        !matches!(self, Error::Internal { .. })
    }
}
