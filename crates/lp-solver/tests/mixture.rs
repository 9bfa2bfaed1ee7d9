//! The decomposition's answer as a mixture of deterministic plans, on the crate example's model: from state 0,
//! `safe` reaches the goal at risk 0 and length 4; `fast` costs risk 1 and length 1 and reaches the goal half
//! of the time. Deterministically, always-safe has (risk, length) = (0, 4) and always-fast (2, 2) (two expected
//! steps). With length <= 3 the optimum (risk 1) mixes them half and half: 0.5 * 4 + 0.5 * 2 = 3.

use lcmdp::{CostId, LcmdpBuilder, StateId};
use lp_solver::{CostBound, LpProblem, LpSettings, LpStatus, Method, solve};

#[test]
fn the_decomposition_is_a_half_and_half_mixture_of_two_plans() {
    let s = StateId::new;
    let mut b = LcmdpBuilder::new(2, &["risk", "length"]);
    b.add_choice(s(0), "safe", &[(s(1), 1.0)], &[0.0, 4.0]);
    b.add_choice(s(0), "fast", &[(s(0), 0.5), (s(1), 0.5)], &[1.0, 1.0]);
    b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]);
    let model = b.build().unwrap();
    let mut problem = LpProblem::new(&model, CostId::new(0));
    problem.bounds.push(CostBound { cost: CostId::new(1), max: 3.0 });
    let sol = solve(&problem, &LpSettings { method: Method::Decomposition, ..LpSettings::default() }).unwrap();
    assert_eq!(sol.status, LpStatus::Optimal);
    assert!((sol.objective - 1.0).abs() < 1e-9);
    assert_eq!(sol.plan_values.len(), sol.plans.len());
    let mut plans: Vec<(f64, String)> = sol
        .plans
        .iter()
        .zip(&sol.plan_values)
        .map(|((w, p), values)| {
            let (choices, probs) = p.distribution(s(0));
            assert_eq!((choices.len(), probs), (1, &[1.0][..]), "a plan is deterministic");
            let name = model.action_name(choices[0]).to_string();
            // The solver's values of each plan: (risk, length) = (0, 4) for always-safe and (2, 2) for
            // always-fast (module doc); both reach the goal surely.
            let expected = if name == "safe" { [0.0, 4.0] } else { [2.0, 2.0] };
            for (k, (&got, want)) in values.costs.iter().zip(expected).enumerate() {
                assert!((got - want).abs() < 1e-9, "{name}: cost {k}: {got}, expected {want}");
            }
            assert!(values.reach_probabilities.is_empty());
            (*w, name)
        })
        .collect();
    plans.sort_by(|a, b| a.1.cmp(&b.1));
    assert_eq!(plans.len(), 2, "{plans:?}");
    assert_eq!((plans[0].1.as_str(), plans[1].1.as_str()), ("fast", "safe"));
    assert!((plans[0].0 - 0.5).abs() < 1e-9 && (plans[1].0 - 0.5).abs() < 1e-9, "{plans:?}");
    // The LP method has no such mixture.
    let lp = solve(&problem, &LpSettings::default()).unwrap();
    assert!(lp.plans.is_empty() && lp.plan_values.is_empty());
}
