//! Bad inputs of `lcmdp tradeoff`: step counts, ranges, names (the table of [`super`]).

#[allow(unused_imports)]
use super::{Case, FORK_TOML, args, case, fork, run_exp, text};

pub(super) fn cases() -> Vec<Case> {
    vec![]
}
