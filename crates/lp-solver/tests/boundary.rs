//! A problem infeasible by a hair: the interior point fails numerically on it (clarabel's NumericalError after
//! 189 iterations), and the auxiliary LP of the diagnosis proves it infeasible. Found by the decomposition
//! property test (proptest regression case `8e66ec...`).

use lcmdp::{CostId, LcmdpBuilder, StateId};
use lp_solver::{Constraint, CostBound, DiagnosisKind, LpProblem, LpSettings, LpStatus, Method, ReachBound, solve};

#[test]
fn a_bound_two_parts_in_a_hundred_thousand_below_the_minimum_is_infeasible() {
    let s = StateId::new;
    let mut b = LcmdpBuilder::new(3, &["c0", "c1"]);
    b.add_choice(s(0), "a0", &[(s(1), 1.0)], &[1.91906539091251, 1.9570744792035115]);
    b.add_choice(s(0), "a1", &[(s(2), 1.0)], &[0.1, 1.0886150541430608]);
    b.set_goal(s(1)).set_goal(s(2)).set_initial(&[(s(0), 1.0)]);
    let model = b.build().unwrap();
    let target = [false, true, false];
    let mut p = LpProblem::new(&model, CostId::new(0));
    // The smallest expected c1 is 1.0886150541430608 (always a1); the bound is 2.3e-5 below it.
    p.bounds.push(CostBound { cost: CostId::new(1), max: 1.0885921128364473 });
    p.reach.push(ReachBound { name: "t".into(), target: &target, min_probability: 2.2941306613612825e-5 });
    for method in [Method::Lp, Method::Decomposition] {
        let sol = solve(&p, &LpSettings { method, ..LpSettings::default() }).unwrap();
        assert_eq!(sol.status, LpStatus::Infeasible, "{method}");
        let d = sol.diagnosis.unwrap();
        assert_eq!(d.kind, DiagnosisKind::Infeasible);
        assert_eq!(d.violations.len(), 1, "{method}: {d:?}");
        assert_eq!(d.violations[0].constraint, Constraint::Bound(0));
        assert!((d.violations[0].best - 1.0886150541430608).abs() < 1e-7, "{method}: {d:?}");
        assert_eq!(d.message, "bound on 'c1' cannot be met: the minimum expected c1 is 1.088615 > 1.088592");
    }
}
