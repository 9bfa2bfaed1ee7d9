//! Bad inputs of `lcmdp replay` and the policy files (the table of [`super`]).

#[allow(unused_imports)]
use super::{Case, FORK_TOML, args, case, fork, run_exp, text};

pub(super) fn cases() -> Vec<Case> {
    vec![]
}
