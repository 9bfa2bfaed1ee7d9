//! Phases of the pipeline on the paper's experiment (configs/paper.toml): product, pruning, LP, exact
//! evaluation, simulation. Run: `cargo bench --bench pipeline`; figures are recorded in docs/results.md.
#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use lcmdp_planner::{config, run};
use lp_solver::{CostBound, LpProblem, LpSettings, Method, ReachBound, Sense};
use product::{Product, ProductMode, SpecAutomaton};
use prune::PruneMode;

fn pipeline(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml");
    let exp = config::load(&path).expect("configs/paper.toml");
    let (model, _, _) = run::load_model(&path, &exp).map_err(|e| e.to_string()).unwrap();
    let letters = model.labels().region_letters().unwrap();
    let dfa = automaton::Dfa::from_language(exp.spec.language.as_deref().unwrap(), &letters).unwrap();
    let spec = SpecAutomaton::new(&dfa, &model).unwrap();
    let specs = [spec];

    let mut g = c.benchmark_group("paper");
    g.sample_size(10);
    g.bench_function("product_reachable", |b| {
        b.iter(|| Product::build(&model, &specs, ProductMode::Reachable).unwrap())
    });
    g.bench_function("product_full", |b| b.iter(|| Product::build(&model, &specs, ProductMode::Full).unwrap()));
    let product = Product::build(&model, &specs, ProductMode::Reachable).unwrap();
    let acc = product.accepting(0).to_vec();
    g.bench_function("prune_exact", |b| b.iter(|| prune::prune(product.model(), Some(&[&acc]), PruneMode::Exact)));
    let pruned = prune::prune(product.model(), Some(&[&acc]), PruneMode::Exact);
    let length = model.cost_id("length").unwrap();
    let problem = LpProblem {
        model: product.model(),
        keep_choice: Some(&pruned.keep_choice),
        objective: model.cost_id("risk").unwrap(),
        sense: Sense::Minimize,
        bounds: vec![CostBound { cost: length, max: 140.0 }],
        reach: vec![ReachBound { name: "task".into(), target: &acc, min_probability: 0.7 }],
    };
    g.bench_function("lp_pruned", |b| b.iter(|| lp_solver::solve(&problem, &LpSettings::default()).unwrap()));
    let decomposition = LpSettings { method: Method::Decomposition, ..LpSettings::default() };
    g.bench_function("decomposition_pruned", |b| b.iter(|| lp_solver::solve(&problem, &decomposition).unwrap()));
    let lp = lp_solver::solve(&problem, &LpSettings::default()).unwrap();
    let policy = lp.policy.unwrap();
    g.bench_function("evaluation", |b| b.iter(|| sim::evaluate(product.model(), &policy, &[&acc]).unwrap()));
    let config = sim::SimConfig { trajectories: 1000, seed: 1, max_steps: 100_000, keep_paths: 0 };
    g.bench_function("simulation_1000", |b| b.iter(|| sim::simulate(&model, &product, &policy, &config).unwrap()));
    g.finish();
}

/// The decomposition on the paper's experiment rescaled to 100 x 100 cells (the "100 x 100 window";
/// the clarabel LP takes ~80 s there, so it is timed in the documented run of docs/benchmarks.md, not here).
fn window_100(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml");
    let mut exp = config::load(&path).expect("configs/paper.toml");
    lcmdp_planner::sweep::rescale(&mut exp, 100, 100, true, "paper.toml").unwrap();
    let (model, _, _) = run::load_model(&path, &exp).map_err(|e| e.to_string()).unwrap();
    let letters = model.labels().region_letters().unwrap();
    let dfa = automaton::Dfa::from_language(exp.spec.language.as_deref().unwrap(), &letters).unwrap();
    let specs = [SpecAutomaton::new(&dfa, &model).unwrap()];
    let product = Product::build(&model, &specs, ProductMode::Reachable).unwrap();
    let acc = product.accepting(0).to_vec();
    let pruned = prune::prune(product.model(), Some(&[&acc]), PruneMode::Exact);
    let problem = LpProblem {
        model: product.model(),
        keep_choice: Some(&pruned.keep_choice),
        objective: model.cost_id("risk").unwrap(),
        sense: Sense::Minimize,
        bounds: vec![CostBound { cost: model.cost_id("length").unwrap(), max: exp.bound[0].max }],
        reach: vec![ReachBound { name: "task".into(), target: &acc, min_probability: 0.7 }],
    };
    let decomposition = LpSettings { method: Method::Decomposition, ..LpSettings::default() };
    let mut g = c.benchmark_group("window_100");
    g.sample_size(10);
    g.bench_function("decomposition_pruned", |b| b.iter(|| lp_solver::solve(&problem, &decomposition).unwrap()));
    g.finish();
}

criterion_group!(benches, pipeline, window_100);
criterion_main!(benches);
