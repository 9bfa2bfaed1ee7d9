//! `lcmdp schema`: the JSON Schema of report.json on stdout (what docs/report.schema.json holds).

use crate::error::{Error, Outcome};
use crate::output::print_stdout;

/// Prints the schema.
///
/// # Errors
/// [`Error::Internal`] if the schema does not serialise (a bug).
pub(crate) fn run() -> Result<Outcome, Error> {
    let text = serde_json::to_string_pretty(&planner::report::schema())
        .map_err(|e| Error::Internal(format!("report schema: {e}")))?;
    print_stdout(&format!("{text}\n"));
    Ok(Outcome::Success)
}
