//! Bad inputs of `lcmdp run` and the experiment file: sizes, slack bounds, the output folder (the table of [`super`]).

#[allow(unused_imports)]
use super::{Case, FORK_TOML, args, case, fork, run_exp, text};

pub(super) fn cases() -> Vec<Case> {
    vec![]
}
