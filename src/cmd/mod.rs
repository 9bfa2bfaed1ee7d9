//! The commands, one module each: its flags (a clap `Args` struct, passed whole) and what it does. Each returns
//! an [`Outcome`](crate::error::Outcome) or an [`Error`]; `main` turns both into the exit status.

use std::path::{Path, PathBuf};

use planner::Experiment;

use crate::error::Error;

pub(crate) mod collect;
pub(crate) mod replay;
pub(crate) mod run;
pub(crate) mod scaling;
pub(crate) mod schema;
pub(crate) mod sweep;
pub(crate) mod tradeoff;

/// The largest report.json read back (`lcmdp collect`, `lcmdp scaling`): a report has no per-state data, so
/// even a run at the grid limit writes a few hundred kB.
pub(crate) const MAX_REPORT_BYTES: u64 = 64 << 20;

/// `--method`: the solver method, overriding the experiment's `solver.method` ([`planner::Method`]): `lp` (the
/// LP, clarabel), `decomposition` (column generation priced by value iteration) or `auto`. (The variants have
/// no doc comments of their own: clap would show them and switch `--help` to its long layout.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    Lp,
    Decomposition,
    Auto,
}

impl Method {
    /// Its name in an experiment file's `solver.method`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Lp => "lp",
            Method::Decomposition => "decomposition",
            Method::Auto => "auto",
        }
    }
}

impl From<Method> for planner::Method {
    fn from(m: Method) -> planner::Method {
        match m {
            Method::Lp => planner::Method::Lp,
            Method::Decomposition => planner::Method::Decomposition,
            Method::Auto => planner::Method::Auto,
        }
    }
}

/// Command-line changes to the experiment.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct Overrides {
    /// `--size ROWS,COLS`: rescale a terrain experiment first.
    pub size: Option<(usize, usize)>,
    /// `--method`.
    pub method: Option<Method>,
    /// `--no-figures`.
    pub no_figures: bool,
}

/// Loads the experiment at `path` and applies the command-line overrides.
///
/// # Errors
/// [`Error::Input`] for a `--size` that does not apply, or the planner's error for the file.
pub(crate) fn load(path: &Path, overrides: Overrides) -> Result<Experiment, Error> {
    let mut exp = Experiment::load(path)?;
    if let Some((rows, cols)) = overrides.size {
        planner::rescale(&mut exp, rows, cols, true).map_err(|e| Error::Input(format!("--size: {e}")))?;
    }
    if let Some(m) = overrides.method {
        exp.solver.method = m.into();
    }
    if overrides.no_figures {
        exp.figures.enabled = false;
    }
    Ok(exp)
}

/// The files an experiment reads: the experiment file itself and its model (the DRN file, or the elevation map,
/// the label raster and the GeoJSON regions). No output may replace them (`lcmdp replay --out`), and no output folder removes them
/// as an earlier run's files.
pub(crate) fn input_files(path: &Path, exp: &Experiment) -> Vec<PathBuf> {
    let mut files = vec![path.to_path_buf()];
    match &exp.model {
        planner::ModelSource::Drn { path, .. } => files.push(path.clone()),
        planner::ModelSource::Terrain(t) => {
            files.push(t.map.clone());
            files.extend(t.label_raster.clone());
            files.extend(t.regions_geojson.as_ref().map(|g| g.path.clone()));
        }
        planner::ModelSource::Given(_) => {}
    }
    files
}

/// The default output folder of an experiment (or sweep, scaling) file: beside it, named after it without its
/// extension (for a file without one, its name with `_out` appended, so that the folder is never the file
/// itself).
pub(crate) fn default_out_dir(path: &Path) -> PathBuf {
    let dir = path.with_extension("");
    if dir == path {
        let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_else(|| "lcmdp".into());
        name.push("_out");
        path.with_file_name(name)
    } else {
        dir
    }
}

/// A text file of at most `limit` bytes through the planner's bounded reader (regular files only).
///
/// # Errors
/// The I/O error (a missing file, a fifo, a file over the limit, not UTF-8), for the caller to name the file.
pub(crate) fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    let bytes = lcmdp::files::read_bounded(path, limit)?;
    String::from_utf8(bytes).map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not valid UTF-8"))
}
