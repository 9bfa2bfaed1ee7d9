//! Checks of a problem's ids, masks and numbers, and of the settings, before anything is built.

use lcmdp::CostId;

use crate::{Error, LpProblem, LpSettings};

/// Checks the problem (see [`validate_problem`]) and the settings.
pub(crate) fn validate(problem: &LpProblem<'_>, settings: &LpSettings) -> Result<(), Error> {
    validate_problem(problem)?;
    validate_settings(settings)
}

/// Checks every field of `settings` against its documented range.
pub(crate) fn validate_settings(settings: &LpSettings) -> Result<(), Error> {
    let bad =
        |field: &'static str, value: String, expected: &'static str| Err(Error::Settings { field, value, expected });
    const OPEN_UNIT: &str = "a number in (0, 1)";
    const AT_LEAST_ONE: &str = "at least 1";
    if !(settings.tol > 0.0 && settings.tol < 1.0) {
        return bad("tol", settings.tol.to_string(), OPEN_UNIT);
    }
    if settings.max_iter == 0 {
        return bad("max_iter", "0".into(), AT_LEAST_ONE);
    }
    if settings.time_limit.is_nan() || settings.time_limit < 0.0 {
        return bad("time_limit", settings.time_limit.to_string(), "a number >= 0");
    }
    if !(settings.gap_tolerance > 0.0 && settings.gap_tolerance < 1.0) {
        return bad("gap_tolerance", settings.gap_tolerance.to_string(), OPEN_UNIT);
    }
    if settings.max_sweeps == 0 {
        return bad("max_sweeps", "0".into(), AT_LEAST_ONE);
    }
    if !(0.0..1.0).contains(&settings.zero_occupation) {
        return bad("zero_occupation", settings.zero_occupation.to_string(), "a number in [0, 1)");
    }
    Ok(())
}

/// Checks the problem's ids, masks and numbers (shared by [`crate::solve`] and [`crate::write_mps`]).
pub(crate) fn validate_problem(problem: &LpProblem<'_>) -> Result<(), Error> {
    let model = problem.model;
    let nk = model.cost_names().len();
    let check_cost = |what: String, cost: CostId| {
        if cost.as_usize() >= nk { Err(Error::UnknownCost { what, cost, num_costs: nk }) } else { Ok(()) }
    };
    check_cost("objective".into(), problem.objective)?;
    for (i, b) in problem.bounds.iter().enumerate() {
        check_cost(format!("bound {i}"), b.cost)?;
        if !b.max.is_finite() {
            let cost = model.cost_names()[b.cost.as_usize()].clone();
            return Err(Error::BadBound { index: i, cost, value: b.max });
        }
    }
    for (j, r) in problem.reach.iter().enumerate() {
        if r.target.len() != model.num_states() {
            return Err(Error::MaskLength {
                what: format!("reach bound {j} ('{}') target", r.name),
                len: r.target.len(),
                expected: model.num_states(),
            });
        }
        if !(0.0..=1.0).contains(&r.min_probability) {
            return Err(Error::BadProbability { index: j, name: r.name.clone(), value: r.min_probability });
        }
    }
    if let Some(k) = problem.keep_choice
        && k.len() != model.num_choices()
    {
        return Err(Error::MaskLength { what: "keep_choice".into(), len: k.len(), expected: model.num_choices() });
    }
    Ok(())
}
