//! Every validation error of the model itself, with its message text. Each model is two or three states
//! built by hand so that exactly one invariant is broken; the expected numbers in the messages are the values
//! put in (or their sum, computed by hand).

use lcmdp::{Error, Lcmdp, LcmdpBuilder, LcmdpParts, StateId};

/// A valid two-state model, before any corruption: state 0 --go--> goal state 1, one cost.
fn builder() -> LcmdpBuilder {
    let mut b = LcmdpBuilder::new(2, &["risk"]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    b
}

fn msg(r: Result<Lcmdp, Error>) -> String {
    r.map(|_| ()).expect_err("expected a validation error").to_string()
}

#[test]
fn valid_model_passes() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
    let m = b.build().unwrap();
    assert!(m.validate().is_ok());
}

#[test]
fn row_sum() {
    let mut b = builder();
    // 0.5 + 0.4 = 0.9
    b.add_choice(StateId::new(0), "go", &[(StateId::new(0), 0.5), (StateId::new(1), 0.4)], &[1.0]);
    assert_eq!(
        msg(b.build()),
        "choice 0 of state 0 (action 'go'): probabilities sum to 0.9, expected 1 (tolerance 1e-9)"
    );
}

#[test]
fn row_sum_within_tolerance_is_accepted() {
    let mut b = builder();
    // Off by 5e-10 < 1e-9.
    b.add_choice(StateId::new(0), "go", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5 + 5e-10)], &[1.0]);
    assert!(b.build().is_ok());
}

#[test]
fn negative_cost() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[-1.0]);
    assert_eq!(msg(b.build()), "cost 'risk' of choice 0 of state 0 is -1, expected a finite number >= 0");
}

#[test]
fn nan_cost() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[f64::NAN]);
    assert_eq!(msg(b.build()), "cost 'risk' of choice 0 of state 0 is NaN, expected a finite number >= 0");
}

#[test]
fn infinite_cost() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[f64::INFINITY]);
    assert_eq!(msg(b.build()), "cost 'risk' of choice 0 of state 0 is inf, expected a finite number >= 0");
}

#[test]
fn negative_probability() {
    let mut b = builder();
    // -0.5 + 1.5 = 1: the row sum is fine, the sign is not.
    b.add_choice(StateId::new(0), "go", &[(StateId::new(0), -0.5), (StateId::new(1), 1.5)], &[1.0]);
    assert_eq!(msg(b.build()), "choice 0 of state 0: probability -0.5 to state 0 is not a finite number >= 0");
}

#[test]
fn nan_probability() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), f64::NAN)], &[1.0]);
    assert_eq!(msg(b.build()), "choice 0 of state 0: probability NaN to state 1 is not a finite number >= 0");
}

#[test]
fn successor_outside_the_model() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(5), 1.0)], &[1.0]);
    assert_eq!(msg(b.build()), "inconsistent model arrays: a choice moves to state 5, outside the model (2 states)");
}

#[test]
fn initial_state_outside_the_model() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
    b.set_initial(&[(StateId::new(5), 1.0)]);
    assert_eq!(msg(b.build()), "initial distribution: initial state 5 is outside the model (2 states)");
}

#[test]
fn initial_distribution_not_summing_to_one() {
    let mut b = LcmdpBuilder::new(3, &["risk"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(2), 1.0)], &[1.0]);
    b.add_choice(StateId::new(1), "go", &[(StateId::new(2), 1.0)], &[1.0]);
    // 0.25 + 0.25 = 0.5
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 0.25), (StateId::new(1), 0.25)]);
    assert_eq!(msg(b.build()), "initial distribution: probabilities sum to 0.5, expected 1 (tolerance 1e-9)");
}

#[test]
fn initial_distribution_other_defects() {
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
    b.set_initial(&[]);
    assert_eq!(msg(b.clone().build()), "initial distribution: no initial state");
    b.set_initial(&[(StateId::new(0), 0.0), (StateId::new(1), 1.0)]);
    assert_eq!(
        msg(b.clone().build()),
        "initial distribution: initial state 0 has probability 0, expected a number > 0"
    );
    b.set_initial(&[(StateId::new(0), 0.5), (StateId::new(0), 0.5)]);
    assert_eq!(msg(b.build()), "initial distribution: initial state 0 is listed twice");
}

#[test]
fn no_goal_state() {
    let mut b = LcmdpBuilder::new(2, &["risk"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
    b.add_choice(StateId::new(1), "stay", &[(StateId::new(1), 1.0)], &[0.0]);
    b.set_initial(&[(StateId::new(0), 1.0)]);
    assert_eq!(msg(b.build()), "the model has no goal state");
}

#[test]
fn goal_unreachable_from_an_initial_state() {
    let mut b = LcmdpBuilder::new(3, &["risk"]);
    // State 0 reaches the goal 2; state 1 only loops on itself.
    b.add_choice(StateId::new(0), "go", &[(StateId::new(2), 1.0)], &[1.0]);
    b.add_choice(StateId::new(1), "stay", &[(StateId::new(1), 1.0)], &[1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 0.5), (StateId::new(1), 0.5)]);
    assert_eq!(msg(b.build()), "no goal state is reachable from initial state 1");
}

#[test]
fn zero_probability_edges_do_not_count_for_reachability() {
    let mut b = builder();
    // The edge to the goal carries probability 0, so the goal is not reachable.
    b.add_choice(StateId::new(0), "go", &[(StateId::new(0), 1.0), (StateId::new(1), 0.0)], &[1.0]);
    assert_eq!(msg(b.build()), "no goal state is reachable from initial state 0");
}

#[test]
fn transient_state_without_choice() {
    let mut b = LcmdpBuilder::new(3, &["risk"]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(2), 1.0)], &[1.0]);
    b.set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    assert_eq!(msg(b.build()), "state 1 is not a goal state and has no choice (a trajectory would be stuck there)");
}

#[test]
fn goal_state_with_choices() {
    // The builder drops goal choices, so this needs raw parts: state 1 is a goal with one choice.
    let mut b = builder();
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[1.0]);
    let mut parts = b.build().unwrap().into_parts();
    parts.row_groups = vec![0, 1, 2];
    parts.row_ptr.push(parts.row_ptr[1] + 1);
    parts.col_idx.push(1);
    parts.values.push(1.0);
    parts.choice_action.push(parts.choice_action[0]);
    parts.costs.push(0.0);
    assert_eq!(msg(Lcmdp::from_parts(parts)), "goal state 1 has choices; goal states absorb and must have none");
}

#[test]
fn inconsistent_raw_arrays() {
    let parts = LcmdpParts { row_groups: vec![0, 1], row_ptr: vec![0], ..Default::default() };
    assert_eq!(msg(Lcmdp::from_parts(parts)), "inconsistent model arrays: row_ptr has 1 entries, expected 2");
}
