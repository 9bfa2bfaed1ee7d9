//! Shared helpers of the integration tests: the whole pipeline on an in-memory model.

use automaton::Dfa;
use lcmdp::{CostId, Lcmdp};
use lp_solver::{CostBound, LpProblem, LpSettings, LpSolution, ReachBound, Sense};
use product::{Product, ProductMode, SpecAutomaton};
use prune::{PruneMode, Pruned};

/// Everything one pipeline run produces.
pub struct Run {
    pub product: Product,
    pub pruned: Pruned,
    pub lp: LpSolution,
}

/// Product (full for `PruneMode::None`, reachable otherwise) -> prune -> LP, minimising cost `objective`
/// subject to `bounds` and Pr(spec) >= `min_probability`.
pub fn plan(
    model: &Lcmdp,
    dfa: &Dfa,
    objective: CostId,
    bounds: &[(CostId, f64)],
    min_probability: f64,
    mode: PruneMode,
) -> Run {
    let spec = SpecAutomaton::new(dfa, model).unwrap();
    let pm = if mode == PruneMode::None { ProductMode::Full } else { ProductMode::Reachable };
    let product = Product::build(model, &[spec], pm).unwrap();
    let accepting = product.accepting(0).to_vec();
    let pruned = prune::prune(product.model(), Some(&[&accepting]), mode);
    let problem = LpProblem {
        model: product.model(),
        keep_choice: Some(&pruned.keep_choice),
        objective,
        sense: Sense::Minimize,
        bounds: bounds.iter().map(|&(cost, max)| CostBound { cost, max }).collect(),
        reach: vec![ReachBound { name: "spec".into(), target: &accepting, min_probability }],
    };
    let lp = lp_solver::solve(&problem, &LpSettings::default()).unwrap();
    Run { product, pruned, lp }
}

/// The paper's spec over the model's region letters.
pub fn paper_dfa(model: &Lcmdp) -> Dfa {
    Dfa::from_language("(A+B+C)*D(D+C)*", &model.labels().region_letters().unwrap()).unwrap()
}

/// |a - b| <= tol * max(1, |a|, |b|).
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * 1f64.max(a.abs()).max(b.abs())
}
