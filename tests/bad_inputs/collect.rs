//! Bad inputs of `lcmdp collect`: jobs.json and the points' reports (the table of [`super`]).

#[allow(unused_imports)]
use super::{Case, FORK_TOML, args, case, fork, run_exp, text};

pub(super) fn cases() -> Vec<Case> {
    vec![]
}
